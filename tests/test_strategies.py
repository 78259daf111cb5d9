"""The strategy engine: registry, orders, and solve against every exact backend and interval.

The engine's answers are compared with a literal implementation of its definition
(ask the backend for the domain of each variable in turn, under the assignments so
far): with the exact backend they must be identical.
"""

from __future__ import annotations

import random
from collections.abc import Mapping
from dataclasses import replace
from fractions import Fraction

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import fesinc
from fesinc import strategies
from fesinc.backends import DomainKind, Domains, Result, Status, get, registrations
from fesinc.errors import DeadEndError, InconsistentError, ModelError
from fesinc.model import Model, Strategy, evaluate
from fesinc.model.linear import LinearSystem
from fesinc.strategies import resolve, solve, variable_order
from fesinc.testing.strategies_hypothesis import small_models
from tests.conftest import EXAMPLES

F = Fraction


def _available(names: tuple[str, ...]) -> list[str]:
    ok = {r.name for r in registrations() if r.availability().ok}
    return [n for n in names if n in ok]


EXACT = _available(("exact", "lp"))
BACKENDS = [*EXACT, *_available(("interval",))]
ALL_STRATEGIES = [Strategy(order=o, value=v, seed=7)
                  for o in strategies.orders() for v in strategies.values()]


def reference(model: Model, strategy: Strategy, backend: str,
              fixed: Mapping[str, Fraction] | None = None) -> dict[str, Fraction]:
    """The engine by its definition: one full domains call per variable."""
    b = get(backend)
    prev = model.assignment()
    assigned = {n: prev[n] for n in model.frozen_variables}
    assigned.update(fixed or {})
    choice = strategies.get_value(strategy.value)
    rng = random.Random(strategy.seed)
    for name in variable_order(model, strategy.order):
        if name in assigned:
            continue
        d = b.domains(model.system, assigned)
        lo, hi = d[name]
        assert lo is not None and hi is not None
        assigned[name] = choice.choose(lo, hi, prev[name], rng)
    return assigned


@st.composite
def perturbed(draw: st.DrawFn, model: Model) -> Model:
    """``model`` with some unfrozen values and times moved (CP order kept): still
    consistent, usually no longer satisfied."""
    frozen = model.frozen_variables
    values: dict[str, Fraction] = {}
    for cp in model.control_points:
        if f"{cp.id}.v" not in frozen and draw(st.booleans()):
            values[f"{cp.id}.v"] = cp.v + F(draw(st.integers(-4, 4)), 4)
        if f"{cp.id}.t" not in frozen and draw(st.booleans()):
            values[f"{cp.id}.t"] = cp.t + F(draw(st.integers(-2, 2)), 4)
    try:
        out = model.with_assignment(values)
    except ModelError:  # two CPs of a parameter at one time
        assume(False)
        raise
    order = [[c.id for c in cps] for cps in model.cps_by_parameter.values()]
    assume(order == [[c.id for c in cps] for cps in out.cps_by_parameter.values()])
    return out


# --- registry and orders --------------------------------------------------------------------

def test_names_are_listed_and_unknown_names_list_the_known_ones() -> None:
    assert strategies.orders() == ["time_first", "value_first", "left_to_right", "by_parameter"]
    assert strategies.values() == ["closest", "min", "max", "middle", "random"]
    with pytest.raises(ModelError, match="known orders: time_first, value_first"):
        strategies.get_order("sideways")
    with pytest.raises(ModelError, match="known value choices: closest, min"):
        strategies.get_value("nearest")
    model = fesinc.load(EXAMPLES / "smile.json")
    with pytest.raises(ModelError, match="unknown value choice 'nearest'"):
        solve(model, Strategy(value="nearest"), "interval")


