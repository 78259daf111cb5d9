"""``fesinc.check`` / ``fesinc.domains``: consistent only when proven, witnesses checked exactly."""

from __future__ import annotations

from collections.abc import Mapping
from fractions import Fraction

import pytest

import fesinc
from fesinc.backends.base import NO_FIXED, DomainKind, Result, Status
from fesinc.backends.interval import IntervalBackend
from fesinc.errors import BackendFailedError
from fesinc.model.linear import LinearSystem
from fesinc.testing.conformance import case


def _violated_speed_model() -> fesinc.Model:
    model = case("design_counterexample_speed").model
    return model.with_assignment({"c2.v": Fraction(0)})  # speed 0 < 0.1


def test_check_unknown_is_not_consistent_and_not_a_conflict() -> None:
    report = fesinc.check(_violated_speed_model(), IntervalBackend(dive_steps=0))
    assert report.status is Status.UNKNOWN and not report.decided
    assert not report.consistent and not report.satisfied and report.conflict == ()
    assert report.to_json()["consistent"] is False
    assert [v.origin for v in report.violated] == ["climb"]


def test_check_consistent_with_a_checked_witness() -> None:
    model = _violated_speed_model()
    for backend in ("exact", "interval"):
        report = fesinc.check(model, backend)
        assert report.consistent and report.status is Status.FEASIBLE and report.decided
        assert report.witness is not None
        assert fesinc.evaluate(model.system, report.witness) == []


def test_check_infeasible_names_the_conflict() -> None:
    report = fesinc.check(case("infeasible_speed").model.with_assignment(
        {"b.t": Fraction(3)}), "exact")
    assert report.status is Status.INFEASIBLE and not report.consistent
    assert set(report.conflict) == {"cap", "fast", "wait"}


def test_a_witness_that_does_not_check_is_never_returned() -> None:
    class Broken(IntervalBackend):
        def feasible(self, system: LinearSystem,
                     fixed: Mapping[str, Fraction] = NO_FIXED) -> Result:
            return Result(Status.FEASIBLE, self.name,
                          {v: Fraction(0) for v in system.variables})

    with pytest.raises(BackendFailedError, match="violates"):
        fesinc.check(_violated_speed_model(), Broken())


def test_domains_by_name_and_kind() -> None:
    model = case("difference_chain").model
    d = fesinc.domains(model, backend="interval")
    assert d.kind is DomainKind.EXACT and d["b.t"] == (5, 6)
    assert fesinc.domains(model, backend="exact").bounds == dict(d.bounds)
    outer = fesinc.domains(case("design_counterexample_speed").model, backend="interval")
    assert outer.kind is DomainKind.OUTER
