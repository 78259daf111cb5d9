"""VRM 1.0 animation (``.vrma``): the curves as expression tracks for a VRM avatar.

A ``.vrma`` file is a GLB with the root extension ``VRMC_vrm_animation``
(``specVersion`` 1.0). Each animated expression is a node; the animation drives the
node's ``translation`` and its **x is the expression's weight** (0..1), which is how
VRM players (three-vrm's ``VRMAnimation``, UniVRM) read it. Expressions are VRM's
presets (``happy``, ``aa``, ``blinkLeft``, ...) or custom ones by name.

Mapping parameters to expressions (:func:`expression_map`): a parameter named like a
preset is that preset; the ARKit names with a one-to-one preset map to it
(:data:`ARKIT_PRESETS`: ``eyeBlinkLeft`` -> ``blinkLeft``, ``jawOpen`` -> ``aa``,
``mouthPucker`` -> ``ou``, ``mouthFunnel`` -> ``oh``);
the nine ARKit head and eye rotations are left out (a VRM animation moves those as
humanoid bones, not expressions), and so are parameters named ``lookUp``, ``lookDown``,
``lookLeft``, ``lookRight`` (presets a ``.vrma`` may not animate: its ``lookAt`` does);
every other parameter becomes a custom expression of its own name. A mapping file
(JSON ``{"parameter": "expression" | null}``) overrides any of these; ``null`` leaves
a parameter out. Two parameters may not drive one expression. Keys are that
parameter's control points (``STEP`` when every change is within one frame, else
``LINEAR``); a parameter without control points gets no track.
"""

from __future__ import annotations

import json
import os
import struct
from pathlib import Path

from fesinc.errors import FormatError, ModelError
from fesinc.io.atomic import atomic_write
from fesinc.model.animation import Model

EXTENSION = "VRMC_vrm_animation"
#: The preset expressions a VRM animation may drive. VRM 1.0's other four, ``lookUp``,
#: ``lookDown``, ``lookLeft`` and ``lookRight``, "cannot have animation data" in a
#: ``.vrma`` (its ``lookAt`` drives them) and no custom expression may take their names.
PRESETS = ("happy", "angry", "sad", "relaxed", "surprised", "aa", "ih", "ou", "ee", "oh",
           "blink", "blinkLeft", "blinkRight", "neutral")
LOOK_PRESETS = ("lookUp", "lookDown", "lookLeft", "lookRight")
#: ARKit blendshapes with a one-to-one VRM preset. ARKit's ``mouthPucker`` closes the lips
#: narrowed and pushed forward, the vowel u (VRM ``ou``); ``mouthFunnel`` rounds them
#: open, the vowel o (VRM ``oh``).
ARKIT_PRESETS = {"eyeBlinkLeft": "blinkLeft", "eyeBlinkRight": "blinkRight", "jawOpen": "aa",
                 "mouthPucker": "ou", "mouthFunnel": "oh"}


def _read_mapping(path: str | os.PathLike[str], model: Model) -> dict[str, str | None]:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", file=str(path)) from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(f"not a JSON mapping ({exc})", file=str(path)) from None
    if not isinstance(data, dict) or not all(
            isinstance(v, str) or v is None for v in data.values()):
        raise FormatError('expected {"parameter": "expression" or null, ...}', file=str(path))
    unknown = sorted(set(data) - {p.name for p in model.parameters})
    if unknown:
        raise FormatError(f"no such parameter: {', '.join(unknown)}", file=str(path))
    if any(v == "" for v in data.values()):
        raise FormatError("an expression name is empty", file=str(path))
    return data


def expression_map(model: Model, mapping: str | os.PathLike[str] | None = None
                   ) -> dict[str, tuple[str, str]]:
    """Parameter name -> (``"preset"`` or ``"custom"``, expression name)."""
    given = _read_mapping(mapping, model) if mapping is not None else {}
    out: dict[str, tuple[str, str]] = {}
    owner: dict[str, str] = {}
    from fesinc.interop.arkit import ROTATIONS

    for p in model.parameters:
        default = None if p.name in ROTATIONS or p.name in LOOK_PRESETS else (
            p.name if p.name in PRESETS else ARKIT_PRESETS.get(p.name, p.name))
        name = given.get(p.name, default)
        if name is None:
            continue
        if name in LOOK_PRESETS:
            raise FormatError(f"{p.name} cannot drive {name!r}: a VRM animation moves the "
                              "eyes through lookAt, and lookUp/lookDown/lookLeft/lookRight "
                              "cannot be animated as expressions (map it to null)",
                              path="--mapping")
        if name in owner:
            raise FormatError(f"parameters {owner[name]} and {p.name} would both drive "
                              f"expression {name!r} (map one elsewhere or to null)",
                              path="--mapping")
        owner[name] = p.name
        out[p.name] = ("preset" if name in PRESETS else "custom", name)
    return out


