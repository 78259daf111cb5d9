"""``fesinc.linalg.solve`` (peeling, then a sparse rref in ``QQ``) against plain ``Fraction``
Gauss–Jordan elimination on random sparse systems, consistent and not."""

from __future__ import annotations

from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fesinc import linalg

small = st.fractions(min_value=-9, max_value=9, max_denominator=12)

System = tuple[list[dict[int, Fraction]], list[Fraction], dict[int, Fraction]]


@st.composite
def systems(draw: st.DrawFn) -> System:
    """Sparse equations over up to 8 unknowns: chains of one- and two-unknown rows (what
    peeling takes), denser rows (what the rref gets), zero coefficients, repeats, and
    right-hand sides from a point — sometimes nudged off it (inconsistent, mostly)."""
    n = draw(st.integers(1, 8))
    point = [draw(small) for _ in range(n)]
    eqs: list[dict[int, Fraction]] = []
    rhs: list[Fraction] = []
    for _ in range(draw(st.integers(1, 10))):
        cols = draw(st.sets(st.integers(0, n - 1), min_size=1, max_size=draw(st.integers(1, 4))))
        eq = {j: draw(small) for j in sorted(cols)}
        eqs.append(eq)
        value = sum((c * point[j] for j, c in eq.items()), Fraction(0))
        rhs.append(value + (draw(small) if draw(st.integers(0, 6)) == 0 else 0))
    default = {j: draw(small) for j in range(n) if draw(st.booleans())}
    return eqs, rhs, default


def _gauss_jordan(eqs: list[dict[int, Fraction]], rhs: list[Fraction],
                  ) -> tuple[bool, dict[int, Fraction]]:
    """Consistency, and the unknowns every solution fixes (with their values), in Fraction."""
    unknowns = sorted({j for eq in eqs for j in eq})
    rows = [[eq.get(j, Fraction(0)) for j in unknowns] + [b] for eq, b in zip(eqs, rhs,
                                                                              strict=True)]
    pivots: list[int] = []
    r = 0
    for c in range(len(unknowns)):
        p = next((k for k in range(r, len(rows)) if rows[k][c]), None)
        if p is None:
            continue
        rows[r], rows[p] = rows[p], rows[r]
        rows[r] = [v / rows[r][c] for v in rows[r]]
        for k in range(len(rows)):
            if k != r and rows[k][c]:
                f = rows[k][c]
                rows[k] = [a - f * b for a, b in zip(rows[k], rows[r], strict=True)]
        pivots.append(c)
        r += 1
    consistent = all(any(row[:-1]) or not row[-1] for row in rows)
    fixed = {}
    for k, c in enumerate(pivots):  # a pivot row with no free unknown fixes its pivot
        if not any(rows[k][i] for i in range(len(unknowns)) if i != c):
            fixed[unknowns[c]] = rows[k][-1]
    return consistent, fixed


@settings(max_examples=400)
@given(systems())
def test_solve_agrees_with_fraction_gauss_jordan(case: System) -> None:
    eqs, rhs, default = case
    consistent, fixed = _gauss_jordan(eqs, rhs)
    got = linalg.solve(eqs, rhs, default)
    assert (got is not None) == consistent
    if got is None:
        return
    assert set(got) == {j for eq in eqs for j in eq}
    for eq, b in zip(eqs, rhs, strict=True):
        assert sum((c * got[j] for j, c in eq.items()), Fraction(0)) == b
    for j, v in fixed.items():
        assert got[j] == v


def test_an_unknown_no_equation_constrains_keeps_its_default() -> None:
    eqs = [{0: Fraction(1), 1: Fraction(0)}, {2: Fraction(1), 3: Fraction(-1)}]
    got = linalg.solve(eqs, [Fraction(3), Fraction(0)], {1: Fraction(7)})
    assert got is not None and got[0] == 3 and got[1] == 7 and got[2] == got[3]


def test_a_mutated_peeling_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """The comparison above fails when peeling forgets to substitute what it knows."""
    eqs = [{0: Fraction(1)}, {0: Fraction(1), 1: Fraction(2)}]
    rhs = [Fraction(1), Fraction(5)]
    got = linalg.solve(eqs, rhs)
    assert got == {0: 1, 1: 2}
    real = linalg._peel

    def mutant(eqs: list[dict[int, object]], b: list[object]) -> dict[int, object]:
        known = real(eqs, b)
        return {j: v + 1 for j, v in known.items()}  # type: ignore[operator]

    monkeypatch.setattr(linalg, "_peel", mutant)
    bad = linalg.solve(eqs, rhs)
    assert bad is None or bad != {0: 1, 1: 2}
