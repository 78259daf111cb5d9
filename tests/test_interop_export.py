"""Curve sampling, CSV export against hand-computed values, glTF export read back."""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
from fractions import Fraction
from pathlib import Path

import pytest

from fesinc.errors import FormatError, ModelError
from fesinc.interop.export_csv import csv_text
from fesinc.interop.fap import read_fap
from fesinc.interop.gltf import gltf_bytes, read_weights, write_gltf
from fesinc.interop.recording import to_model
from fesinc.model.animation import ControlPoint, Model, Parameter
from fesinc.model.curve import frame_times, sample, sample_parameter

DATA = Path(__file__).resolve().parent / "data"
F = Fraction


def _cp(cid: str, param: str, t: str, v: str) -> ControlPoint:
    return ControlPoint(id=cid, parameter=param, t=F(t), v=F(v))


def _p(name: str, neutral: str = "0", lo: str = "0", hi: str = "1") -> Parameter:
    return Parameter(name=name, lo=F(lo), hi=F(hi), neutral=F(neutral))


# a: 0 until 0.1, up to 1 at 0.3, then held; b: no CP, neutral 0.5; c: down from 1 to 0
SMALL = Model(name="small", duration=F("0.5"), fps=F(10),
              parameters=(_p("a"), _p("b", "0.5"), _p("c")),
              control_points=(_cp("a0", "a", "0.1", "0"), _cp("a1", "a", "0.3", "1"),
                              _cp("c0", "c", "0", "1"), _cp("c1", "c", "0.45", "0")))


def test_curve_sampling_holds_the_ends() -> None:
    cps = SMALL.cps_by_parameter["a"]
    assert sample(cps, [F(0), F("0.1"), F("0.2"), F("0.3"), F(9)]) == [0, 0, F(1, 2), 1, 1]
    assert sample((), [F(3)], F(7)) == [7]
    assert sample_parameter(SMALL, "b", [F(0), F(1)]) == [F(1, 2), F(1, 2)]
    assert frame_times(SMALL) == [F(k, 10) for k in range(6)]
    assert frame_times(SMALL, F(4)) == [F(0), F(1, 4), F(1, 2)]
    with pytest.raises(ModelError, match="fps"):
        frame_times(SMALL, F(0))


def test_csv_against_hand_computed_interpolation() -> None:
    assert csv_text(SMALL).splitlines() == [
        "frame,time,a,b,c",
        "0,0,0,0.5,1",
        "1,0.1,0,0.5,0.7777777777777778",  # 1 - 0.1/0.45 = 7/9, not a finite decimal
        "2,0.2,0.5,0.5,0.5555555555555556",
        "3,0.3,1,0.5,0.3333333333333333",
        "4,0.4,1,0.5,0.1111111111111111",
        "5,0.5,1,0.5,0",  # after c's last CP: held
    ]
    assert csv_text(SMALL, F(4)).splitlines()[1:] == [
        "0,0,0,0.5,1", "1,0.25,0.75,0.5,0.4444444444444444", "2,0.5,1,0.5,0"]


def _exact_at_keys(model: Model, name: str) -> tuple[list[Fraction], list[Fraction]]:
    times = sorted({F(0), model.duration, *(c.t for c in model.control_points)})
    return times, sample_parameter(model, name, times)


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-6 * max(1.0, abs(b))


def _assert_same_samples(model: Model, back: dict[str, tuple[list[float], list[float]]],
                         names: list[str]) -> None:
    for name in names:
        times, values = _exact_at_keys(model, name)
        got_t, got_v = back[name]
        assert len(got_t) == len(times)
        assert all(_close(a, float(b)) for a, b in zip(got_t, times, strict=True))
        assert all(_close(a, float(b)) for a, b in zip(got_v, values, strict=True))


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_gltf_placeholder_round_trip(tmp_path: Path, suffix: str) -> None:
    out = tmp_path / f"small{suffix}"
    report = write_gltf(SMALL, out)
    assert report.keyframes == 5 and not report.unmatched  # 0, 0.1, 0.3, 0.45, 0.5
    back = read_weights(out)
    assert sorted(back) == ["a", "b", "c"]
    _assert_same_samples(SMALL, back, ["a", "b", "c"])
    import pygltflib

    doc = pygltflib.GLTF2.load(out)
    assert doc.meshes[0].extras["targetNames"] == ["a", "b", "c"]
    assert doc.meshes[0].weights == [0, 0.5, 0]  # neutral values
    assert doc.animations[0].samplers[0].interpolation == "LINEAR"
    assert len(doc.animations[0].samplers) == 1  # one shared time array for the mesh


def test_no_motion_is_lost_between_keyframes(tmp_path: Path) -> None:
    """Between two keys the glTF player interpolates linearly: check at midpoints too."""
    out = tmp_path / "m.glb"
    write_gltf(SMALL, out)
    back = read_weights(out)
    for name in ("a", "c"):
        ts, ws = back[name]
        for k in range(len(ts) - 1):
            mid = (F(ts[k]) + F(ts[k + 1])) / 2
            player = (ws[k] + ws[k + 1]) / 2
            assert _close(player, float(sample_parameter(SMALL, name, [mid])[0]))


def test_imported_fap_file_to_gltf_and_back(tmp_path: Path) -> None:
    model, _ = to_model(read_fap(DATA / "fap-xface" / "beg.fap"), "1%")
    out = tmp_path / "beg.glb"
    report = write_gltf(model, out)
    names = [p.name for p in model.parameters]
    assert report.meshes[0][1] == tuple(names)
    _assert_same_samples(model, read_weights(out), names)


