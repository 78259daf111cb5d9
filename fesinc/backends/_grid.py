"""Grids for the lattice backends: per-variable steps and rows scaled to exact integers.

Pure arithmetic on ``Fraction``/``int``, no solver import: ``cpsat`` and
``finite`` share it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction

from fesinc.backends.base import certify
from fesinc.model.linear import LinearSystem

BIG = 10**9  # grid units standing for an infinite end (10^6 s at 1 ms ticks)


def frac_gcd(a: Fraction, b: Fraction) -> Fraction:
    """The largest ``g > 0`` with both ``a`` and ``b`` integer multiples of it (``a > 0``)."""
    if b == 0:
        return a
    num = math.gcd(a.numerator * b.denominator, b.numerator * a.denominator)
    return Fraction(num, a.denominator * b.denominator)


def grid_steps(system: LinearSystem, fixed: Mapping[str, Fraction], time_step: Fraction,
               value_step: Fraction) -> list[Fraction]:
    """Each variable's grid step: declared resolution, tick or value step, refined by fixings."""
    declared = dict(system.resolution)
    steps = [declared.get(name, time_step if name.endswith(".t") else value_step)
             for name in system.variables]
    for row in system.rows:
        if len(row.terms) == 1 and row.lo is not None and row.lo == row.hi:
            i, c = row.terms[0]
            steps[i] = frac_gcd(steps[i], row.lo / c)
    index = system.index
    for name, v in fixed.items():
        steps[index[name]] = frac_gcd(steps[index[name]], v)
    return steps


@dataclass(frozen=True, slots=True)
class IntRow:
    """``lo <= sum(a * X[i]) <= hi`` over grid integers (``None``: infinite end)."""

    cols: tuple[int, ...]
    coefs: tuple[int, ...]
    lo: int | None
    hi: int | None
    origin: str


def scale_row(terms: Sequence[tuple[int, Fraction]], lo: Fraction | None, hi: Fraction | None,
              steps: Sequence[Fraction], origin: str) -> IntRow:
    """The row over ``X = x / step`` with integer coefficients, exactly (lcm, then gcd)."""
    coefs = [c * steps[i] for i, c in terms]
    dens = [c.denominator for c in coefs] + [e.denominator for e in (lo, hi) if e is not None]
    mult = math.lcm(*dens)
    ints = [int(c * mult) for c in coefs]
    g = math.gcd(*ints) if ints else 1
    ints = [a // g for a in ints]
    ilo = None if lo is None else -((-int(lo * mult)) // g)  # ceil
    ihi = None if hi is None else int(hi * mult) // g  # floor
    return IntRow(tuple(i for i, _ in terms), tuple(ints), ilo, ihi, origin)


def int_box(rows: Sequence[IntRow], n: int) -> tuple[list[int], list[int]]:
    """Integer bounds of each variable from the one-term rows (``±BIG`` where unbounded)."""
    lo: list[int] = [-BIG] * n
    hi: list[int] = [BIG] * n
    for row in rows:
        if len(row.cols) != 1:
            continue
        (i,), (a,) = row.cols, row.coefs
        rlo, rhi = (row.lo, row.hi) if a > 0 else (
            None if row.hi is None else -row.hi, None if row.lo is None else -row.lo)
        a = abs(a)
        if rlo is not None:
            lo[i] = max(lo[i], -((-rlo) // a))
        if rhi is not None:
            hi[i] = min(hi[i], rhi // a)
    return lo, hi


def grid_witness(system: LinearSystem, full: LinearSystem, x: Sequence[int],
                 steps: Sequence[Fraction], *, backend: str) -> dict[str, Fraction]:
    """The grid point ``x`` (integers) as an exact assignment, checked with zero tolerance."""
    point = {name: v * s for name, v, s in zip(system.variables, x, steps, strict=True)}
    return certify(full, point, backend=backend, tolerance=Fraction(0))


def linked_components(rows: Sequence[IntRow], live: Sequence[bool]) -> list[int]:
    """A component label per variable: rows of 2+ terms link their live variables."""
    import numpy as np

    from fesinc.backends._highs import components

    cols = [[i for i in r.cols if live[i]] for r in rows if len(r.cols) >= 2]
    ptr = np.zeros(len(cols) + 1, dtype=np.int64)
    np.cumsum([len(c) for c in cols], out=ptr[1:])
    idx = np.fromiter((i for c in cols for i in c), dtype=np.int64, count=int(ptr[-1]))
    labels: list[int] = components(len(live), ptr, idx).tolist()
    return labels
