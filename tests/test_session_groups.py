"""Group moves, retiming, paste and block insertion that shifts to fit (the editor's
multi-selection, issue 14), on the session."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fesinc
from fesinc.backends import get
from fesinc.errors import InconsistentError, ModelError
from fesinc.model.linear import evaluate
from fesinc.session import SHIFT, Session
from fesinc.testing.scenes import generate_scene

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
GROUP = ["s1_ly1.t", "s1_ly2.t", "s1_ry1.t"]


@pytest.fixture
def scene() -> Session:
    return Session.load(EXAMPLES / "scene.json")


def _shift_feasible(s: Session, variables: list[str], d: Fraction) -> bool:
    values = s.model.assignment()
    fixed = {v: values[v] + d for v in variables}
    return fesinc.backends.registry.get("exact").feasible(s.model.system, fixed).feasible


def test_group_domain_is_the_projection_of_the_common_shift(scene: Session) -> None:
    lo, hi = scene.group_domain(GROUP)
    assert lo is not None and hi is not None and lo < 0 < hi
    # its ends are attained and nothing beyond them is, judged by the exact backend
    assert _shift_feasible(scene, GROUP, lo) and _shift_feasible(scene, GROUP, hi)
    step = Fraction(1, 1000)
    assert not _shift_feasible(scene, GROUP, hi + step)
    assert not _shift_feasible(scene, GROUP, lo - step)
    # narrower than (or equal to) every member's own time domain shifted
    for v in GROUP:
        own = scene.domains.bounds[v]
        x = scene.model.assignment()[v]
        assert own[0] is not None and own[1] is not None
        assert own[0] - x <= lo and hi <= own[1] - x


def test_shift_group_clamps_to_the_group_domain_and_keeps_the_rest_valid(scene: Session) -> None:
    before = scene.model.assignment()
    _, hi = scene.group_domain(GROUP)
    assert hi is not None
    r = scene.shift_group(GROUP, 5)
    assert r.requested["s1_ly1.t"] == before["s1_ly1.t"] + 5
    for v in GROUP:
        assert r.applied[v] == before[v] + hi
        assert scene.model.assignment()[v] == before[v] + hi
    assert evaluate(scene.model.system, scene.model.assignment()) == []
    assert scene.history[-1] == "move 3 coordinates"
    assert scene.undo() and scene.model.assignment() == before


def test_scaling_times_that_breaks_a_constraint_is_refused_and_changes_nothing(
        scene: Session) -> None:
    before = scene.model
    with pytest.raises(InconsistentError) as err:
        scene.scale_times(["s1_ly1", "s1_ly2"], 0, 3)
    assert "s1_apply" in err.value.conflict
    assert scene.model is before and not scene.can_undo
    anchor = scene.model.cp["s1_ly1"].t
    r = scene.scale_times(["s1_ly1", "s1_ly2"], anchor, Fraction(11, 10))
    t1, t2 = before.cp["s1_ly1"].t, before.cp["s1_ly2"].t
    assert r.applied == {"s1_ly1.t": t1, "s1_ly2.t": anchor + Fraction(11, 10) * (t2 - t1)}
    assert evaluate(scene.model.system, scene.model.assignment()) == []
    with pytest.raises(ModelError):
        scene.scale_times(["s1_ly1"], 0, 0)


def test_add_cps_is_one_transaction(scene: Session) -> None:
    ids = scene.add_cps([("mouth_l_y", "9.9", "0.1"), ("mouth_r_y", "9.9", "0.1")])
    assert ids == ["mouth_l_y_1", "mouth_r_y_1"]
    assert scene.history[-1] == "add 2 points"
    before = scene.model
    t = before.cp["s1_ly1"].t
    with pytest.raises(ModelError):  # at the time of an existing key: refused, all of it
        scene.add_cps([("mouth_l_y", "9.8", "0"), ("mouth_l_y", t, "0")])
    assert scene.model is before


@pytest.mark.parametrize(("block", "at"), [("smile", "4.2"), ("brow_raise", "4.2"),
                                           ("brow_raise", "4.5"), ("smile", "5.6")])
def test_a_colliding_block_goes_to_the_nearest_start_that_fits(
        scene: Session, block: str, at: str) -> None:
    with pytest.raises(ModelError, match="both at"):
        scene.insert_block(block, at)
    inst, start = scene.insert_block_fitting(block, at)
    assert start != Fraction(at)
    fps = scene.model.fps
    assert (start - Fraction(at)) * fps == round((start - Fraction(at)) * fps)
    assert inst.at == start
    assert evaluate(scene.model.system, scene.model.assignment()) == []
    # nothing nearer on the frame grid fits
    scene.undo()
    k = abs(start - Fraction(at)) * fps
    for j in range(int(k)):
        for s in (Fraction(at) + j / fps, Fraction(at) - j / fps):
            with pytest.raises((ModelError, InconsistentError)):
                scene.insert_block(block, s)


def test_a_block_that_fits_goes_where_asked(scene: Session) -> None:
    inst, start = scene.insert_block_fitting("blink", "4.2")
    assert start == Fraction("4.2") == inst.at


def test_group_why_names_what_stops_the_group(scene: Session) -> None:
    why = scene.group_why(GROUP, "hi")
    assert "s1_apply" in why and not any(o.startswith("group:") for o in why)
    # dropping what it names frees the group beyond that end
    _, hi = scene.group_domain(GROUP)
    assert hi is not None
    assert "s1_apply" in scene.model.constraint
    scene.delete_constraint("s1_apply")
    _, freer = scene.group_domain(GROUP)
    assert freer is None or freer > hi
    with pytest.raises(ModelError):
        scene.group_why(GROUP, "up")


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**16), picks=st.lists(st.integers(0, 10**6), min_size=1,
                                                   max_size=3), end=st.sampled_from(["lo", "hi"]))
def test_group_why_names_rows_that_alone_hold_the_end(seed: int, picks: list[int],
                                                      end: str) -> None:
    """On generated scenes (general linear rows: the shift's own certified end, not the
    whole model's), the origins named, with the group's ties, stop the group exactly
    where the whole model does."""
    s = Session(generate_scene(40, seed=seed), "lp")
    names = s.model.system.variables
    group = list(dict.fromkeys(names[k % len(names)] for k in picks))
    lo, hi = s.group_domain(group)
    whole = lo if end == "lo" else hi
    why = s.group_why(group, end)
    if whole is None:
        assert why == ()
        return
    system, _ = s._shift_system(group)
    alone = system.only([*why, *(f"group:{v}" for v in group)])
    got = get("lp").domains(alone).bounds[SHIFT]
    assert (got[0] if end == "lo" else got[1]) == whole
