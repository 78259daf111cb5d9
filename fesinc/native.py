"""Keeping native libraries' output off stdout.

HiGHS prints a banner on file descriptor 1 the first time an instance is created;
a library that writes JSON or a model file to stdout (``fesinc solve``), or prints
a URL there (``fesinc edit``), must not have it mixed in.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def native_stdout_silenced() -> Iterator[None]:
    """Discard what native solver libraries print on file descriptor 1 (HiGHS prints a
    banner when first constructed), so that stdout carries only the command's output
    (JSON, a model file) and stderr only its one-line messages. Python-level output is
    not touched: commands print after the work is done."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
        sink = os.open(os.devnull, os.O_WRONLY)
    except (OSError, ValueError):  # no real descriptor 1: nothing native can reach it
        yield
        return
    try:
        os.dup2(sink, 1)
        yield
    finally:
        _flush_c_stdio()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(sink)


def _flush_c_stdio() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # no C library to flush (not POSIX)
        pass