def vrma_bytes(model: Model, mapping: str | os.PathLike[str] | None = None
               ) -> tuple[bytes, dict[str, tuple[str, str]]]:
    """The ``.vrma`` GLB and the parameter -> expression map it used."""
    from fesinc.interop.gltf import _gltf, keyed_sampler

    g = _gltf()
    chosen = expression_map(model, mapping)
    if not chosen:
        raise ModelError("no parameter to animate as an expression", where="parameters")
    for pname in chosen:
        p = model.parameter[pname]
        bad = [c.v for c in model.cps_by_parameter.get(pname, ()) if not 0 <= c.v <= 1]
        if bad or not 0 <= p.neutral <= 1:
            value = bad[0] if bad else p.neutral
            raise FormatError(f"VRM expression weights lie in 0..1, but {pname} has "
                              f"{float(value):g} (map it to null or rescale it)",
                              path="--format")
    blob = bytearray()
    doc = g.GLTF2(asset=g.Asset(version="2.0", generator="fesinc"), scene=0,
                  scenes=[g.Scene(nodes=[0])], nodes=[g.Node(name="fesinc", children=[])],
                  buffers=[g.Buffer(byteLength=0)], bufferViews=[], accessors=[],
                  animations=[])

    def view(values: list[float]) -> int:
        blob.extend(b"\0" * (-len(blob) % 4))
        start = len(blob)
        blob.extend(struct.pack(f"<{len(values)}f", *values))
        doc.bufferViews.append(g.BufferView(buffer=0, byteOffset=start,
                                            byteLength=len(blob) - start))
        return len(doc.bufferViews) - 1

    anim = g.Animation(name=model.name or "fesinc", samplers=[], channels=[])
    table: dict[str, dict[str, dict[str, int]]] = {"preset": {}, "custom": {}}
    for pname, (kind, expr) in chosen.items():
        cps = model.cps_by_parameter.get(pname, ())
        first = cps[0].v if cps else model.parameter[pname].neutral
        doc.nodes.append(g.Node(name=expr, translation=[float(first), 0.0, 0.0]))
        node = len(doc.nodes) - 1
        doc.nodes[0].children.append(node)
        table[kind][expr] = {"node": node}
        if not cps:
            continue
        anim.channels.append(g.AnimationChannel(
            sampler=keyed_sampler(model, pname, doc, anim, view, vec3=True),
            target=g.AnimationChannelTarget(node=node, path="translation")))
    if anim.channels:
        doc.animations.append(anim)
    expressions = {k: v for k, v in table.items() if v}
    doc.extensionsUsed = [EXTENSION]
    doc.extensions = {EXTENSION: {"specVersion": "1.0", "humanoid": {"humanBones": {}},
                                  "expressions": expressions}}
    blob.extend(b"\0" * (-len(blob) % 4))
    doc.buffers[0].byteLength = len(blob)
    if not blob:
        doc.buffers = []
    else:
        doc.set_binary_blob(bytes(blob))
    return b"".join(doc.save_to_bytes()), chosen


def write_vrma(model: Model, path: str | os.PathLike[str],
               mapping: str | os.PathLike[str] | None = None) -> dict[str, tuple[str, str]]:
    """Write the ``.vrma`` to ``path`` atomically; returns the expression map used."""
    data, chosen = vrma_bytes(model, mapping)
    atomic_write(path, data)
    return chosen


def read_vrma(path: str | os.PathLike[str]) -> dict[str, tuple[list[float], list[float]]]:
    """Read back the expression tracks: expression name -> (times, weights)."""
    from fesinc.interop.gltf import _floats, _load, _merged_buffer

    doc = _load(path)
    ext = (doc.extensions or {}).get(EXTENSION)
    if not isinstance(ext, dict):
        raise FormatError(f"no {EXTENSION} extension: not a VRM animation", file=str(path))
    by_node = {entry["node"]: name
               for kind in ("preset", "custom")
               for name, entry in (ext.get("expressions", {}).get(kind) or {}).items()}
    blob = bytes(_merged_buffer(doc, str(path)))
    out: dict[str, tuple[list[float], list[float]]] = {}
    for anim in doc.animations:
        for ch in anim.channels:
            name = by_node.get(ch.target.node)
            if name is None or ch.target.path != "translation":
                continue
            sampler = anim.samplers[ch.sampler]
            times = _floats(doc, blob, sampler.input, str(path), components=1)
            xyz = _floats(doc, blob, sampler.output, str(path), components=3)
            out[name] = (times, xyz[0::3])
    return out


__all__ = ["ARKIT_PRESETS", "EXTENSION", "LOOK_PRESETS", "PRESETS", "expression_map", "read_vrma",
           "vrma_bytes", "write_vrma"]