_PNG = base64.b64decode("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQD"
                        "wAEhQGAhKmMIQAAAABJRU5ErkJggg==")  # a 1x1 PNG


def _user_face(tmp_path: Path) -> Path:
    """A 'user' glTF with an external .bin: targets JawOpen, eyeBlinkLeft, wink, unanimated."""
    face = Model(duration=F(1),
                 parameters=(_p("JawOpen"), _p("eyeBlinkLeft"), _p("wink", "0.25")))
    data, _ = gltf_bytes(face, binary=False)
    doc = json.loads(data)
    doc.pop("animations")
    blob = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
    (tmp_path / "face.bin").write_bytes(blob)
    doc["buffers"][0]["uri"] = "face.bin"
    doc["meshes"][0]["name"] = "head"
    (tmp_path / "skin tone.png").write_bytes(_PNG)  # an image file next to it, URI-quoted
    doc["images"] = [{"uri": "skin%20tone.png"}]
    path = tmp_path / "face.gltf"
    path.write_text(json.dumps(doc))
    return path


FACE_ANIMATION = Model(
    duration=F(1), fps=F(30),
    parameters=(_p("jawOpen"), _p("eyeBlinkLeft"), _p("mouthSmileLeft")),
    control_points=(_cp("j0", "jawOpen", "0", "0"), _cp("j1", "jawOpen", "1", "1"),
                    _cp("b0", "eyeBlinkLeft", "0.5", "1")))


def test_gltf_into_a_user_model_matches_target_names(tmp_path: Path) -> None:
    base = _user_face(tmp_path)
    out = tmp_path / "animated" / "face.glb"
    out.parent.mkdir()
    report = write_gltf(FACE_ANIMATION, out, base=base)
    assert report.meshes == (("head", ("JawOpen", "eyeBlinkLeft")),)
    assert report.unmatched == ("mouthSmileLeft",)
    back = read_weights(out)  # stands alone: the .bin was merged into the GLB
    assert back["JawOpen"][1] == pytest.approx([0, 0.5, 1])  # keys at 0, 0.5, 1
    assert back["eyeBlinkLeft"][1] == pytest.approx([1, 1, 1])
    assert back["wink"][1] == pytest.approx([0.25] * 3)  # not a parameter: its default
    import pygltflib

    doc = pygltflib.GLTF2.load(out)
    image = doc.images[0]
    assert image.uri is None and image.mimeType == "image/png"
    view = doc.bufferViews[image.bufferView]
    blob = doc.binary_blob()
    assert blob[view.byteOffset:view.byteOffset + view.byteLength] == _PNG


def test_gltf_errors(tmp_path: Path) -> None:
    other = Model(duration=F(1), parameters=(_p("nothing_alike"),))
    with pytest.raises(FormatError, match="no morph target matches a parameter"):
        gltf_bytes(other, base=_user_face(tmp_path))
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"not a gltf at all")
    with pytest.raises(FormatError, match=r"bad\.glb: not a glTF"):
        gltf_bytes(SMALL, base=bad)
    with pytest.raises(FormatError, match="cannot read"):
        gltf_bytes(SMALL, base=tmp_path / "missing.glb")
    with pytest.raises(ModelError, match="no parameter"):
        gltf_bytes(Model(duration=F(1)))


_VALIDATE = """
const v = require('gltf-validator');
const data = new Uint8Array(require('fs').readFileSync(process.argv[1]));
v.validateBytes(data).then(r => console.log(JSON.stringify(r.issues)))
 .catch(e => { console.error(String(e)); process.exit(3); });
"""


def _node_path() -> str | None:
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        return None
    root = subprocess.run([npm, "root", "-g"], capture_output=True, text=True, timeout=60)
    folder = Path(root.stdout.strip())
    return str(folder) if (folder / "gltf-validator").is_dir() else None


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_khronos_validator_finds_no_issue(tmp_path: Path, suffix: str) -> None:
    modules = _node_path()
    if modules is None:
        pytest.skip("the Khronos glTF validator is not installed "
                    "(needs node and `npm install -g gltf-validator`)")
    model, _ = to_model(read_fap(DATA / "fap-xface" / "hate.fap"), "1%")
    write_gltf(model, tmp_path / f"hate{suffix}")
    write_gltf(SMALL, tmp_path / f"small{suffix}")
    write_gltf(FACE_ANIMATION, tmp_path / f"into-user{suffix}", base=_user_face(tmp_path))
    for name in ("hate", "small", "into-user"):
        run = subprocess.run(["node", "-e", _VALIDATE, str(tmp_path / f"{name}{suffix}")],
                             capture_output=True, text=True, timeout=120,
                             env={**os.environ, "NODE_PATH": modules})
        assert run.returncode == 0, run.stderr
        issues = json.loads(run.stdout)
        assert (issues["numErrors"], issues["numWarnings"]) == (0, 0), issues["messages"]
        if name != "into-user":  # that one keeps the test face's unused image and accessors
            assert issues["numInfos"] == 0, issues["messages"]


def test_library_writers_write_what_the_cli_writes(tmp_path: Path) -> None:
    from fesinc.interop.export_csv import write_csv
    from fesinc.interop.fap import fap_text, write_fap

    model, _ = to_model(read_fap(DATA / "fap-xface" / "joy.fap"), "0")
    write_fap(model, tmp_path / "joy.fap")
    write_csv(model, tmp_path / "joy.csv", Fraction(10))
    assert (tmp_path / "joy.fap").read_text() == fap_text(model)
    assert (tmp_path / "joy.csv").read_text() == csv_text(model, Fraction(10))
    again, _ = to_model(read_fap(tmp_path / "joy.fap"), "0")
    assert again.control_points == model.control_points