def test_orders_sort_every_variable() -> None:
    model = fesinc.load(EXAMPLES / "smile.json")
    everything = sorted(model.variables)
    for name in strategies.orders():
        assert sorted(variable_order(model, name)) == everything
    tf = variable_order(model, "time_first")
    assert all(v.endswith(".t") for v in tf[:16]) and all(v.endswith(".v") for v in tf[16:])
    assert [model.cp[v[:-2]].t for v in tf[:16]] == sorted(model.cp[v[:-2]].t for v in tf[:16])
    vf = variable_order(model, "value_first")
    assert all(v.endswith(".v") for v in vf[:16])
    ltr = variable_order(model, "left_to_right")
    times = [model.cp[v[:-2]].t for v in ltr]
    assert times == sorted(times)
    bp = variable_order(model, "by_parameter")
    ranks = [[p.name for p in model.parameters].index(model.cp[v[:-2]].parameter) for v in bp]
    assert ranks == sorted(ranks)


def test_orders_combine_and_explicit_lists_come_first() -> None:
    model = fesinc.load(EXAMPLES / "smile.json")
    combined = variable_order(model, "by_parameter+value_first")
    first = [v for v in combined if model.cp[v[:-2]].parameter == "mouth_l_x"]
    assert combined[:8] == first
    assert all(v.endswith(".v") for v in first[:4]) and all(v.endswith(".t") for v in first[4:])
    explicit = variable_order(model, ("ry2.v", "ly0.t"))
    assert explicit[:2] == ["ry2.v", "ly0.t"]
    assert explicit[2:] == [v for v in variable_order(model, "time_first")
                            if v not in ("ry2.v", "ly0.t")]
    with pytest.raises(ModelError, match="unknown order 'nope'"):
        variable_order(model, "time_first+nope")


def test_a_registered_value_choice_is_usable_by_name() -> None:
    name = "test_upper_quarter"
    if name not in strategies.values():
        @strategies.value(name)
        def upper_quarter(lo: Fraction, hi: Fraction, prev: Fraction, rng: random.Random
                          ) -> Fraction:
            return lo + (hi - lo) * 3 / 4
    model = fesinc.load(EXAMPLES / "smile.json")
    out = solve(model, Strategy(value=name), "exact")
    assert not evaluate(out.system, out.assignment())
    assert out.assignment() == reference(model, Strategy(value=name), "exact")


# --- the engine against its definition --------------------------------------------------------

@pytest.mark.parametrize("strategy", ALL_STRATEGIES, ids=lambda s: f"{s.order}-{s.value}")
def test_engine_equals_its_definition_on_a_drag(strategy: Strategy) -> None:
    model = fesinc.load(EXAMPLES / "smile.json")
    fixed = {"ly1.t": F(13, 10)}
    got = resolve(model, strategy, "exact", fixed=fixed).model
    assert got.assignment() == reference(model, strategy, "exact", fixed)
    assert not evaluate(got.system, got.assignment())


@settings(max_examples=30)
@given(data=st.data())
def test_engine_equals_its_definition_on_random_models(data: st.DataObject) -> None:
    model = data.draw(small_models(consistent=True))
    assume(not evaluate(model.system, model.assignment()))
    model = data.draw(perturbed(model))
    strategy = data.draw(st.sampled_from(ALL_STRATEGIES))
    got = solve(model, strategy, "exact")
    assert got.assignment() == reference(model, strategy, "exact")


# --- solve on random models, every backend ------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
@settings(max_examples=25)
@given(data=st.data())
def test_solve_checks_exactly_and_keeps_frozen_values(backend: str, data: st.DataObject) -> None:
    model = data.draw(small_models(consistent=True))
    assume(not evaluate(model.system, model.assignment()))
    strategy = data.draw(st.sampled_from(ALL_STRATEGIES))
    model = replace(data.draw(perturbed(model)), strategy=strategy)
    try:
        out = solve(model, backend=backend)
    except DeadEndError as exc:  # allowed for outer domains only, and it must say so
        assert get(backend).capabilities.kind_for(model.system) is DomainKind.OUTER
        assert exc.backend == backend and exc.variable in model.variables
        return
    assert not evaluate(out.system, out.assignment())
    before, after = model.assignment(), out.assignment()
    for name in model.frozen_variables:
        assert after[name] == before[name]
    assert [c.id for c in out.control_points] == [c.id for c in model.control_points]
    assert out.constraints == model.constraints and out.frozen == model.frozen


