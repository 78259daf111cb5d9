"""The exact arithmetic of certification in flint's ``fmpq`` against plain ``Fraction``.

The checker's proof combination and the certifier's combination of rationalised duals
are computed in ``QQ`` over rows converted once; here each is compared with the same
sums written out in ``Fraction`` on random rows, multipliers and sides, and a mutated
conversion is shown to be caught by the comparison.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fesinc.certificates import Certificate, ProofStep, Witness
from fesinc.checker import CertificateError, Checker, ExactRows
from fesinc.model.linear import LinearSystem, Row

N = 5
fractions = st.fractions(min_value=-50, max_value=50, max_denominator=400)
nonzero = fractions.filter(lambda c: c != 0)


@st.composite
def systems(draw: st.DrawFn, boxed: bool = False) -> LinearSystem:
    """Random rows over ``N`` variables, some ends infinite (``boxed``: each variable also
    within ``[-100, 100]``, so that every outer bound is finite)."""
    rows = [Row(((i, Fraction(1)),), Fraction(-100), Fraction(100), f"box{i}")
            for i in range(N) if boxed]
    for k in range(draw(st.integers(1, 8))):
        cols = sorted(draw(st.sets(st.integers(0, N - 1), min_size=1, max_size=4)))
        terms = tuple((i, draw(nonzero)) for i in cols)
        lo = draw(st.none() | fractions)
        hi = draw(st.none() | fractions)
        rows.append(Row(terms, lo, hi, f"r{k}"))
    return LinearSystem(tuple(f"x{i}" for i in range(N)), tuple(rows))


def _reference(steps: list[ProofStep]) -> tuple[dict[int, Fraction], Fraction] | None:
    """The combination in ``Fraction`` (None: a negative multiplier or an infinite side)."""
    combo: dict[int, Fraction] = {}
    total = Fraction(0)
    for step in steps:
        bound = step.row.hi if step.side > 0 else step.row.lo
        if bound is None or step.multiplier < 0:
            return None
        m = step.multiplier * step.side
        for i, c in step.row.terms:
            combo[i] = combo.get(i, Fraction(0)) + m * c
        total += m * bound
    return {i: c for i, c in combo.items() if c}, total


def _fraction(x: Any) -> Fraction:
    return Fraction(int(x.numerator), int(x.denominator))


@st.composite
def proofs(draw: st.DrawFn) -> tuple[LinearSystem, list[ProofStep]]:
    system = draw(systems())
    steps = []
    for _ in range(draw(st.integers(0, 6))):
        row = system.rows[draw(st.integers(0, len(system.rows) - 1))]
        if draw(st.booleans()):  # a positive multiple of the model's row (not its object)
            k = draw(fractions.filter(lambda c: c > 0))
            row = Row(tuple((i, k * c) for i, c in row.terms),
                      None if row.lo is None else k * row.lo,
                      None if row.hi is None else k * row.hi, row.origin)
        steps.append(ProofStep(row, draw(st.sampled_from((1, -1))),
                               draw(fractions.filter(lambda c: c >= -1))))
    return system, steps


def _same_as_reference(checker: Checker, steps: list[ProofStep]) -> bool:
    want = _reference(steps)
    try:
        combo, total = checker._combination(tuple(steps))
    except CertificateError:
        return want is None
    if want is None:
        return False
    return ({i: _fraction(c) for i, c in combo.items()}, _fraction(total)) == want


@settings(max_examples=150)
@given(proofs())
def test_the_checkers_combination_is_the_fraction_one(case: tuple[LinearSystem,
                                                                  list[ProofStep]]) -> None:
    system, steps = case
    assert _same_as_reference(Checker(system), steps)


@settings(max_examples=100)
@given(proofs())
def test_a_checker_carried_over_an_edit_combines_the_same(
        case: tuple[LinearSystem, list[ProofStep]]) -> None:
    system, steps = case
    edited = LinearSystem(system.variables, system.rows[1:] + system.rows[:1])
    assert _same_as_reference(Checker(system).carried(edited), steps)


def test_a_mutated_conversion_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """The comparison above fails when one converted coefficient is off by a little."""
    system = LinearSystem(("x0", "x1"), (Row(((0, Fraction(1)), (1, Fraction(-2))),
                                             Fraction(0), Fraction(3), "r0"),))
    steps = [ProofStep(system.rows[0], 1, Fraction(1, 3))]
    assert _same_as_reference(Checker(system), steps)
    real = ExactRows.terms

    def mutant(self: ExactRows, k: int) -> list[tuple[int, Any]]:
        return [(i, c + self.QQ(1, 10**9)) for i, c in real(self, k)]

    monkeypatch.setattr(ExactRows, "terms", mutant)
    assert not _same_as_reference(Checker(system), steps)


@settings(max_examples=120)
@given(systems(boxed=True), st.data())
def test_the_certifiers_combination_is_the_fraction_one(system: LinearSystem,
                                                        data: st.DataObject) -> None:
    """``_combine`` (fmpq) accepts exactly the supports that combine to ``s * x_j`` in
    ``Fraction``, with the same value; rows and outer bounds alike."""
    from fesinc.backends import _certify, _highs
    from fesinc.backends.interval import shortest_paths

    paths = shortest_paths(system)
    low = _highs.lower(system, {})
    if paths is None or low.crossed:
        return
    certifier = _certify._Certifier(system, "lp", paths, low)
    j = data.draw(st.integers(0, N - 1))
    s = data.draw(st.sampled_from((1, -1)))
    support: list[tuple[Any, Fraction]] = []
    for _ in range(data.draw(st.integers(0, 4))):
        item: Any = data.draw(st.integers(0, len(system.rows) - 1)
                              | st.tuples(st.just("col"), st.integers(0, N - 1)))
        support.append((item, data.draw(fractions)))
    if data.draw(st.integers(0, 3)):  # mostly: complete it to s * x_j by outer bounds
        need: dict[int, Fraction] = {}
        for item, lam in support:
            terms = {item[1]: Fraction(1)} if isinstance(item, tuple) \
                else dict(system.rows[item].terms)
            for i, c in terms.items():
                need[i] = need.get(i, Fraction(0)) - lam * c
        need[j] = need.get(j, Fraction(0)) + s
        support += [(("col", i), c) for i, c in need.items() if c]
    # the reference, in Fraction
    combo: dict[int, Fraction] = {}
    total = Fraction(0)
    ok = True
    for item, lam in support:
        if not lam:
            continue
        if isinstance(item, tuple):
            terms = {item[1]: Fraction(1)}
            bound = certifier.outer[1 if lam > 0 else -1][item[1]]
        else:
            row = system.rows[item]
            terms, bound = dict(row.terms), row.hi if lam > 0 else row.lo
        if bound is None:
            ok = False
            break
        total += lam * bound
        for i, c in terms.items():
            combo[i] = combo.get(i, Fraction(0)) + lam * c
    ok = ok and {i: c for i, c in combo.items() if c} == {j: Fraction(s)}
    got = certifier._combine(support, j, s)
    assert (got is not None) == ok
    if got is not None:
        steps, value = got
        assert value == total * s
        # what it returns is a proof the checker accepts for that value (the witness: any
        # exact point with x_j at it is not needed for the proof part)
        cert = Certificate(system.variables[j], "hi" if s > 0 else "lo", value,
                           Witness({}), steps)
        certifier.checker._proof(cert)


# --- the whole certified computation against an independent exact oracle ---------------------

@settings(max_examples=12, deadline=None)
@given(st.sampled_from(("generated", "chain")), st.integers(0, 10**6), st.booleans())
def test_certified_domains_are_the_exact_simplex_projections(kind: str, seed: int,
                                                             freezes: bool) -> None:
    """Every certified end equals the optimum of the exact rational simplex (``Fraction``
    pivoting, no HiGHS, no certifier code) on random small scenes — chains exercise the
    witness repairs and the peeled solves — and every certificate verifies afresh."""
    from fesinc.backends import _certify
    from fesinc.backends.exact import Simplex
    from fesinc.checker import verify_certificates
    from fesinc.testing.scenes import generate_chain_scene, generate_scene

    make = generate_scene if kind == "generated" else generate_chain_scene
    system = make(24, seed=seed, freezes=freezes).system
    got = _certify.certify_domains(system, backend="lp")
    assert got.feasible
    verify_certificates(system, got.certificates, got.bounds)
    simplex = Simplex(system)
    simplex.feasible()
    for j, name in enumerate(system.variables):
        lo, hi = got.bounds[name]
        assert simplex.optimise(j, 1) == hi, name
        assert simplex.optimise(j, -1) == lo, name
