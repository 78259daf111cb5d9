"""Every conformance case against every registered backend, judged by declared capabilities."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from fractions import Fraction
from typing import ClassVar

import pytest

from fesinc import backends
from fesinc.backends.base import (
    NO_FIXED,
    Backend,
    Capabilities,
    DomainKind,
    Domains,
    Result,
    Status,
)
from fesinc.backends.exact import ExactBackend
from fesinc.backends.interval import IntervalBackend
from fesinc.errors import BackendUnavailableError, UnsupportedConstraintError
from fesinc.model import CONSTRAINT_TYPES
from fesinc.model.linear import LinearSystem
from fesinc.testing.conformance import CASES, case, judge, skip_reason

BACKENDS = backends.names()


def _instance(name: str) -> Backend:
    try:
        return backends.get(name)
    except BackendUnavailableError as exc:
        pytest.skip(str(exc))


@pytest.mark.parametrize("backend_name", BACKENDS)
@pytest.mark.parametrize("case_name", [c.name for c in CASES])
def test_case(case_name: str, backend_name: str) -> None:
    c = case(case_name)
    backend = _instance(backend_name)
    why = skip_reason(backend, c)
    if why is not None:
        pytest.skip(why)
    try:
        problems = judge(c, backend)
    except UnsupportedConstraintError as exc:  # a typed refusal the capabilities cannot express
        pytest.skip(str(exc))
    assert problems == []


def test_every_registered_backend_is_exercised() -> None:
    assert {"interval", "exact"} <= set(BACKENDS)
    for name in BACKENDS:
        reg = backends.registration(name)
        if not reg.availability().ok:
            continue
        backend = backends.get(name)
        taken = [c for c in CASES if skip_reason(backend, c) is None]
        assert taken, f"backend {name} takes no conformance case"
        for c in taken:  # and it really answers at least one of them
            try:
                backend.domains(c.system, c.fixed)
            except UnsupportedConstraintError:
                continue
            break
        else:
            raise AssertionError(f"backend {name} refuses every conformance case")


def test_every_constraint_type_has_a_case() -> None:
    covered = set().union(*(c.constraint_types for c in CASES))
    assert set(CONSTRAINT_TYPES) <= covered


def test_cases_cover_both_signs_freezes_and_infinite_ends() -> None:
    from fesinc.model.constraints import RelativeValue

    signs = {c2.sign for c in CASES for c2 in c.model.constraints if isinstance(c2, RelativeValue)}
    assert signs == {1, -1}
    assert any(c.model.frozen for c in CASES)
    assert any(r.lo is None or r.hi is None for c in CASES for r in c.system.rows
               if r.kind)
    assert {c.status for c in CASES} == {Status.FEASIBLE, Status.INFEASIBLE}


def test_expected_domains_are_the_exact_backends() -> None:
    """The hand-derived answers agree with the exact simplex on every variable listed."""
    exact = ExactBackend()
    for c in CASES:
        if c.status is Status.FEASIBLE:
            d = exact.domains(c.system, c.fixed)
            for var, want in c.domains.items():
                assert d[var] == want, (c.name, var)


# --- the judge itself must catch wrong answers -----------------------------------------------

class _Pretender:
    """Declares exact domains but returns the interval backend's (outer) ones."""

    name: ClassVar[str] = "pretender"
    capabilities: ClassVar[Capabilities] = Capabilities(domain_kind=DomainKind.EXACT,
                                                        fallback_kind=DomainKind.EXACT)

    def __init__(self) -> None:
        self.inner = IntervalBackend()

    def feasible(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED) -> Result:
        return ExactBackend().feasible(system, fixed)

    def domains(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED) -> Domains:
        d = self.inner.domains(system, fixed)
        return replace(d, kind=DomainKind.EXACT, backend=self.name)


class _Liar:
    """Says every system is feasible, with the model's animation as the witness."""

    name: ClassVar[str] = "liar"
    capabilities: ClassVar[Capabilities] = Capabilities(domain_kind=DomainKind.OUTER,
                                                        fallback_kind=DomainKind.OUTER)

    def feasible(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED) -> Result:
        return Result(Status.FEASIBLE, self.name, {v: Fraction(0) for v in system.variables})

    def domains(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED) -> Domains:
        return Domains(Status.FEASIBLE, self.name, DomainKind.OUTER,
                       {v: (Fraction(0), Fraction(1)) for v in system.variables})


def test_judge_rejects_outer_domains_declared_exact() -> None:
    problems = judge(case("design_counterexample_speed"), _Pretender())
    assert any(p.startswith("c1.v:") for p in problems)


def test_judge_rejects_bad_witnesses_narrow_boxes_and_false_feasibility() -> None:
    liar = _Liar()
    assert any("witness violates" in p for p in judge(case("time_range"), liar))
    assert any("b.t:" in p for p in judge(case("time_range"), liar))
    assert any("says feasible" in p for p in judge(case("infeasible_difference"), liar))


def test_judge_rejects_a_reducible_conflict_declared_irreducible() -> None:
    class Padded(ExactBackend):
        capabilities = ExactBackend.capabilities

        def feasible(self, system: LinearSystem,
                     fixed: Mapping[str, Fraction] = NO_FIXED) -> Result:
            r = super().feasible(system, fixed)
            return replace(r, conflict=(*r.conflict, "time:a"))

    problems = judge(case("infeasible_difference"), Padded())
    assert any("not irreducible" in p for p in problems)


def test_skip_reason_comes_from_capabilities() -> None:
    class Tiny(ExactBackend):
        capabilities = replace(ExactBackend.capabilities, max_variables=2)

    why = skip_reason(Tiny(), case("freezes"))
    assert why is not None and "at most 2 variables" in why
