"""The free-vertex fit: within tolerance, never more points than on samples, and truly
minimal (equal to an exhaustive search over frame subsets with an independent exact
feasibility test)."""

from __future__ import annotations

import itertools
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fesinc.errors import ModelError
from fesinc.interop import freefit
from fesinc.interop.fap import read_fap
from fesinc.interop.fit import fit_polyline
from fesinc.interop.freefit import check, fit_free

DATA = Path(__file__).resolve().parent / "data"

#: The issue's counts of a search over frame-time vertices with values on a 0.25-FAPU grid,
#: at 2 FAPU: the free-vertex optimum may never need more.
QUANTISED = {"anger": 1513, "beg": 1407, "disgust": 1588, "fear": 1668, "happy-for": 1440,
             "hate": 1434, "joy": 1451, "pride": 1503}


def _feasible_on(xs: list[int], ys: list[Fraction], tol: Fraction, lo: Fraction,
                 hi: Fraction, frames: tuple[int, ...]) -> bool:
    """Whether some values on ``frames`` fit: Fourier-Motzkin along the chain, in
    rationals (independent of the fit's polygons)."""
    low, high = lo, hi  # the interval of the current vertex
    for i, f in enumerate(frames):
        for x, y in zip(xs, ys, strict=True):
            if x == f:
                low, high = max(low, y - tol), min(high, y + tol)
        if low > high:
            return False
        if i + 1 == len(frames):
            return True
        g = frames[i + 1]
        # rows a*v + b*w <= c over (v = this vertex, w = the next one)
        rows = [(Fraction(-1), Fraction(0), -low), (Fraction(1), Fraction(0), high)]
        for x, y in zip(xs, ys, strict=True):
            if f < x < g:
                a, b = Fraction(g - x, g - f), Fraction(x - f, g - f)
                rows += [(a, b, y + tol), (-a, -b, tol - y)]
        nlow, nhigh = lo, hi
        pos = [r for r in rows if r[0] > 0]
        neg = [r for r in rows if r[0] < 0]
        combined = [(Fraction(0), r[1], r[2]) for r in rows if r[0] == 0]
        for (a1, b1, c1), (a2, b2, c2) in itertools.product(pos, neg):
            combined.append((Fraction(0), b1 / a1 - b2 / a2, c1 / a1 - c2 / a2))
        for _, b, c in combined:
            if b > 0:
                nhigh = min(nhigh, c / b)
            elif b < 0:
                nlow = max(nlow, c / b)
            elif c < 0:
                return False
        low, high = nlow, nhigh
    return True  # pragma: no cover - the loop returns at the last frame


def _fewest_by_search(xs: list[int], ys: list[Fraction], tol: Fraction, lo: Fraction,
                      hi: Fraction) -> int:
    inner = range(xs[0] + 1, xs[-1])
    for m in range(0, len(inner) + 1):
        for mid in itertools.combinations(inner, m):
            if _feasible_on(xs, ys, tol, lo, hi, (xs[0], *mid, xs[-1])):
                return m + 2
    raise AssertionError("a vertex on every frame always fits")


def _value(frames: tuple[int, ...], values: tuple[Fraction, ...], x: int) -> Fraction:
    for (a, u), (b, w) in itertools.pairwise(zip(frames, values, strict=True)):
        if a <= x <= b:
            return u + (w - u) * (x - a) / (b - a)
    raise AssertionError(f"{x} outside the polyline")


curves = st.integers(min_value=2, max_value=7).flatmap(lambda n: st.tuples(
    st.lists(st.integers(0, 10), min_size=n, max_size=n, unique=True).map(sorted),
    st.lists(st.fractions(min_value=-4, max_value=4, max_denominator=3), min_size=n,
             max_size=n),
    st.fractions(min_value=0, max_value=2, max_denominator=4),
    st.fractions(min_value=0, max_value=2, max_denominator=2)))


@settings(max_examples=150, deadline=None)
@given(curves)
def test_free_fit_is_minimal_within_tolerance_and_never_worse_than_on_samples(
        case: tuple[list[int], list[Fraction], Fraction, Fraction]) -> None:
    xs, ys, tol, pad = case
    lo, hi = min(ys) - pad, max(ys) + pad
    fit = fit_free(xs, ys, tol, lo, hi)
    assert fit.frames[0] == xs[0] and fit.frames[-1] == xs[-1]
    assert list(fit.frames) == sorted(set(fit.frames))
    assert all(lo <= v <= hi for v in fit.values)
    errors = [abs(_value(fit.frames, fit.values, x) - y) for x, y in zip(xs, ys, strict=True)]
    assert max(errors) <= tol and max(errors) == fit.max_error
    assert len(fit.frames) <= len(fit_polyline(xs, ys, tol).kept)
    assert len(fit.frames) == _fewest_by_search(xs, ys, tol, lo, hi)


