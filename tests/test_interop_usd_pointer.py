"""USD (UsdSkel blend-shape weights) and glTF KHR_animation_pointer exports, each read back
with its own library to the model's curves, and validated (usd-core; pygltflib, the
extension's schema and the Khronos validator)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fesinc.cli import app
from fesinc.errors import FormatError
from fesinc.interop.fap import read_fap
from fesinc.interop.gltf import POINTER, gltf_bytes, read_weights
from fesinc.interop.recording import to_model
from fesinc.model.animation import ControlPoint, Model, Parameter
from fesinc.model.curve import sample_parameter
from tests.khronos import validate

DATA = Path(__file__).resolve().parent / "data"
F = Fraction


def _model() -> Model:
    model, _ = to_model(read_fap(DATA / "fap-xface" / "beg.fap"), "0.5%")
    return model


# "step": changes only within one frame (a STEP channel); "ramp": a slow rise; "idle": no CP
STEPPY = Model(name="steppy", duration=F(2), fps=F(10),
               parameters=(Parameter(name="step", lo=F(0), hi=F(1), neutral=F(0)),
                           Parameter(name="ramp", lo=F(0), hi=F(1), neutral=F(0)),
                           Parameter(name="idle", lo=F(0), hi=F(1), neutral=F(1, 4))),
               control_points=(
                   ControlPoint(id="s0", parameter="step", t=F(0), v=F(0)),
                   ControlPoint(id="s1", parameter="step", t=F(1, 2), v=F(0)),
                   ControlPoint(id="s2", parameter="step", t=F(6, 10), v=F(1)),
                   ControlPoint(id="s3", parameter="step", t=F(2), v=F(1)),
                   ControlPoint(id="r0", parameter="ramp", t=F(1, 10), v=F(0)),
                   ControlPoint(id="r1", parameter="ramp", t=F(15, 10), v=F(9, 10))))


def _close(a: float, b: Fraction) -> bool:
    return abs(a - float(b)) <= 1e-6 * max(1.0, abs(float(b)))


# --- USD ---------------------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".usda", ".usdc"])
def test_usd_reads_back_to_the_curves(tmp_path: Path, suffix: str) -> None:
    pytest.importorskip("pxr")
    from pxr import Usd, UsdSkel

    from fesinc.interop.usd import read_usd_weights, write_usd

    model = _model()
    path = tmp_path / f"beg{suffix}"
    keys = write_usd(model, path)
    head = path.read_bytes()[:8]
    assert head.startswith(b"#usda") if suffix == ".usda" else head == b"PXR-USDC"
    times = sorted({F(0), model.duration, *(c.t for c in model.control_points)})
    assert keys == len(times)
    back = read_usd_weights(path)
    assert list(back) == [p.name for p in model.parameters]
    for name, (ts, ws) in back.items():
        assert all(_close(a, b) for a, b in zip(ts, times, strict=True))
        curve = sample_parameter(model, name, times)
        assert all(_close(a, b) for a, b in zip(ws, curve, strict=True)), name
    stage = Usd.Stage.Open(str(path))
    assert stage.GetTimeCodesPerSecond() == float(model.fps)
    binding = UsdSkel.BindingAPI(stage.GetPrimAtPath("/Face/Mesh"))
    assert list(binding.GetBlendShapesAttr().Get()) == list(back)
    assert len(binding.GetBlendShapeTargetsRel().GetTargets()) == len(back)
    skel = UsdSkel.BindingAPI(stage.GetPrimAtPath("/Face/Skel"))
    assert [str(p) for p in skel.GetAnimationSourceRel().GetTargets()] == ["/Face/Skel/Anim"]
    # UsdSkel itself resolves the binding: the mesh is skinned by that skeleton
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(stage.GetPrimAtPath("/Face"))
    cache.Populate(root, Usd.TraverseInstanceProxies())
    assert len(cache.ComputeSkelBindings(root, Usd.TraverseInstanceProxies())) == 1
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # atomic, no debris
    # usd-core's own validators (stage metadata, UsdGeom, UsdSkel, ...) find nothing
    validation = pytest.importorskip("pxr.UsdValidation")
    context = validation.ValidationContext(
        validation.ValidationRegistry().GetOrLoadAllValidators())
    found = [(e.GetName(), e.GetMessage()) for e in context.Validate(stage)]
    assert not found, found


def test_usd_names_odd_parameters_and_refuses_bad_targets(tmp_path: Path) -> None:
    pytest.importorskip("pxr")
    from fesinc.interop.usd import read_usd_weights, write_usd

    odd = Model(name="odd", duration=F(1), fps=F(24),
                parameters=(Parameter(name="brow-up", lo=F(0), hi=F(1), neutral=F(0)),
                            Parameter(name="brow_up", lo=F(0), hi=F(1), neutral=F(0))))
    write_usd(odd, tmp_path / "odd.usda")
    assert list(read_usd_weights(tmp_path / "odd.usda")) == ["brow-up", "brow_up"]
    with pytest.raises(FormatError, match="USD file ends in"):
        write_usd(odd, tmp_path / "odd.usdz")
    (tmp_path / "not.usda").write_text("nonsense")
    with pytest.raises(FormatError):
        read_usd_weights(tmp_path / "not.usda")


def test_usd_from_the_cli(tmp_path: Path) -> None:
    pytest.importorskip("pxr")
    from fesinc.interop.usd import read_usd_weights
    from fesinc.io import save

    save(STEPPY, tmp_path / "m.json")
    runner = CliRunner()
    done = runner.invoke(app, ["export", str(tmp_path / "m.json"), "-o",
                               str(tmp_path / "sub" / "m.usdc"), "--json"])
    assert done.exit_code == 0, done.output
    assert json.loads(done.stdout)["format"] == "usd"
    assert set(read_usd_weights(tmp_path / "sub" / "m.usdc")) == {"step", "ramp", "idle"}
    bad = runner.invoke(app, ["export", str(tmp_path / "m.json"), "-o",
                              str(tmp_path / "m.usda"), "--fps", "30"])
    assert bad.exit_code == 2 and "--fps" in bad.output


def test_importing_fesinc_imports_no_usd_or_dask() -> None:
    code = ("import sys, fesinc, fesinc.cli, fesinc.interop.usd, fesinc.batch; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('pxr', 'dask', 'distributed')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == "[]"


# --- glTF with KHR_animation_pointer -------------------------------------------------------

#: The extension's channel-target object, as its schema states it (a required JSON pointer).
_POINTER_SCHEMA = {"type": "object", "required": ["pointer"],
                   "properties": {"pointer": {"type": "string", "format": "json-pointer"}}}
_JSON_POINTER = re.compile(r"^(/([^~/]|~[01])*)*$")  # RFC 6901


def test_pointer_channels_key_each_weight_at_its_own_points(tmp_path: Path) -> None:
    import jsonschema

    model = _model()
    data, report = gltf_bytes(model, binary=False, pointer=True)
    doc = json.loads(data)
    assert POINTER in doc["extensionsUsed"]
    channels = doc["animations"][0]["channels"]
    with_cps = [p.name for p in model.parameters if model.cps_by_parameter.get(p.name)]
    assert len(channels) == len(with_cps) and report.keyframes == len(model.control_points)
    for ch in channels:
        target = ch["target"]
        assert target["path"] == "pointer" and "node" not in target
        ext = target["extensions"][POINTER]
        jsonschema.validate(ext, _POINTER_SCHEMA)
        assert _JSON_POINTER.match(ext["pointer"])
    (tmp_path / "beg.gltf").write_bytes(data)
    back = read_weights(tmp_path / "beg.gltf")
    assert sorted(back) == sorted(with_cps)
    for name, (ts, ws) in back.items():
        cps = model.cps_by_parameter[name]
        assert all(_close(a, c.t) and _close(w, c.v) for a, w, c in zip(ts, ws, cps,
                                                                        strict=True))


def test_step_where_every_change_is_within_a_frame(tmp_path: Path) -> None:
    data, _ = gltf_bytes(STEPPY, binary=False, pointer=True)
    doc = json.loads(data)
    anim = doc["animations"][0]
    names = doc["meshes"][0]["extras"]["targetNames"]
    kinds = {}
    for ch in anim["channels"]:
        k = int(ch["target"]["extensions"][POINTER]["pointer"].rsplit("/", 1)[1])
        kinds[names[k]] = anim["samplers"][ch["sampler"]]["interpolation"]
    assert kinds == {"step": "STEP", "ramp": "LINEAR"}  # idle has no CP: no channel
    assert doc["meshes"][0]["weights"][names.index("idle")] == 0.25  # keeps its neutral


def test_pointer_from_the_cli_and_the_khronos_validator(tmp_path: Path) -> None:

    runner = CliRunner()
    from fesinc.io import save

    save(_model(), tmp_path / "beg.json")
    done = runner.invoke(app, ["export", str(tmp_path / "beg.json"), "-o",
                               str(tmp_path / "beg.glb"), "--pointer"])
    assert done.exit_code == 0, done.output
    bad = runner.invoke(app, ["export", str(tmp_path / "beg.json"), "-o",
                              str(tmp_path / "beg.csv"), "--pointer"])
    assert bad.exit_code == 2 and "--pointer" in bad.output
    issues = validate(tmp_path / "beg.glb")
    assert (issues["numErrors"], issues["numWarnings"]) == (0, 0), issues["messages"]
    # infos only say the validator's support of the extension is incomplete
    assert {m["code"] for m in issues["messages"]} <= {"INCOMPLETE_EXTENSION_SUPPORT"}


def test_pointer_into_a_user_model_keys_its_matching_weights(tmp_path: Path) -> None:
    """Into a user's glTF (external .bin, an image, targets matched case-insensitively):
    one pointer channel per animated target of its mesh, read back and validated."""
    from tests.test_interop_export import FACE_ANIMATION, _user_face

    base = _user_face(tmp_path)
    data, report = gltf_bytes(FACE_ANIMATION, base=base, binary=True, pointer=True)
    assert report.meshes == (("head", ("JawOpen", "eyeBlinkLeft")),)
    assert report.unmatched == ("mouthSmileLeft",)
    out = tmp_path / "out" / "face.glb"
    out.parent.mkdir()
    out.write_bytes(data)
    back = read_weights(out)
    assert set(back) == {"JawOpen", "eyeBlinkLeft"}  # wink is no parameter: no channel
    assert back["JawOpen"] == ([0.0, 1.0], [0.0, 1.0])  # keyed at its own two CPs only
    assert back["eyeBlinkLeft"] == ([0.5], [1.0])
    issues = validate(out)
    assert (issues["numErrors"], issues["numWarnings"]) == (0, 0), issues["messages"]
