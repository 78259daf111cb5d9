"""Optimal piecewise-linear fit: the fewest control points within a stated error.

Problem: samples ``(x_k, y_k)`` with strictly increasing integer ``x`` (frame
numbers) and exact values; find the smallest set of samples to keep (always the
first and the last) such that the linear interpolation through the kept samples is
within ``tolerance`` of *every* sample (the kept ones are exact). Vertices sit on
samples, so an imported CP is always a recorded value at a recorded frame.

Method (Imai & Iri 1986; Chan & Chin 1992, O(n^2)): the chord from sample ``i``
to sample ``j`` is admissible when it passes within ``tolerance`` of every sample
between them. Scanning ``j = i+1, i+2, ...`` keeps the *cone* of slopes from
``i`` that pass within tolerance of all samples seen so far, an interval
``[lo, hi]`` that only shrinks; the chord ``i -> j`` is admissible exactly when its
slope lies in the cone of the samples strictly between, and once the cone is
empty no later chord from ``i`` can be. Every admissible polyline is a path of
admissible chords, so a shortest path (fewest vertices) over this DAG is an
optimal fit — not a heuristic. All arithmetic is on integers (values scaled by a
common denominator, slopes compared by cross-multiplication): exact, and fast
enough for thousands of frames (worst case, a long flat hold, is quadratic).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

from fesinc.errors import ModelError


@dataclass(frozen=True, slots=True)
class Fit:
    """The result of :func:`fit_polyline`: kept sample indices and the error reached."""

    kept: tuple[int, ...]
    max_error: Fraction


def _scale(values: Sequence[Fraction], tolerance: Fraction) -> tuple[list[int], int]:
    """Integers ``v * D`` (``D`` the lcm of all denominators, so exact) and ``tolerance * D``."""
    den = tolerance.denominator
    for v in values:
        den = math.lcm(den, v.denominator)
    return [v.numerator * (den // v.denominator) for v in values], \
        tolerance.numerator * (den // tolerance.denominator)


def fit_polyline(xs: Sequence[int], ys: Sequence[Fraction], tolerance: Fraction) -> Fit:
    """The fewest samples whose linear interpolation stays within ``tolerance`` of all.

    ``xs`` strictly increasing integers, ``ys`` exact values, ``tolerance >= 0``.
    Returns the kept indices (first and last always kept) and the maximum error
    actually reached over all samples (exact).
    """
    n = len(xs)
    if n != len(ys):
        raise ModelError(f"{n} sample times but {len(ys)} values", where="fit")
    if tolerance < 0:
        raise ModelError(f"tolerance must be >= 0, got {tolerance}", where="tolerance")
    if n == 0:
        return Fit((), Fraction(0))
    for a, b in itertools.pairwise(xs):
        if b <= a:
            raise ModelError(f"sample times must increase strictly ({a} then {b})", where="fit")
    if n <= 2:
        return Fit(tuple(range(n)), Fraction(0))
    y, e = _scale(ys, Fraction(tolerance))
    inf = n + 1
    best = [inf] * n  # fewest vertices of an admissible polyline from 0 to k
    prev = [-1] * n
    best[0] = 1
    for i in range(n - 1):
        nxt = best[i] + 1  # every i is reached: the chord i-1 -> i is always admissible
        xi, yi = xs[i], y[i]
        # cone [lo_n/lo_d, hi_n/hi_d] with positive denominators; None = unbounded
        lo_n = hi_n = 0
        lo_d = hi_d = 0
        for j in range(i + 1, n):
            dx = xs[j] - xi
            dy = y[j] - yi
            # chord i -> j admissible: lo <= dy/dx <= hi (cone of samples strictly between)
            if (nxt < best[j] and (lo_d == 0 or dy * lo_d >= lo_n * dx)
                    and (hi_d == 0 or dy * hi_d <= hi_n * dx)):
                best[j] = nxt
                prev[j] = i
            # add sample j to the cone for longer chords
            a, b = dy - e, dy + e
            if lo_d == 0 or a * lo_d > lo_n * dx:
                lo_n, lo_d = a, dx
            if hi_d == 0 or b * hi_d < hi_n * dx:
                hi_n, hi_d = b, dx
            if lo_n * hi_d > hi_n * lo_d:  # empty: no later chord from i is admissible
                break
    kept: list[int] = []
    k = n - 1
    while k >= 0:
        kept.append(k)
        k = prev[k]
    kept.reverse()
    return Fit(tuple(kept), polyline_error(xs, ys, kept))


def polyline_error(xs: Sequence[int], ys: Sequence[Fraction], kept: Sequence[int]) -> Fraction:
    """The largest ``|interpolation - sample|`` over all samples, exactly (the honest figure
    the import report prints, computed independently of the fit's cone test)."""
    worst = Fraction(0)
    for a, b in itertools.pairwise(kept):
        x0, y0, x1, y1 = xs[a], ys[a], xs[b], ys[b]
        slope = (y1 - y0) / (x1 - x0)
        for k in range(a + 1, b):
            err = abs(y0 + slope * (xs[k] - x0) - ys[k])
            if err > worst:
                worst = err
    return worst
