"""The editing session: transactions, refusals that change nothing, moves, undo/redo, files."""

from __future__ import annotations

import json
import warnings
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import fesinc
from fesinc.backends import get
from fesinc.errors import FesincError, InconsistentError, ModelError
from fesinc.io.jsonformat import constraint_from_json
from fesinc.model import Strategy, evaluate
from fesinc.session import InstanceWarning, Session
from fesinc.testing.strategies_hypothesis import small_models
from tests.conftest import EXAMPLES
from tests.test_strategies import BACKENDS, EXACT

F = Fraction


def snapshot(s: Session) -> tuple[Any, ...]:
    """Everything a refused operation must leave as it was."""
    return (s.model, s.domains, s.backend, s.history, s.future, s.can_undo, s.can_redo,
            s.dirty, s.path, s.instances)


def satisfied(s: Session) -> bool:
    return not evaluate(s.model.system, s.model.assignment())


def con(s: Session, obj: dict[str, Any]) -> Any:
    return constraint_from_json(obj, s.model)


# --- the scripted session of the issue ---------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
def test_scripted_editing_session(backend: str, tmp_path: Path) -> None:
    path = tmp_path / "smile.json"
    path.write_text((EXAMPLES / "smile.json").read_text())
    s = Session.load(path, backend)
    assert not s.dirty and not s.can_undo
    original = s.model

    # insert a second smile from the block library at 2 s
    inst = s.insert_block("smile", 2, prefix="s2_")
    assert inst.name == "s2" and inst.block == "smile" and inst.at == 2
    assert s.model.cp["s2_ly0"].t == 2 and s.model.cp["s2_ly3"].t == 4
    assert s.dirty and satisfied(s)
    # the second smile's points interleave with the first one's on each parameter
    order = [c.id for c in s.model.cps_by_parameter["mouth_l_y"]]
    assert order.index("s2_ly0") < order.index("ly3") < order.index("s2_ly2")

    # freeze the first smile (one operation)
    first = [c.id for c in original.control_points]
    s.freeze(*first)
    for cp in first:
        lo, hi = s.domains[f"{cp}.t"]
        assert lo == hi == original.cp[cp].t

    # drag a CP of the second smile: past its domain in time, inside in value
    frozen_first = s.model
    _, thi = s.domains["s2_ly1.t"]
    assert thi is not None
    r = s.move("s2_ly1", t=thi + 1, v=F(7, 10))
    assert r.requested == {"s2_ly1.t": thi + 1, "s2_ly1.v": F(7, 10)}
    assert r.applied["s2_ly1.t"] == thi and r.applied["s2_ly1.v"] == F(7, 10)
    assert s.model.cp["s2_ly1"].t == thi and satisfied(s)
    assert "s2_ry1.t" in r.changed  # synchronised with the left corner
    for cp in first:
        assert s.model.cp[cp] == original.cp[cp]

    # a symmetry constraint: the right corner rises exactly as high as the left one
    sym = s.add_constraint(con(s, {"id": "symmetry", "type": "linear",
                                   "terms": {"s2_ly1.v": 1, "s2_ry1.v": -1}, "in": [0, 0]}))
    assert sym == "symmetry" and s.model.cp["s2_ry1"].v == s.model.cp["s2_ly1"].v
    after_sym = s.model

    # a contradictory one: refused, state unchanged, conflict named
    before = snapshot(s)
    with pytest.raises(InconsistentError) as err:
        s.add_constraint(con(s, {"id": "lopsided", "type": "linear",
                                 "terms": {"s2_ly1.v": 1, "s2_ry1.v": -1}, "in": [0.1, 0.2]}))
    assert "lopsided" in err.value.conflict and "symmetry" in err.value.conflict
    assert snapshot(s) == before

    # undo twice (the symmetry, the drag), redo once (the drag)
    assert s.history[-2:] == ("move s2_ly1", "add constraint symmetry")
    assert s.undo() and s.undo()
    assert "symmetry" not in s.model.constraint
    assert s.model == frozen_first and s.model.cp["s2_ly1"].t == F(12, 5)  # as inserted
    assert s.redo()
    assert s.model.cp["s2_ly1"].t == thi and "symmetry" not in s.model.constraint
    assert s.future == ("add constraint symmetry",)
    dragged = s.model

    # save, load, compare
    assert s.save() == path and not s.dirty
    again = Session.load(path, backend)
    assert again.model == dragged
    assert again.domains.bounds == s.domains.bounds
    assert [i.name for i in again.instances] == ["s2"]
    assert s.redo() and s.model == after_sym and s.dirty


