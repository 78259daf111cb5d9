"""VRM 1.0 animation export (.vrma): expression tracks read back with pygltflib to the
model's control points, the extension object against its schema, the parameter ->
expression map and its overrides, and the Khronos validator."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fesinc.cli import app
from fesinc.errors import FormatError
from fesinc.interop import import_recording
from fesinc.interop.arkit import ROTATIONS
from fesinc.interop.vrma import EXTENSION, PRESETS, expression_map, read_vrma, write_vrma
from fesinc.io import save
from tests.khronos import validate

DATA = Path(__file__).resolve().parent / "data"

_EXPRESSION = {"type": "object", "required": ["node"],
               "properties": {"node": {"type": "integer", "minimum": 0}}}
#: VRMC_vrm_animation's root object as its schema states it (the parts fesinc writes).
_SCHEMA = {"type": "object", "required": ["specVersion", "humanoid"],
           "properties": {
               "specVersion": {"type": "string"},
               "humanoid": {"type": "object",
                            "properties": {"humanBones": {"type": "object"}}},
               "expressions": {"type": "object", "properties": {
                   "preset": {"type": "object", "additionalProperties": False,
                              "properties": {name: _EXPRESSION for name in PRESETS}},
                   "custom": {"type": "object", "additionalProperties": _EXPRESSION}}}}}


@pytest.fixture(scope="module")
def take() -> object:
    model, _ = import_recording(DATA / "arkit" / "smile-blink.csv", "0.01")
    return model


def test_expression_tracks_read_back_to_the_control_points(take: object, tmp_path: Path
                                                           ) -> None:
    import jsonschema
    import pygltflib

    from fesinc.model.animation import Model

    assert isinstance(take, Model)
    chosen = write_vrma(take, tmp_path / "take.vrma")
    assert chosen["eyeBlinkLeft"] == ("preset", "blinkLeft") and chosen["jawOpen"] == (
        "preset", "aa")
    assert chosen["mouthSmileLeft"] == ("custom", "mouthSmileLeft")
    assert (chosen["mouthPucker"], chosen["mouthFunnel"]) == (("preset", "ou"), ("preset", "oh"))
    assert not set(ROTATIONS) & set(chosen)  # head and eye rotations are bones, not faces
    doc = pygltflib.GLTF2().load_binary(str(tmp_path / "take.vrma"))  # a GLB by another name
    ext = doc.extensions[EXTENSION]
    jsonschema.validate(ext, _SCHEMA)
    assert ext["specVersion"] == "1.0" and doc.extensionsUsed == [EXTENSION]
    assert set(ext["expressions"]["preset"]) == {"blinkLeft", "blinkRight", "aa", "ou", "oh"}
    back = read_vrma(tmp_path / "take.vrma")
    animated = {name for p, (_, name) in chosen.items() if take.cps_by_parameter.get(p)}
    assert set(back) == animated
    for pname, (_, name) in chosen.items():
        cps = take.cps_by_parameter.get(pname, ())
        if not cps:
            continue
        times, weights = back[name]
        assert len(times) == len(cps)
        for t, w, c in zip(times, weights, cps, strict=True):
            assert abs(t - float(c.t)) < 1e-6 and abs(w - float(c.v)) < 1e-6


def test_a_mapping_file_overrides_and_bad_maps_are_one_line(take: object, tmp_path: Path
                                                            ) -> None:
    from fesinc.model.animation import Model

    assert isinstance(take, Model)
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"mouthSmileLeft": "happy", "jawOpen": None,
                                   "mouthSmileRight": "smileR"}))
    chosen = expression_map(take, mapping)
    assert chosen["mouthSmileLeft"] == ("preset", "happy") and "jawOpen" not in chosen
    assert chosen["mouthSmileRight"] == ("custom", "smileR")
    write_vrma(take, tmp_path / "m.vrma", mapping)
    assert "happy" in read_vrma(tmp_path / "m.vrma")
    for content, message in ((json.dumps({"mouthSmileLeft": "blinkLeft"}), "both drive"),
                             (json.dumps({"nosuch": "happy"}), "no such parameter"),
                             ("[1, 2]", "expected"), ("{", "not a JSON mapping")):
        mapping.write_text(content)
        with pytest.raises(FormatError, match=message):
            expression_map(take, mapping)
    from fesinc.model.animation import Parameter

    # lookUp..lookRight: VRM presets a .vrma may not animate (nor name a custom one so)
    looking = Model(duration=take.duration, fps=take.fps, parameters=(
        *take.parameters, Parameter(name="lookUp", lo=Fraction(0), hi=Fraction(1),
                                    neutral=Fraction(0))),
        control_points=take.control_points)
    assert "lookUp" not in expression_map(looking)
    mapping.write_text(json.dumps({"eyeLookUpLeft": "lookUp"}))
    with pytest.raises(FormatError, match="lookAt"):
        expression_map(take, mapping)
    fap, _ = import_recording(DATA / "fap-xface" / "beg.fap", "1%")
    with pytest.raises(FormatError, match=r"lie in 0\.\.1"):
        write_vrma(fap, tmp_path / "fap.vrma")
    assert not (tmp_path / "fap.vrma").exists()


def test_vrma_from_the_cli_and_the_khronos_validator(take: object, tmp_path: Path) -> None:
    from fesinc.model.animation import Model

    assert isinstance(take, Model)
    save(take, tmp_path / "take.json")
    runner = CliRunner()
    done = runner.invoke(app, ["export", str(tmp_path / "take.json"), "-o",
                               str(tmp_path / "take.vrma"), "--json"])
    assert done.exit_code == 0, done.output
    summary = json.loads(done.stdout)
    assert summary["format"] == "vrma" and set(summary["skipped"]) == set(ROTATIONS)
    bad = runner.invoke(app, ["export", str(tmp_path / "take.json"), "-o",
                              str(tmp_path / "take.glb"), "--mapping", "x.json"])
    assert bad.exit_code == 2 and "--mapping" in bad.output
    issues = validate(tmp_path / "take.vrma")
    assert (issues["numErrors"], issues["numWarnings"]) == (0, 0), issues["messages"]
    # infos: the validator does not know VRMC_vrm_animation; expression nodes hold no mesh
    assert {m["code"] for m in issues["messages"]} <= {"UNSUPPORTED_EXTENSION", "NODE_EMPTY"}
