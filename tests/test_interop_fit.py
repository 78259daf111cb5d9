"""The optimal piecewise-linear fit: within tolerance at every sample, and truly minimal."""

from __future__ import annotations

import itertools
import random
from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fesinc.errors import ModelError
from fesinc.interop import fit as fit_module
from fesinc.interop.fit import fit_polyline, polyline_error


def _fewest_by_search(xs: list[int], ys: list[Fraction], tol: Fraction) -> int:
    """The minimum vertex count by trying every subset (small n only): the oracle."""
    n = len(xs)
    for m in range(2, n + 1):
        for mid in itertools.combinations(range(1, n - 1), m - 2):
            if polyline_error(xs, ys, (0, *mid, n - 1)) <= tol:
                return m
    raise AssertionError("keeping every sample always fits")


def _interpolate(xs: list[int], ys: list[Fraction], kept: tuple[int, ...], x: int) -> Fraction:
    for a, b in itertools.pairwise(kept):
        if xs[a] <= x <= xs[b]:
            return ys[a] + (ys[b] - ys[a]) * (x - xs[a]) / (xs[b] - xs[a])
    raise AssertionError(f"{x} outside the fit")


samples = st.integers(min_value=2, max_value=9).flatmap(lambda n: st.tuples(
    st.lists(st.integers(0, 30), min_size=n, max_size=n, unique=True).map(sorted),
    st.lists(st.fractions(min_value=-5, max_value=5, max_denominator=4), min_size=n,
             max_size=n),
    st.fractions(min_value=0, max_value=3, max_denominator=4)))


@settings(max_examples=100)
@given(samples)
def test_fit_is_minimal_and_within_tolerance(case: tuple[list[int], list[Fraction], Fraction]
                                             ) -> None:
    xs, ys, tol = case
    fit = fit_polyline(xs, ys, tol)
    assert fit.kept[0] == 0 and fit.kept[-1] == len(xs) - 1
    assert list(fit.kept) == sorted(set(fit.kept))
    for k, x in enumerate(xs):  # the reconstructed curve, sample by sample
        assert abs(_interpolate(xs, ys, fit.kept, x) - ys[k]) <= tol
    assert fit.max_error <= tol
    assert fit.max_error == polyline_error(xs, ys, fit.kept)
    assert len(fit.kept) == _fewest_by_search(xs, ys, tol)


def test_exact_ties_count_as_within() -> None:
    # the middle sample is exactly `tol` off the chord: admissible, 2 points suffice
    fit = fit_polyline([0, 1, 2], [Fraction(0), Fraction(1), Fraction(0)], Fraction(1))
    assert fit.kept == (0, 2) and fit.max_error == 1
    fit = fit_polyline([0, 1, 2], [Fraction(0), Fraction(1), Fraction(0)], Fraction(99, 100))
    assert fit.kept == (0, 1, 2) and fit.max_error == 0


def test_greedy_would_not_be_optimal() -> None:
    # a case where extending the first segment as far as possible costs a point later
    xs = list(range(6))
    ys = [Fraction(v) for v in (0, 0, 0, 3, 3, 0)]
    fit = fit_polyline(xs, ys, Fraction(1))
    assert len(fit.kept) == _fewest_by_search(xs, ys, Fraction(1))


def test_lines_and_constants_need_two_points() -> None:
    xs = list(range(500))
    assert fit_polyline(xs, [Fraction(3 * x - 7, 5) for x in xs], Fraction(0)).kept == (0, 499)
    assert fit_polyline(xs, [Fraction(2)] * 500, Fraction(0)).kept == (0, 499)


def test_zigzag_at_zero_tolerance_keeps_every_turn() -> None:
    xs = list(range(9))
    ys = [Fraction(x % 2) for x in xs]
    assert fit_polyline(xs, ys, Fraction(0)).kept == tuple(range(9))
    assert fit_polyline(xs, ys, Fraction(1)).kept == (0, 8)


def test_uneven_sample_spacing() -> None:
    xs = [0, 1, 10, 11]
    ys = [Fraction(0), Fraction(1), Fraction(10), Fraction(0)]
    fit = fit_polyline(xs, ys, Fraction(0))
    assert fit.kept == (0, 2, 3)


@pytest.mark.parametrize(("xs", "ys"), [([], []), ([4], [Fraction(1)]),
                                        ([1, 2], [Fraction(0), Fraction(5)])])
def test_short_inputs_keep_everything(xs: list[int], ys: list[Fraction]) -> None:
    fit = fit_polyline(xs, ys, Fraction(1))
    assert fit.kept == tuple(range(len(xs))) and fit.max_error == 0


@pytest.mark.parametrize(("xs", "ys", "tol", "what"), [
    ([0, 0], [Fraction(0), Fraction(1)], Fraction(1), "increase strictly"),
    ([0, 1], [Fraction(0)], Fraction(1), "values"),
    ([0, 1], [Fraction(0), Fraction(1)], Fraction(-1), "tolerance"),
])
def test_bad_input(xs: list[int], ys: list[Fraction], tol: Fraction, what: str) -> None:
    with pytest.raises(ModelError, match=what):
        fit_polyline(xs, ys, tol)


# --- the bulk (numpy) scan of long open cones must change nothing --------------------------------

@pytest.fixture
def bulk_early(monkeypatch: pytest.MonkeyPatch) -> None:
    """Hand every cone to the numpy scan after one exact step."""
    monkeypatch.setattr(fit_module, "PYTHON_STEPS", 1)
    monkeypatch.setattr(fit_module, "BULK_MIN_SAMPLES", 0)


@settings(max_examples=100)
@given(samples)
def test_bulk_scan_is_still_minimal(case: tuple[list[int], list[Fraction], Fraction]) -> None:
    xs, ys, tol = case
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(fit_module, "PYTHON_STEPS", 1)
        mp.setattr(fit_module, "BULK_MIN_SAMPLES", 0)
        fit = fit_polyline(xs, ys, tol)
    assert fit.max_error <= tol
    assert len(fit.kept) == _fewest_by_search(xs, ys, tol)


def _pure_python(xs: list[int], ys: list[Fraction], tol: Fraction) -> tuple[int, ...]:
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(fit_module._Tail, "build", classmethod(lambda cls, *a: None))
        return fit_polyline(xs, ys, tol).kept


@pytest.mark.parametrize("seed", range(6))
def test_bulk_scan_agrees_with_the_exact_loop_on_long_inputs(bulk_early: None, seed: int
                                                             ) -> None:
    rng = random.Random(seed)
    n = 400
    xs = sorted(rng.sample(range(3 * n), n))
    # plateaus, ramps and integer noise: many chords exactly at the tolerance
    ys = [Fraction((x // 40) % 3 * 10 + rng.randint(-2, 2)) for x in xs]
    tol = Fraction(rng.choice([1, 2, 3]))
    fit = fit_polyline(xs, ys, tol)
    assert fit.kept == _pure_python(xs, ys, tol)
    assert fit.max_error <= tol


def test_a_long_hold_is_fast_and_exact() -> None:
    xs = list(range(20000))
    rng = random.Random(1)
    ys = [Fraction(f"{0.01 + 0.004 * rng.random():.8f}") for _ in xs]
    fit = fit_polyline(xs, ys, Fraction(1, 100))  # quadratic in Python: minutes; here ~2 s
    assert fit.kept == (0, 19999) and fit.max_error <= Fraction(1, 100)