# --- refusals change nothing ---------------------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
def test_every_refused_operation_leaves_the_state_exactly(backend: str) -> None:
    s = Session(fesinc.load(EXAMPLES / "smile.json"), backend)
    s.move("ly1", v=F(1, 2))  # some history to keep
    before = snapshot(s)
    bad = [
        lambda: s.add_constraint(con(s, {"id": "late", "type": "time_range", "cp": "ly0",
                                          "in": [3, 3.5]})),
        lambda: s.modify_constraint("apply", con(s, {"id": "apply", "type": "duration",
                                                      "from": "ly0", "to": "ly1",
                                                      "in": [5, 6]})),  # past the end
        lambda: s.modify_constraint("peak", con(s, {"type": "value_range", "cp": "ly1",
                                                     "in": [0.3, 0.9]})),  # another id
        lambda: s.add_cp("mouth_l_y", F(1, 2), 0),  # at ly0's time: ambiguous order
        lambda: s.delete_cp("ly1"),  # named by constraints
        lambda: s.delete_constraint("nope"),
        lambda: s.unfreeze("ly1"),
        lambda: s.move("nope", t=1),
        lambda: s.insert_block("smile", 0, prefix=""),  # ids collide
        lambda: s.set_strategy(Strategy(order="sideways")),
        lambda: s.set_backend("no-such-backend"),
        lambda: s.delete_instance("nope"),
    ]
    for op in bad:
        with pytest.raises(FesincError):
            op()
        assert snapshot(s) == before


def test_a_refused_insertion_names_the_conflict() -> None:
    s = Session(fesinc.load(EXAMPLES / "smile.json"), "exact")
    s.freeze(*[c.id for c in s.model.control_points])
    before = snapshot(s)
    with pytest.raises(InconsistentError) as err:
        s.insert_block("smile", F(7, 2), prefix="x_")  # a smile lasts >= 0.9 s: past 4 s
    assert err.value.conflict
    assert "x_start" in err.value.conflict and "x_hold" in err.value.conflict
    assert snapshot(s) == before


# --- moves ---------------------------------------------------------------------------

def _free_variables(s: Session) -> list[str]:
    return [v for v in s.model.variables if v not in s.model.frozen_variables]


@pytest.mark.parametrize("backend", EXACT)
@settings(max_examples=20)
@given(data=st.data())
def test_moving_inside_the_domain_always_succeeds_outside_clamps(
        backend: str, data: st.DataObject) -> None:
    model = data.draw(small_models(consistent=True))
    assume(not evaluate(model.system, model.assignment()))
    s = Session(model, backend)
    free = _free_variables(s)
    assume(free)
    var = data.draw(st.sampled_from(free))
    cp, coord = var.split(".")
    lo, hi = s.domains[var]
    assert lo is not None and hi is not None
    tol = get(backend).capabilities.tolerance
    inside = lo + (hi - lo) * F(data.draw(st.integers(0, 8)), 8)
    for target, expected in ((lo, lo), (hi, hi), (inside, inside),
                             (lo - 1, lo), (hi + 1, hi)):
        r = s.move(cp, **{coord: target})
        assert abs(r.applied[var] - expected) <= tol
        assert abs(s.model.assignment()[var] - expected) <= tol
        assert satisfied(s)
        for name in model.frozen_variables:
            assert s.model.assignment()[name] == model.assignment()[name]
        assert s.domains.bounds == Session(s.model, backend).domains.bounds


@pytest.mark.parametrize("backend", BACKENDS)
def test_drags_on_a_generated_scene(backend: str) -> None:
    from fesinc.testing.scenes import generate_scene

    s = Session(generate_scene(100, seed=3), backend)
    free = [c.id for c in s.model.control_points
            if f"{c.id}.t" not in s.model.frozen_variables
            and f"{c.id}.v" not in s.model.frozen_variables]
    for k, cp in enumerate(free[::7]):
        tlo, thi = s.domains[f"{cp}.t"]
        vlo, vhi = s.domains[f"{cp}.v"]
        assert None not in (tlo, thi, vlo, vhi)
        s.move(cp, t=tlo if k % 2 else thi, v=(vlo + vhi) / 2)  # type: ignore[operator]
        assert satisfied(s)


def test_moving_a_frozen_point_changes_nothing() -> None:
    s = Session(fesinc.load(EXAMPLES / "smile.json"), "exact")
    s.freeze("ly1.t")
    n = len(s.history)
    r = s.move("ly1", t=F(3, 2))
    assert r.applied == {"ly1.t": F(9, 10)} and r.changed == ()
    assert len(s.history) == n


# --- the other operations, each undoable -------------------------------------------

