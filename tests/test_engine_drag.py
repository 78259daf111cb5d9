"""The drag path (``Session.move``: the session's domains, the order carried from move to
move, a walk over the variables that change only) gives exactly what the engine's
definition gives: the target clamped into its domain (``t`` then ``v``), then every other
variable in the strategy's order at the point of its domain (under the ones placed
before) closest to its previous value.
"""

from __future__ import annotations

import random
from collections.abc import Mapping
from dataclasses import replace
from fractions import Fraction

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fesinc.backends import get, registrations
from fesinc.model import Model, evaluate
from fesinc.session import Session
from fesinc.strategies import engine, resolve, variable_order
from fesinc.strategies.values import clamp
from fesinc.testing.scenes import generate_scene
from fesinc.testing.strategies_hypothesis import small_models

F = Fraction
BACKEND = next(n for n in ("exact", "lp")
               if any(r.name == n and r.availability().ok for r in registrations()))


def by_definition(model: Model, targets: Mapping[str, Fraction]) -> dict[str, Fraction]:
    """The drag by its definition: one whole-system domains call per variable."""
    b = get(BACKEND)
    prev = model.assignment()
    placed = {n: prev[n] for n in model.frozen_variables}
    todo = [*targets, *variable_order(model, model.strategy.order)]
    for name in todo:
        if name in placed:
            continue
        lo, hi = b.domains(model.system, placed)[name]
        assert lo is not None and hi is not None
        placed[name] = clamp(targets.get(name, prev[name]), lo, hi)
    return placed


def fresh(model: Model) -> Model:
    """The same model with nothing derived yet (no system, no order keys)."""
    return replace(model, control_points=tuple(model.control_points))


@st.composite
def drags(draw: st.DrawFn, model: Model) -> list[tuple[str, Fraction, Fraction]]:
    """A few moves of random points to random places (some outside their domains)."""
    ids = [c.id for c in model.control_points]
    out = []
    for _ in range(draw(st.integers(1, 3))):
        cp = draw(st.sampled_from(ids))
        t = F(draw(st.integers(-2, 4 * int(model.duration) + 2)), 4)
        v = F(draw(st.integers(-8, 8)), 4)
        out.append((cp, t, v))
    return out


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_drags_equal_the_definition(data: st.DataObject) -> None:
    _drags_equal_the_definition(data, data.draw(small_models(consistent=True)))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_drags_pushing_chains_equal_the_definition(data: st.DataObject) -> None:
    """More points and constraints: a drag pushes its neighbours along their rows."""
    model = data.draw(small_models(max_cps=7, max_constraints=7, consistent=True))
    _drags_equal_the_definition(data, model)


def _drags_equal_the_definition(data: st.DataObject, model: Model) -> None:
    session = Session(model, BACKEND)
    for cp, t, v in data.draw(drags(model)):
        before = fresh(session.model)
        targets = {f"{cp}.t": t, f"{cp}.v": v}
        expected = by_definition(before, targets)
        plain = resolve(before, targets=targets, backend=BACKEND).model  # no domains given
        session.move(cp, t=t, v=v)
        assert session.model.assignment() == expected
        assert plain.assignment() == expected
        assert not evaluate(fresh(session.model).system, expected)


def test_a_drag_on_a_scene_changes_few_and_keeps_the_order() -> None:
    model = generate_scene(100)
    session = Session(model, "lp")
    frozen = model.frozen_variables
    cp = next(c for c in model.control_points
              if f"{c.id}.t" not in frozen and f"{c.id}.v" not in frozen)
    (tlo, thi), (vlo, vhi) = session.domains[f"{cp.id}.t"], session.domains[f"{cp.id}.v"]
    assert None not in (tlo, thi, vlo, vhi)
    t, v = (tlo + thi) / 2, (vlo + vhi) / 2  # type: ignore[operator]
    plain = resolve(fresh(model), targets={f"{cp.id}.t": t, f"{cp.id}.v": v}, backend="lp")
    result = session.move(cp.id, t=t, v=v)
    assert session.model.assignment() == plain.model.assignment()
    assert set(result.changed) <= set(plain.changed)
    order = variable_order(session.model, session.model.strategy.order)
    assert order == variable_order(fresh(session.model), session.model.strategy.order)


def test_drags_on_a_scene_equal_the_neighbourhood_walk(monkeypatch: pytest.MonkeyPatch) -> None:
    """On a generated scene (every row kind, pushes along chains), the local simplex's
    drags equal the neighbourhood walk's (the backend's domains on growing balls)."""
    model = generate_scene(100)
    session = Session(model, "lp")
    frozen = model.frozen_variables
    free = [c.id for c in model.control_points
            if f"{c.id}.t" not in frozen and f"{c.id}.v" not in frozen]
    rng = random.Random(3)
    for _ in range(8):
        cp = rng.choice(free)
        (tlo, thi), (vlo, vhi) = session.domains[f"{cp}.t"], session.domains[f"{cp}.v"]
        assert None not in (tlo, thi, vlo, vhi)
        t = tlo + (thi - tlo) * F(rng.randrange(-10, 111), 100)  # type: ignore[operator]
        v = vlo + (vhi - vlo) * F(rng.randrange(-10, 111), 100)  # type: ignore[operator]
        before, targets = session.model, {f"{cp}.t": t, f"{cp}.v": v}
        with monkeypatch.context() as m:
            m.setattr(engine, "LOCAL_SIMPLEX", False)
            expected = resolve(before, targets=targets, backend="lp",
                               domains=session.domains, suspects=targets).model
        session.move(cp, t=t, v=v)
        assert session.model.assignment() == expected.assignment()


fractions = st.builds(F, st.integers(-40, 40), st.integers(1, 12))
coefficients = fractions.filter(bool)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), coefficients), min_size=1, max_size=4,
                unique_by=lambda term: term[0]),
       st.none() | fractions, st.none() | fractions,
       st.lists(fractions, min_size=4, max_size=4), st.booleans())
def test_the_integer_row_check_is_the_rational_one(terms: list[tuple[int, Fraction]],
                                                   lo: Fraction | None, hi: Fraction | None,
                                                   x: list[Fraction], tight: bool) -> None:
    """The exact look of the walk's row check (integers, cross-multiplied) says a row is
    broken exactly when the row's own rational evaluation does, ends attained included."""
    from fesinc.model.linear import LinearSystem, Row, Source

    row = Row(tuple(terms), lo, hi, "r", Source.CONSTRAINT)
    if tight:  # the value on an end: where the float look defers to the exact one
        row = Row(row.terms, row.value(x), hi, "r", Source.CONSTRAINT)
    graph = engine._Graph(LinearSystem(tuple(f"x{i}" for i in range(4)), (row,)))
    assert engine._exactly_broken(graph.int_rows[0], x) == (row.violation(row.value(x)) > 0)
