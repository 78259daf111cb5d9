"""What every backend's lowering shares: a one-variable row read as a bound, and one
cache of what is derived from a system (or any immutable object) once.

A row ``lo <= c * x <= hi`` bounds ``x`` by ``[lo / c, hi / c]``, the ends swapped when
``c < 0``. :func:`row_bound` reads one row in exact rationals (``None``: no end; the
engine's start bounds and the propagator's bound edges), :func:`tighten_by_rows` reads
every one-entry row of a float CSR matrix into column bounds (the HiGHS lowering and
``lp``'s reduced models).
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from fractions import Fraction
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

Ints = npt.NDArray[np.int64]
Floats = npt.NDArray[np.float64]
T = TypeVar("T")

_DERIVED: dict[tuple[int, str], tuple[weakref.ref[Any], Any]] = {}


def row_bound(c: Fraction, lo: Fraction | None,
              hi: Fraction | None) -> tuple[Fraction | None, Fraction | None]:
    """The range of ``x`` that ``lo <= c * x <= hi`` allows.

    Parameters
    ----------
    c
        The coefficient (non-zero).
    lo, hi
        The row's ends (``None``: no end).

    Returns
    -------
    tuple
        ``(a, b)``, ``a <= x <= b``; ``None`` for no end.
    """
    if c == 1:
        return lo, hi
    if c == -1:
        return (None if hi is None else -hi), (None if lo is None else -lo)
    a = None if lo is None else lo / c
    b = None if hi is None else hi / c
    return (b, a) if c < 0 else (a, b)


def tighten_by_rows(indptr: Ints, indices: Ints, data: Floats, row_lo: Floats, row_hi: Floats,
                    col_lo: Floats, col_hi: Floats) -> None:
    """Narrow ``col_lo`` / ``col_hi`` in place by every one-entry row of a CSR matrix
    (the float, vectorised form of :func:`row_bound`; infinite ends stand for none).

    Parameters
    ----------
    indptr, indices, data
        The rows, in CSR form.
    row_lo, row_hi
        The rows' ends.
    col_lo, col_hi
        The columns' bounds, narrowed in place.

    Returns
    -------
    None
        The bounds are updated in place.
    """
    one = np.flatnonzero(np.diff(indptr) == 1)
    if not len(one):
        return
    at = indptr[one]
    cols, c = indices[at], data[at]
    with np.errstate(invalid="ignore"):
        lo, hi = row_lo[one] / c, row_hi[one] / c
    neg = c < 0
    lo[neg], hi[neg] = hi[neg], lo[neg].copy()
    np.maximum.at(col_lo, cols, lo)
    np.minimum.at(col_hi, cols, hi)


def derived(owner: object, kind: str, build: Callable[[], T]) -> T:
    """What ``build`` derives from ``owner`` (a system, a model), built once per owner
    and kind and dropped with the owner (the owner is immutable: it never goes stale).

    Parameters
    ----------
    owner
        The object it is derived from (held weakly).
    kind
        Which derivation (one owner has several: a backend's lowering, the engine's graph).
    build
        Builds it, on the first call only.

    Returns
    -------
    object
        The derived object (the same one on every call for this owner and kind).
    """
    key = (id(owner), kind)
    hit = _DERIVED.get(key)
    if hit is not None and hit[0]() is owner:
        return hit[1]  # type: ignore[no-any-return]
    value = build()

    def forget(_ref: object, k: tuple[int, str] = key,
               cache: dict[tuple[int, str], tuple[weakref.ref[Any], Any]] = _DERIVED) -> None:
        # the cache is bound here: at interpreter exit the module's globals may be gone
        if cache.get(k, (None,))[0] is _ref:
            cache.pop(k, None)

    _DERIVED[key] = (weakref.ref(owner, forget), value)
    return value