def test_history_beyond_the_kept_steps_keeps_models_and_restores_exact_domains(
        tmp_path: Path) -> None:
    """Undo steps older than ``history_kept`` drop their domains (a state's memory is
    mostly its certificates); undoing and redoing into them gives back the very domains
    they had, and ``dirty`` still knows the saved state."""
    s = Session(fesinc.load(EXAMPLES / "smile.json"), "lp")
    s.history_kept = 1
    seen = [(s.model, s.domains.bounds)]
    for edit in (lambda: s.freeze("ly1.t"), lambda: s.move("ly2", v=F(3, 5)),
                 lambda: s.freeze("ly3"), lambda: s.set_backend("interval"),
                 lambda: s.unfreeze("ly1.t")):
        edit()
        seen.append((s.model, s.domains.bounds))
        if len(seen) == 2:
            s.save(tmp_path / "saved.json")
    assert len(s.history) == 5
    assert [state.domains is None for _, state in s._undo] == [True] * 4 + [False]
    saved = seen[1][0]
    back = [(s.model, s.domains.bounds, s.dirty)]
    while s.undo():
        back.append((s.model, s.domains.bounds, s.dirty))
    assert [(m, b) for m, b, _ in back[::-1]] == seen
    assert [dirty for m, _, dirty in back] == [m is not saved for m, _, _ in back]
    assert s.domains.certificates is not None  # carried back, certified again
    while s.redo():
        assert s.domains.bounds == next(b for m, b in seen if m is s.model)
    assert s.model is seen[-1][0] and s.dirty


def test_operations_and_their_undo() -> None:
    s = Session(fesinc.load(EXAMPLES / "smile.json"), "exact")
    states = [s.model]

    cid = s.add_cp("mouth_l_y", F(3), F(1, 10))
    assert cid == "mouth_l_y_1" and s.model.cp[cid].t == 3
    states.append(s.model)
    new = s.add_constraint(con(s, {"type": "value_range", "cp": cid, "in": [0, 0.05]}))
    assert new == f"value_range_{cid}" and s.model.cp[cid].v == F(1, 20)  # re-solved
    states.append(s.model)
    s.modify_constraint(new, con(s, {"id": new, "type": "value_range", "cp": cid,
                                     "in": [0.2, 0.3]}))
    assert s.model.cp[cid].v == F(1, 5)
    states.append(s.model)
    s.delete_constraint(new)
    states.append(s.model)
    s.freeze("ly1.t")
    states.append(s.model)
    s.freeze("ly1")
    assert s.model.frozen == ("ly1",)
    states.append(s.model)
    s.unfreeze("ly1.v")
    assert s.model.frozen == ("ly1.t",)
    states.append(s.model)
    s.set_strategy(Strategy(order="by_parameter", value="closest"))
    states.append(s.model)
    s.set_backend("interval")
    assert s.backend.name == "interval" and s.domains.backend == "interval"
    states.append(s.model)
    s.delete_cp(cid)
    states.append(s.model)
    with pytest.raises(ModelError, match=r"rest0.*cascade"):
        s.delete_cp("ly0")
    s.delete_cp("ly0", cascade=True)
    assert "ly0" not in s.model.cp and "rest0" not in s.model.constraint
    assert "apply" not in s.model.constraint and "sync0" not in s.model.constraint
    states.append(s.model)

    seen = [s.model]
    while s.undo():
        seen.append(s.model)
    assert seen[::-1] == states
    assert s.backend.name == "exact" and not s.can_undo
    while s.redo():
        pass
    assert "ly0" not in s.model.cp and s.backend.name == "interval"


def test_block_instances_in_a_session() -> None:
    s = Session(fesinc.load(EXAMPLES / "scene.json"), "interval")
    assert [i.name for i in s.instances] == ["s1", "b1", "r1", "s2", "b2", "b3"]
    assert s.instance_of("b3_l1") is not None and s.instance_of("b3_l1").name == "b3"
    with pytest.warns(InstanceWarning, match="b3"):
        s.delete_cp("b3_l3", cascade=True)
    b3 = next(i for i in s.instances if i.name == "b3")
    assert "b3_l3" not in b3.control_points and "b3_open" not in b3.constraints
    s.delete_instance("b3")
    assert not any(c.startswith("b3_") for c in s.model.cp)
    assert not any(c.startswith("b3_") for c in s.model.constraint)
    assert [i.name for i in s.instances] == ["s1", "b1", "r1", "s2", "b2"]
    # an instance whose points other constraints name: refused unless cascade
    with pytest.raises(ModelError, match="greet"):
        s.delete_instance("r1")
    s.delete_instance("r1", cascade=True)
    assert "greet" not in s.model.constraint and "r1_l0.t" not in s.model.frozen
    assert satisfied(s)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s.undo()
    assert "greet" in s.model.constraint


