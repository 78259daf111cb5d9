"""Solver libraries print nothing on stdout when fesinc is used as a library."""

from __future__ import annotations

import subprocess
import sys

from .conftest import EXAMPLES


def test_library_use_keeps_stdout_clean() -> None:
    code = (
        "import fesinc\n"
        f"m = fesinc.load({str(EXAMPLES / 'smile.json')!r})\n"
        "for name in ('lp', 'cpsat'):\n"
        "    fesinc.domains(m, backend=name)\n"
        "print('only this')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout == "only this\n"
