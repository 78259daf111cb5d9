"""The finite backend: enumeration on an automatic grid, refusal of large grids."""

from __future__ import annotations

from fractions import Fraction

import pytest

from fesinc.backends.base import DomainKind, Status
from fesinc.backends.exact import ExactBackend
from fesinc.backends.finite import FiniteBackend, auto_step
from fesinc.errors import UnsupportedConstraintError
from fesinc.model import ControlPoint, Model, Parameter
from fesinc.model.constraints import Duration, RelativeValue, Speed, ValueChange
from fesinc.model.interval import Interval
from fesinc.model.linear import evaluate
from fesinc.testing.scenes import generate_scene

F = Fraction
FI = FiniteBackend()


def _iv(lo: str | None, hi: str | None) -> Interval:
    return Interval(None if lo is None else F(lo), None if hi is None else F(hi))


def _model(constraints: list, *, frozen: tuple[str, ...] = ()) -> Model:
    return Model(duration=F(4), min_gap=F("0.5"),
                 parameters=(Parameter(name="p", lo=F(0), hi=F(1), neutral=F(0)),),
                 control_points=(ControlPoint(id="a", parameter="p", t=F(1), v=F(0)),
                                 ControlPoint(id="b", parameter="p", t=F(2), v=F("0.5"))),
                 constraints=tuple(constraints), frozen=frozen)


def test_auto_step_divides_every_constant() -> None:
    m = _model([Duration(id="d", interval=_iv("1", "1.5"), from_cp="a", to_cp="b"),
                RelativeValue(id="r", interval=_iv("1/3", "1"), cp="a", p=F(0),
                              relative_to="b", q=F(0))])
    assert auto_step(m.system, {}) == F(1, 2) / 3


def test_domains_equal_exact_on_a_tiny_model() -> None:
    m = _model([Duration(id="d", interval=_iv("1", "1.5"), from_cp="a", to_cp="b"),
                Speed(id="s", interval=_iv("0.25", None), from_cp="a", to_cp="b"),
                ValueChange(id="c", interval=_iv("0.25", "0.75"), from_cp="a", to_cp="b")],
               frozen=("a.t",))
    dom = FI.domains(m.system)
    assert dom.kind is DomainKind.LATTICE and dom.grid is not None
    assert dom.bounds == ExactBackend().domains(m.system).bounds
    res = FI.feasible(m.system, {"b.v": F(3, 4)})
    assert res.feasible and res.witness is not None
    assert evaluate(m.system.with_fixed({"b.v": F(3, 4)}), res.witness) == []


def test_infeasible_on_the_grid() -> None:
    m = _model([Duration(id="d", interval=_iv("3.5", None), from_cp="a", to_cp="b")],
               frozen=("a.t",))
    assert FI.feasible(m.system).status is Status.INFEASIBLE
    assert FI.domains(m.system).status is Status.INFEASIBLE


def test_large_grids_are_refused_naming_other_backends() -> None:
    m = _model([Duration(id="d", interval=_iv("0.001", None), from_cp="a", to_cp="b")])
    with pytest.raises(UnsupportedConstraintError, match=r"grid values.*accept it: .*lp"):
        FI.domains(m.system)
    with pytest.raises(UnsupportedConstraintError, match="max_points"):
        FiniteBackend(step="0.001").feasible(_model([]).system)


def test_too_many_variables_by_capability() -> None:
    assert FI.capabilities.max_variables is not None
    assert len(generate_scene(40).system.variables) > FI.capabilities.max_variables



def test_a_search_past_its_budget_is_refused_not_left_running() -> None:
    m = _model([Speed(id="s", interval=_iv("0.25", None), from_cp="a", to_cp="b")])
    assert FiniteBackend(step="0.25").domains(m.system).feasible
    with pytest.raises(UnsupportedConstraintError, match="budget of 50 row checks"):
        FiniteBackend(step="0.25", max_checks=50).domains(m.system)
