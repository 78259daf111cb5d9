"""Issue 13 in the editor's API: controls with their domains, requirements, type forms."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from starlette.testclient import TestClient

from fesinc.editor.server import Editor

from .conftest import EXAMPLES
from .test_editor_server import call, client_for, same, state


@pytest.fixture
def greeting(tmp_path: Path) -> Iterator[TestClient]:
    target = tmp_path / "greeting.json"
    shutil.copy(EXAMPLES / "expressions" / "greeting.json", target)
    with client_for(Editor.open(target)) as c:
        yield c


def test_controls_answer_values_ranges_and_domains_and_change_nothing(
        greeting: TestClient) -> None:
    before = state(greeting)
    code, out = call(greeting, "controls", instance="b1")
    assert code == 200, out
    assert out["controls"] == {"b1": {
        "intensity": {"value": 1.0, "range": [0.0, 2.0], "domain": [0.0, 1.11]},
        "tempo": {"value": 1.0, "range": [0.25, 4.0], "domain": [0.34, 4.0]},
        "exaggerate": {"value": 1.0, "range": [0.0, 3.0], "domain": [0.0, 3.0]}}}
    assert "state" not in out and same(before, state(greeting))


def test_set_controls_is_a_transaction(greeting: TestClient) -> None:
    code, out = call(greeting, "set_controls", instance="s1", controls={"intensity": "1.5"})
    assert code == 200, out
    assert out["state"]["undo_label"] == "controls of s1"
    before = out["state"]
    code, out = call(greeting, "set_controls", instance="b1", controls={"tempo": 0.3})
    assert code == 409 and "instance 'b1'" in out["error"] and out["conflict"]
    assert same(before, out["state"])
    code, out = call(greeting, "set_controls", instance="b1", controls={"pace": 1})
    assert code == 400 and "unknown control 'pace'" in out["error"]


def test_requirements_are_added_listed_and_deleted(greeting: TestClient) -> None:
    code, out = call(greeting, "add_requirement", requirement={
        "id": "calm", "type": "max_speed", "speed": 4, "parameters": ["head_pitch"]})
    assert code == 200 and out["added"] == "calm", out
    code, out = call(greeting, "constraint_forms")
    assert code == 200
    assert [r["id"] for r in out["requirements"]] == ["symmetric_mouth", "slow_brows", "calm"]
    assert out["requirements"][2]["text"] == "head_pitch moves at most 4 per second"
    assert {t["type"] for t in out["user_types"]} >= {"beat", "hold"}
    assert [f["key"] for f in out["forms"][0]["fields"]] == ["cp"]
    code, out = call(greeting, "add_requirement", requirement={
        "id": "frozen_head", "type": "max_speed", "speed": 0, "parameters": ["head_pitch"]})
    assert code == 409 and "frozen_head" in out["conflict"]
    code, out = call(greeting, "add_requirement", requirement={"id": "x", "type": "calm"})
    assert code == 400 and "unknown requirement type" in out["error"]
    code, out = call(greeting, "delete_requirement", id="calm")
    assert code == 200 and out["state"]["undo_label"] == "delete requirement calm"


def test_a_refused_requirement_highlights_the_points_of_its_rows(greeting: TestClient) -> None:
    code, out = call(greeting, "add_requirement", requirement={
        "id": "frozen_head", "type": "max_speed", "speed": 0, "parameters": ["head_pitch"]})
    assert code == 409
    assert {"n1_p0", "n1_p1"} <= set(out["conflict_cps"])


def test_a_template_goes_through_add_constraint_and_a_refusal_names_its_instance(
        greeting: TestClient) -> None:
    use = {"type": "beat", "points": {"cue": "s1_ly1", "response": "n1_p1"}, "args": {"max": 3}}
    code, out = call(greeting, "add_constraint", constraint=use)
    assert code == 200 and out["added"] == "beat_s1_ly1_n1_p1", out
    added = next(c for c in out["state"]["constraints"] if c["id"] == out["added"])
    assert added["type"] == "template" and added["json"]["args"] == {"max": "3"}
    before = out["state"]
    code, out = call(greeting, "add_constraint", constraint={**use, "args": {"min": 50, "max": 60}})
    assert code == 409 and "beat_s1_ly1_n1_p1_2" in out["error"]
    assert "beat_s1_ly1_n1_p1_2" in out["conflict"], out["conflict"]  # with what stops it
    assert same(before, out["state"])
    code, out = call(greeting, "add_constraint", constraint={**use, "points": {"cue": "s1_ly1"}})
    assert code == 400 and "point 'response' of constraint type 'beat' is not bound" in out["error"]
    code, out = call(greeting, "undo")
    assert code == 200 and "beat_s1_ly1_n1_p1" not in [c["id"] for c in out["state"]["constraints"]]


def test_preview_controls_is_read_only_clamped_and_checked(greeting: TestClient) -> None:
    before = state(greeting)
    code, out = call(greeting, "preview_controls", instance="b1", control="intensity",
                     value=0.5)
    assert code == 200, out
    assert out["value"] == 0.5 and out["preview"]["b1_l1"] == [2.62, 0.5]
    assert "state" not in out and same(before, state(greeting))
    code, out = call(greeting, "preview_controls", instance="b1", control="intensity", value=5)
    assert code == 200 and out["value_text"] == "1.11"  # the control's domain's end
    for bad, message in (({"control": "pace", "value": 1}, "unknown control 'pace'"),
                         ({"control": "tempo", "value": "x"}, "value: expected a number"),
                         ({"control": "tempo"}, "missing field 'value'")):
        code, out = call(greeting, "preview_controls", instance="b1", **bad)
        assert code == 400 and message in out["error"], out
    code, out = call(greeting, "preview_controls", instance="zz", control="tempo", value=1)
    assert code == 400 and "zz" in out["error"]
    assert same(before, state(greeting))


def test_a_control_preview_is_where_set_controls_puts_the_points(greeting: TestClient) -> None:
    for inst, control, value in (("s1", "intensity", 0.35), ("b1", "tempo", 2)):
        code, out = call(greeting, "preview_controls", instance=inst, control=control,
                         value=value)
        assert code == 200 and out["preview"], out
        preview = out["preview"]
        code, out = call(greeting, "controls", instance=inst)
        values = {k: c["value"] for k, c in out["controls"][inst].items()}
        code, out = call(greeting, "set_controls", instance=inst,
                         controls={**values, control: value})
        assert code == 200, out
        cps = {c["id"]: [c["t"], c["v"]] for c in out["state"]["cps"]}
        assert {c: cps[c] for c in preview} == preview
        assert call(greeting, "undo")[0] == 200