def test_opening_a_broken_animation_resolves_it_and_an_inconsistent_one_is_refused(
        tmp_path: Path) -> None:
    model = fesinc.load(EXAMPLES / "smile.json").with_assignment({"ly1.v": F(9, 10)})
    s = Session(model, "exact")
    assert satisfied(s) and s.model.cp["ly1"].v == F(4, 5) and s.dirty
    doc = json.loads((EXAMPLES / "smile.json").read_text())
    doc["constraints"].append({"id": "never", "type": "value_range", "cp": "ly1",
                               "in": [0.9, 1]})
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(InconsistentError) as err:
        Session.load(bad, "exact")
    assert set(err.value.conflict) == {"never", "peak"}


def test_save_needs_a_path_and_is_atomic(tmp_path: Path) -> None:
    s = Session(fesinc.load(EXAMPLES / "smile.json"), "interval")
    with pytest.raises(FesincError, match="path"):
        s.save()
    s.move("ly1", v=F(1, 2))
    target = tmp_path / "out.json"
    assert s.save(target) == target and s.path == target and not s.dirty
    assert fesinc.load(target) == s.model
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]
    s.undo()
    assert s.dirty
    s.redo()
    assert not s.dirty
    with pytest.raises(FesincError, match="cannot write"):
        s.save(tmp_path / "missing" / "x.json")
    assert s.path == target


@pytest.mark.parametrize("backend", EXACT)
def test_a_degenerate_point_domain_is_reached_with_every_exact_backend(backend: str) -> None:
    """At c0.t = 58/15 the other times are forced to single points (3.9 and 4); a float
    backend may lose such a point, the witness keeps it (found by hypothesis)."""
    doc = {"fesinc": 1, "duration": 4, "min_gap": 0.1,
           "parameters": [{"name": "p0", "range": [-1, 1]}, {"name": "p1", "range": [-1, 1]}],
           "control_points": [{"id": "c0", "parameter": "p0", "t": 0, "v": -1},
                              {"id": "c1", "parameter": "p1", "t": 0.5, "v": -1},
                              {"id": "c2", "parameter": "p1", "t": 1, "v": -1}],
           "constraints": [{"id": "k0", "type": "relative_duration", "span": ["c1", "c0"],
                            "relative_to": ["c0", "c2"], "in": [None, -0.25]}]}
    s = Session(fesinc.loads(json.dumps(doc)), backend)
    assert s.domains["c0.t"] == (0, F(58, 15))
    r = s.move("c0", t=5)
    assert r.applied == {"c0.t": F(58, 15)}
    assert s.model.cp["c1"].t == F(39, 10) and s.model.cp["c2"].t == 4 and satisfied(s)


def test_a_conflict_the_backend_cannot_explain_is_explained_by_one_that_can() -> None:
    """interval refutes this addition (its box empties on ratio and speed rows) with no
    negative cycle to name: its conflict is refuted by propagation but not irreducible, so
    the session has a backend that explains irreducibly reduce it, never guesses."""
    from fesinc.backends.exact import irreducible_conflict, is_feasible
    from fesinc.errors import InconsistentError
    from fesinc.io import loads
    from fesinc.io.jsonformat import constraint_from_json

    model = loads('''{"fesinc": 1, "duration": 10, "fps": 25,
      "parameters": [{"name": "p", "range": [0, 1]}, {"name": "q", "range": [0, 1]},
                     {"name": "r", "range": [0, 1]}],
      "control_points": [{"id": "c0", "parameter": "p", "t": 0, "v": 0},
                         {"id": "c1", "parameter": "q", "t": 1, "v": 0},
                         {"id": "c2", "parameter": "r", "t": 3, "v": 0}],
      "constraints": [
        {"id": "rel", "type": "relative_duration", "span": ["c1", "c2"],
         "relative_to": ["c0", "c1"], "in": [2, null]},
        {"id": "g", "type": "duration", "from": "c0", "to": "c1", "in": [1, null]},
        {"id": "vr", "type": "value_range", "cp": "c2", "in": [0, 0.1]}],
      "frozen": ["c0.t"]}''')
    session = Session(model, backend="interval")
    speed = constraint_from_json({"id": "sp", "type": "speed", "from": "c0", "to": "c2",
                                  "in": [0.5, None]}, model)
    with pytest.raises(InconsistentError) as info:
        session.add_constraint(speed)
    conflict = info.value.conflict
    assert "sp" in conflict
    system = session.model.with_constraints([*session.model.constraints, speed]).system
    assert not is_feasible(system.only(conflict))
    assert irreducible_conflict(system, conflict) == conflict
    assert session.model == model
