"""USD export: the curves as a UsdSkel animation of blend-shape weights (``usd-core``).

The stage holds a ``SkelRoot`` ``/Face`` with a ``Skeleton`` ``/Face/Skel`` (no joints)
whose ``skel:animationSource`` is the ``SkelAnimation`` ``/Face/Skel/Anim``: its
``blendShapes`` are the parameter names and its ``blendShapeWeights`` are time-sampled,
one float per parameter, at the union of every control point's time (plus 0 and the
duration). USD interpolates time samples linearly and holds the ends, as fesinc curves
do, so nothing is lost between keys (up to float32). A placeholder ``Mesh``
``/Face/Mesh`` (one triangle, one ``BlendShape`` per parameter lifting one vertex)
binds the animation, so the stage plays as it is in any UsdSkel viewer; a rig of
your own binds the same tokens. Time codes are frames: ``timeCodesPerSecond`` is the
model's fps, so a CP at ``t`` s is keyed at ``t * fps``.

``.usda`` writes text, ``.usdc`` (and ``.usd``) the binary crate format. ``usd-core``
is imported only here (``pip install "fesinc[interop]"``).
"""

from __future__ import annotations

import importlib
import os
import re
import secrets
from fractions import Fraction
from pathlib import Path
from typing import Any

from fesinc.errors import FormatError, ModelError
from fesinc.model.animation import Model
from fesinc.model.curve import sample_parameter

SUFFIXES = (".usda", ".usdc", ".usd")
ANIMATION = "/Face/Skel/Anim"


def _pxr() -> dict[str, Any]:
    """``Usd``, ``UsdGeom``, ``UsdSkel``, ``Gf``, ``Vt`` (untyped) by name, or a one-line
    error without usd-core."""
    try:
        return {m: importlib.import_module(f"pxr.{m}")
                for m in ("Usd", "UsdGeom", "UsdSkel", "Gf", "Vt", "Tf")}
    except ImportError:
        raise FormatError("USD export needs usd-core: pip install 'fesinc[interop]'",
                          path="--format") from None


def _prim_names(names: list[str]) -> list[str]:
    """Valid, distinct prim names for the blend-shape prims (the tokens keep the names)."""
    out: list[str] = []
    seen: set[str] = set()
    for name in names:
        base = re.sub(r"\W", "_", name, flags=re.ASCII) or "shape"
        if base[0].isdigit():
            base = "_" + base
        cand, k = base, 1
        while cand in seen:
            k += 1
            cand = f"{base}_{k}"
        seen.add(cand)
        out.append(cand)
    return out


def write_usd(model: Model, path: str | os.PathLike[str]) -> int:
    """Write ``model`` as a UsdSkel blend-shape animation to ``path`` (atomically);
    returns the number of time samples."""
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in SUFFIXES:
        raise FormatError(f"a USD file ends in {', '.join(SUFFIXES)}", path="-o")
    names = [p.name for p in model.parameters]
    if not names:
        raise ModelError("the model has no parameter to animate", where="parameters")
    pxr = _pxr()
    Usd, UsdGeom, UsdSkel, Gf, Vt = (pxr[m] for m in ("Usd", "UsdGeom", "UsdSkel", "Gf", "Vt"))

    times = sorted({Fraction(0), model.duration, *(c.t for c in model.control_points)})
    curves = [[float(v) for v in sample_parameter(model, n, times)] for n in names]
    fps = float(model.fps)
    folder = target.parent if str(target.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f".{target.stem}.{os.getpid()}.{secrets.token_hex(4)}{suffix}"
    try:
        tmp.open("xb").close()  # a folder we may not write to: the OS's one-line reason
        stage = Usd.Stage.CreateNew(str(tmp))
        stage.SetTimeCodesPerSecond(fps)
        stage.SetFramesPerSecond(fps)
        stage.SetStartTimeCode(0)
        stage.SetEndTimeCode(float(model.duration) * fps)
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
        UsdGeom.SetStageMetersPerUnit(stage, UsdGeom.LinearUnits.meters)  # as glTF
        root = UsdSkel.Root.Define(stage, "/Face")
        stage.SetDefaultPrim(root.GetPrim())
        skel = UsdSkel.Skeleton.Define(stage, "/Face/Skel")
        anim = UsdSkel.Animation.Define(stage, ANIMATION)
        anim.CreateBlendShapesAttr().Set(Vt.TokenArray(names))
        weights = anim.CreateBlendShapeWeightsAttr()
        for k, t in enumerate(times):
            weights.Set(Vt.FloatArray([c[k] for c in curves]), float(t) * fps)
        UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets(
            [anim.GetPath()])
        mesh = UsdGeom.Mesh.Define(stage, "/Face/Mesh")
        mesh.CreatePointsAttr([Gf.Vec3f(0, 0, 0), Gf.Vec3f(1, 0, 0), Gf.Vec3f(0, 1, 0)])
        mesh.CreateFaceVertexCountsAttr([3])
        mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
        binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
        binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
        binding.CreateBlendShapesAttr().Set(Vt.TokenArray(names))
        shapes = []
        for k, prim in enumerate(_prim_names(names)):
            shape = UsdSkel.BlendShape.Define(stage, f"/Face/Mesh/{prim}")
            lift = [0.0, 0.0, 0.0]
            lift[k % 3] = 0.1
            shape.CreateOffsetsAttr([Gf.Vec3f(*lift)])
            shape.CreatePointIndicesAttr([k % 3])
            shapes.append(shape.GetPath())
        binding.CreateBlendShapeTargetsRel().SetTargets(shapes)
        stage.GetRootLayer().Save()
        del stage
        os.replace(tmp, target)
    except OSError as exc:
        raise FormatError(f"cannot write: {exc.strerror or exc}", file=str(path)) from None
    except pxr["Tf"].ErrorException as exc:
        raise FormatError(f"cannot write: {str(exc).strip().splitlines()[-1]}",
                          file=str(path)) from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return len(times)


def read_usd_weights(path: str | os.PathLike[str]
                     ) -> dict[str, tuple[list[float], list[float]]]:
    """Read back the blend-shape animation: name -> (times in seconds, weights)."""
    pxr = _pxr()
    Usd, UsdSkel = pxr["Usd"], pxr["UsdSkel"]
    try:
        stage = Usd.Stage.Open(str(path))
    except pxr["Tf"].ErrorException as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "unreadable"
        raise FormatError(f"not a USD stage ({first.split(': ', 1)[-1].strip()})",
                          file=str(path)) from None
    if stage is None:
        raise FormatError("not a USD stage", file=str(path))
    anim = UsdSkel.Animation.Get(stage, ANIMATION)
    if not anim:
        raise FormatError(f"no SkelAnimation at {ANIMATION}", file=str(path))
    names = list(anim.GetBlendShapesAttr().Get())
    attr = anim.GetBlendShapeWeightsAttr()
    codes = attr.GetTimeSamples()
    per = stage.GetTimeCodesPerSecond()
    out: dict[str, tuple[list[float], list[float]]] = {n: ([], []) for n in names}
    for code in codes:
        values = attr.Get(code)
        for n, v in zip(names, values, strict=True):
            out[n][0].append(code / per)
            out[n][1].append(float(v))
    return out