@pytest.mark.parametrize("backend", BACKENDS)
@settings(max_examples=25)
@given(data=st.data())
def test_closest_leaves_a_satisfying_animation_untouched(backend: str,
                                                        data: st.DataObject) -> None:
    model = data.draw(small_models(consistent=True))
    assume(not evaluate(model.system, model.assignment()))
    order = data.draw(st.sampled_from(strategies.orders()))
    out = solve(model, Strategy(order=order, value="closest"), backend)
    assert out.assignment() == model.assignment()


@pytest.mark.parametrize("backend", BACKENDS)
def test_solve_on_the_examples(backend: str) -> None:
    for name in ("smile.json", "scene.json"):
        model = fesinc.load(EXAMPLES / name)
        assert solve(model, backend=backend) is model  # satisfied: kept as it is
        for value in ("min", "max", "middle", "random"):
            out = solve(model, Strategy(order="left_to_right", value=value, seed=1), backend)
            assert not evaluate(out.system, out.assignment())
            for var in model.frozen_variables:
                assert out.assignment()[var] == model.assignment()[var]


def test_random_is_reproducible() -> None:
    model = fesinc.load(EXAMPLES / "smile.json")
    a = solve(model, Strategy(value="random", seed=5), "exact").assignment()
    b = solve(model, Strategy(value="random", seed=5), "exact").assignment()
    c = solve(model, Strategy(value="random", seed=6), "exact").assignment()
    assert a == b and a != c


def test_solve_is_exported_and_takes_names_and_instances() -> None:
    model = fesinc.load(EXAMPLES / "smile.json").with_assignment({"ly1.v": F(9, 10)})
    out = fesinc.solve(model, None, get("exact"))
    assert not evaluate(out.system, out.assignment())
    assert out.assignment()["ly1.v"] == F(4, 5)  # closest: the peak's upper end


def test_inconsistent_pins_are_refused_with_the_conflict() -> None:
    model = fesinc.load(EXAMPLES / "smile.json")
    with pytest.raises(InconsistentError) as err:
        resolve(model, None, "exact", fixed={"ly0.v": F(1, 2)})  # rest0 says 0
    assert "rest0" in err.value.conflict


# --- outer backends: a dead end is named ---------------------------------------------------------

class _Blind:
    """An outer backend that cannot find witnesses: interval's domains, no feasibility."""

    name = "blind"
    capabilities = get("interval").capabilities

    def __init__(self) -> None:
        self.inner = get("interval")

    def feasible(self, system: LinearSystem, fixed: Mapping[str, Fraction] = {}) -> Result:
        return Result(Status.UNKNOWN, self.name)

    def domains(self, system: LinearSystem, fixed: Mapping[str, Fraction] = {}) -> Domains:
        d = self.inner.domains(system, fixed)
        return replace(d, backend=self.name)


def test_an_outer_dead_end_names_the_variable_and_suggests_an_exact_backend() -> None:
    # DESIGN.md's counterexample: propagation leaves v1 in [0, 1], the truth is [0, 0.8];
    # the animation breaks "rise", so no exact witness is known to fall back on
    doc = {"fesinc": 1, "duration": 10, "min_gap": 0.1,
           "parameters": [{"name": "p", "range": [0, 1]}],
           "control_points": [{"id": "a", "parameter": "p", "t": 1, "v": 0},
                              {"id": "b", "parameter": "p", "t": 3, "v": 0}],
           "constraints": [{"id": "gap", "type": "duration", "from": "a", "to": "b",
                            "in": [2, 3]},
                           {"id": "rise", "type": "speed", "from": "a", "to": "b",
                            "in": [0.1, None]}]}
    import json

    model = fesinc.loads(json.dumps(doc))
    strategy = Strategy(order=("a.v", "b.v"), value="max")
    with pytest.raises(DeadEndError) as err:
        solve(model, strategy, _Blind())
    assert err.value.backend == "blind" and err.value.variable in ("a.v", "b.v")
    assert "exact" in str(err.value)
    # with an exact backend the same strategy finds the true maximum
    out = solve(model, strategy, "exact")
    assert out.assignment()["a.v"] == F(4, 5)
    # and interval itself, which finds witnesses, recovers instead of dead-ending
    fine = solve(model, strategy, "interval")
    assert not evaluate(fine.system, fine.assignment())