@settings(max_examples=60, deadline=None)
@given(curves)
def test_the_exact_search_agrees(case: tuple[list[int], list[Fraction], Fraction, Fraction]
                                 ) -> None:
    xs, ys, tol, pad = case
    lo, hi = min(ys) - pad, max(ys) + pad
    exact = freefit._exact(xs, ys, tol, lo, hi)
    assert exact.exact_search and exact.max_error <= tol
    assert len(exact.frames) == len(fit_free(xs, ys, tol, lo, hi).frames)


def test_a_vertex_between_samples_saves_points() -> None:
    # samples every second frame; a peak is cut sharper with a corner on an odd frame
    xs = [0, 2, 4, 6]
    ys = [Fraction(0), Fraction(2), Fraction(2), Fraction(0)]
    fit = fit_free(xs, ys, Fraction(0), Fraction(0), Fraction(4))
    assert fit.frames == (0, 3, 6) and fit.values == (0, 3, 0) and fit.max_error == 0
    assert len(fit_polyline(xs, ys, Fraction(0)).kept) == 4
    # the same peak with its top clipped by the range needs the fourth point again
    fit = fit_free(xs, ys, Fraction(0), Fraction(0), Fraction(2))
    assert len(fit.frames) == 4


def test_values_stay_in_range_even_when_leaving_it_would_save_points() -> None:
    xs = list(range(5))
    ys = [Fraction(v) for v in (0, 1, 0, 1, 0)]
    tight = fit_free(xs, ys, Fraction(1, 2), Fraction(0), Fraction(1))
    assert all(0 <= v <= 1 for v in tight.values)
    assert len(tight.frames) == _fewest_by_search(xs, ys, Fraction(1, 2), Fraction(0),
                                                  Fraction(1))


def test_the_check_is_exact() -> None:
    xs, ys = [0, 1, 2], [Fraction(0), Fraction(1, 3), Fraction(0)]
    assert check(xs, ys, [0, 2], [Fraction(1, 6), Fraction(1, 6)]) == Fraction(1, 6)
    assert check(xs, ys, [0, 1, 2], list(ys)) == 0
    with pytest.raises(ModelError):
        check(xs, ys, [0, 1], [Fraction(0), Fraction(0)])


def test_ties_at_zero_tolerance_take_the_exact_path() -> None:
    xs = list(range(12))
    ys = [Fraction(abs(x - 5) * 7, 3) for x in xs]  # a V: two lines, exactly
    fit = fit_free(xs, ys, Fraction(0))
    assert fit.frames == (0, 5, 11) and fit.values == (ys[0], ys[5], ys[11])


def test_bad_input() -> None:
    with pytest.raises(ModelError, match="increase strictly"):
        fit_free([0, 0], [Fraction(0), Fraction(1)], Fraction(0))
    with pytest.raises(ModelError, match="tolerance"):
        fit_free([0, 1], [Fraction(0), Fraction(1)], Fraction(-1))
    with pytest.raises(ModelError, match="range"):
        fit_free([0, 1], [Fraction(0), Fraction(1)], Fraction(0), Fraction(1), Fraction(2))
    assert fit_free([], [], Fraction(1)).frames == ()
    assert fit_free([3], [Fraction(2)], Fraction(1)).frames == (3,)


def _xface_counts(name: str) -> tuple[int, int, int]:
    """(free, on samples, exact searches) at 2 FAPU for one Xface file."""
    rec = read_fap(DATA / "fap-xface" / f"{name}.fap")
    free = ons = exact = 0
    for tr in rec.tracks:
        values = [v for _, v in tr.samples]
        lo, hi = min(tr.lo, *values), max(tr.hi, *values)
        for run in tr.runs:
            xs, ys = [f for f, _ in run], [v for _, v in run]
            fit = fit_free(xs, ys, Fraction(2), lo, hi)
            assert fit.max_error <= 2
            free += len(fit.frames)
            exact += fit.exact_search
            ons += len(fit_polyline(xs, ys, Fraction(2)).kept)
    return free, ons, exact


