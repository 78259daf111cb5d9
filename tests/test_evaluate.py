"""The single exact evaluator on satisfied and violated assignments."""

from __future__ import annotations

from fractions import Fraction as F

import pytest

from fesinc.errors import ModelError
from fesinc.io import load, loads
from fesinc.model import ControlPoint, Source, evaluate

from .conftest import EXAMPLES
from .test_format import README_EXAMPLE


@pytest.mark.parametrize("name", ["smile.json", "scene.json"])
def test_examples_satisfy_their_constraints(name: str) -> None:
    model = load(EXAMPLES / name)
    assert evaluate(model.system, model.assignment()) == []


def test_violations_are_exact_and_per_origin() -> None:
    m = loads(README_EXAMPLE)
    x = m.assignment()
    assert evaluate(m.system, x) == []
    # ly1 at t=0.7: c1 (t in [0.2, 0.6]) violated by exactly 1/10, the sync c8 by 3/10,
    # the speed c7 still fine (0.6/0.7 <= 2.5), ly1->ly2 duration c3 (>= 0.5) by 0
    x["ly1.t"] = F(7, 10)
    got = {v.origin: v.amount for v in evaluate(m.system, x)}
    assert got == {"c1": F(1, 10), "c8": F(3, 10)}
    # a value change of -0.3 breaks c4 ([-0.1, 0]) by 1/5; the ratio row of c6 (ry1 / ly1 in
    # [0.9, 1.1]) breaks by |0.6 - 1.1 * 0.3| = 0.27 in the row's own units
    x = m.assignment()
    x["ly2.v"] = F(3, 10)
    x["ly1.v"] = F(3, 10) + F(3, 10)
    x["ry1.v"] = F(6, 10)
    assert {v.origin for v in evaluate(m.system, x)} == {"c4"}
    x["ly1.v"] = F(3, 10)
    x["ly2.v"] = F(3, 10)
    got = {v.origin: v.amount for v in evaluate(m.system, x)}
    assert got == {"c6": F(27, 100)}


def test_implicit_and_frozen_violations() -> None:
    m = loads(README_EXAMPLE)
    x = m.assignment()
    x["ly0.t"] = F(-1, 2)  # frozen at 0 and before the start of the animation
    x["ly3.v"] = F(3, 2)  # outside the range [-1, 1]
    got = {v.origin: (v.amount, v.source) for v in evaluate(m.system, x)}
    assert got["time:ly0"] == (F(1, 2), Source.IMPLICIT)
    assert got["frozen:ly0.t"] == (F(1, 2), Source.FROZEN)
    assert got["value:ly3"] == (F(1, 2), Source.IMPLICIT)
    # c5: (t3 - t2) / (t1 - t0) >= 1 with t0 = -1/2: 0.8 - 1 * 0.9 -> short by exactly 1/10
    assert got["c5"] == (F(1, 10), Source.CONSTRAINT)
    assert "c7" not in got  # speed 0.6 / 0.9 <= 2.5


def test_order_rows_follow_the_current_times() -> None:
    m = loads(README_EXAMPLE)
    x = m.assignment()
    x["ly2.t"] = x["ly1.t"] + F(1, 100)  # closer than min_gap 0.04
    got = {v.origin: v.amount for v in evaluate(m.system, x)}
    assert got["order:ly1<ly2"] == F(3, 100)


def test_tolerance_hides_small_violations() -> None:
    m = loads(README_EXAMPLE)
    x = m.assignment()
    x["ly1.t"] = F(6, 10) + F(1, 10**12)
    assert {v.origin for v in evaluate(m.system, x)} >= {"c1"}
    assert "c1" not in {v.origin for v in evaluate(m.system, x, F(1, 10**9))}


def test_model_is_immutable_and_edits_stay_valid() -> None:
    m = loads(README_EXAMPLE)
    with pytest.raises(AttributeError):
        m.name = "x"  # type: ignore[misc]
    moved = m.with_assignment({"ly2.t": F(3, 2)})
    assert moved.cp["ly2"].t == F(3, 2) and m.cp["ly2"].t == F(6, 5)
    assert moved.with_assignment({}) is moved
    with pytest.raises(ModelError, match=r"both at t=0\.4"):
        m.with_assignment({"ly2.t": F(2, 5)})
    assert m.constraints_on("ly1") == ("c1", "c2", "c3", "c4", "c5", "c6", "c7", "c8")
    with pytest.raises(ModelError, match="not a valid id"):
        ControlPoint(id="a.b", parameter="p", t=F(0), v=F(0))
