"""Solver backends behind one protocol, registered by name.

Importing this package registers the built-in backends; no solver package is
imported until a backend is used.
"""

from fesinc.backends.base import (
    Availability,
    Backend,
    Capabilities,
    DomainKind,
    Domains,
    Result,
    Status,
    certify,
    rationalize,
)
from fesinc.backends.registry import (
    ENV_VAR,
    accepting,
    default_name,
    ensure_accepts,
    get,
    names,
    register,
    registration,
    registrations,
    resolve_name,
)

__all__ = [
    "ENV_VAR",
    "Availability",
    "Backend",
    "Capabilities",
    "DomainKind",
    "Domains",
    "Result",
    "Status",
    "accepting",
    "certify",
    "default_name",
    "ensure_accepts",
    "get",
    "names",
    "rationalize",
    "register",
    "registration",
    "registrations",
    "resolve_name",
]

# Built-in backends register themselves on import (each imports its solver lazily).
from fesinc.backends import builtin as _builtin  # noqa: F401