@pytest.mark.parametrize("name", sorted(QUANTISED))
def test_xface_never_needs_more_than_the_quantised_search(name: str) -> None:
    free, ons, _ = _xface_counts(name)
    assert free <= QUANTISED[name] < ons


def test_float_search_count_equals_the_exact_search_on_real_channels() -> None:
    rec = read_fap(DATA / "fap-xface" / "beg.fap")
    for tr in rec.tracks[:12]:
        values = [v for _, v in tr.samples]
        lo, hi = min(tr.lo, *values), max(tr.hi, *values)
        for run in tr.runs:
            xs, ys = [f for f, _ in run], [v for _, v in run]
            assert len(fit_free(xs, ys, Fraction(2), lo, hi).frames) == \
                len(freefit._exact(xs, ys, Fraction(2), lo, hi).frames)


@st.composite
def long_curves(draw: st.DrawFn) -> tuple[list[int], list[Fraction], Fraction]:
    """Holds, ramps and noise on a quarter grid, samples every frame or every second one,
    tolerances on the same grid (so ties at the tolerance are common)."""
    level = Fraction(draw(st.integers(-8, 8)))
    ys: list[Fraction] = []
    for kind, n, k in draw(st.lists(st.tuples(st.sampled_from(["hold", "ramp", "noise"]),
                                              st.integers(1, 30), st.integers(-8, 8)),
                                    min_size=1, max_size=8)):
        for _ in range(n):
            if kind == "ramp":
                level += Fraction(k, 4)
            noise = Fraction(draw(st.integers(-4, 4)), 4) if kind == "noise" else 0
            ys.append(level + noise)
    step = draw(st.sampled_from([1, 2]))
    tol = draw(st.sampled_from([Fraction(0), Fraction(1, 4), Fraction(1, 2), Fraction(1),
                                Fraction(3, 2)]))
    return list(range(0, step * len(ys), step)), ys, tol


@settings(max_examples=60, deadline=None)
@given(long_curves())
def test_the_compiled_search_needs_as_many_points_as_the_python_one(
        case: tuple[list[int], list[Fraction], Fraction]) -> None:
    pytest.importorskip("numba")
    xs, ys, tol = case
    lo, hi = min(ys), max(ys)
    python = freefit._fit_python(xs, ys, tol, lo, hi)
    compiled = freefit._fit_compiled(freefit.kernel(), np.asarray(xs, dtype=np.int64),
                                     np.asarray([y * 4 for y in ys], dtype=np.int64), 4,
                                     tol, lo, hi)
    # None: its polyline failed the exact check (a tie), the Python searches take over
    assert compiled is None or len(compiled.frames) == len(python.frames)
    assert compiled is None or compiled.max_error == check(xs, ys, compiled.frames,
                                                           compiled.values) <= tol
    assert len(fit_free(xs, ys, tol, lo, hi).frames) == len(python.frames)


def test_the_compiled_search_fits_the_real_take_itself() -> None:
    """On a real take (15 s of every 15th channel, 60 s of one) the compiled polylines
    pass the exact check (no fallback), with the Python search's counts."""
    pytest.importorskip("numba")
    from fesinc.interop.arkit import read_arkit
    from fesinc.interop.recording import ScaledRun

    rec = read_arkit(DATA / "livelinkface" / "alex_rom_4.csv")
    compiled = 0
    # mouthClose over 60 s: a climb that stopped on a plateau once kept one CP too many
    for tr, n in [*((tr, 450) for tr in rec.tracks[::15]),
                  (next(tr for tr in rec.tracks if tr.name == "mouthClose"), 1800)]:
        assert isinstance(tr.runs[0], ScaledRun)
        run = ScaledRun(tr.runs[0].frames[:n], tr.runs[0].nums[:n], tr.runs[0].den)
        lo, hi = min(tr.lo, run.extent()[0]), max(tr.hi, run.extent()[1])
        tol = (hi - lo) / 200
        fast = freefit._fit_compiled(freefit.kernel(), run.frames, run.nums, run.den, tol,
                                     lo, hi)
        python = freefit._fit_python(run.frames.tolist(), [v for _, v in run], tol, lo, hi)
        assert fast is None or len(fast.frames) == len(python.frames)
        compiled += fast is not None
    assert compiled >= 5  # of 6
