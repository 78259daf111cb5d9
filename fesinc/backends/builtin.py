"""Imports the built-in backend modules so that they register (in preference order).

Each module imports its solver package only inside its methods.
"""

import importlib

BUILTIN_MODULES = ("interval", "exact", "lp", "cpsat", "finite")

for _name in BUILTIN_MODULES:
    try:
        importlib.import_module(f"fesinc.backends.{_name}")
    except ModuleNotFoundError as exc:  # a backend module not written yet
        if exc.name != f"fesinc.backends.{_name}":
            raise
