"""Building blocks: the library, loading, inserting (shift, rename, parameters, instances)."""

from __future__ import annotations

import json
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import pytest

import fesinc
from fesinc.blocks import find_block, insert_block, library, load_block, remove_instance
from fesinc.errors import FormatError, ModelError
from fesinc.model import Linear, Parameter, TimeRange, evaluate
from tests.conftest import EXAMPLES

F = Fraction
SCENE_PARAMETERS = {"mouth_l_x", "mouth_l_y", "mouth_r_x", "mouth_r_y", "eyelid_l_close",
                    "eyelid_r_close", "brow_l_raise", "brow_r_raise"}


def test_the_library_ships_smile_blink_and_brow_raise() -> None:
    lib = library()
    assert {"smile", "blink", "brow_raise"} <= set(lib)
    scene = fesinc.load(EXAMPLES / "scene.json")
    for name, path in lib.items():
        block = load_block(path)
        assert block.kind == "block" and block.name
        assert {p.name for p in block.parameters} <= SCENE_PARAMETERS
        for p in block.parameters:
            assert (p.lo, p.hi) == (scene.parameter[p.name].lo, scene.parameter[p.name].hi)
        assert min(c.t for c in block.control_points) == 0  # times relative to the start
        assert not evaluate(block.system, block.assignment()), name
        assert fesinc.check(block, "exact").consistent
        assert len(block.constraints) >= 8


def test_block_dynamics_are_believable() -> None:
    blink = load_block(library()["blink"])
    closing = blink.constraint["close"].interval
    assert closing.lo is not None and closing.hi is not None
    assert F(3, 100) <= closing.lo and closing.hi <= F(15, 100)  # a blink closes in ~0.1 s
    smile = load_block(library()["smile"])
    d = fesinc.domains(smile, "exact")
    lo, hi = d["ly1.t"]
    assert lo is not None and hi is not None and F(1, 10) <= lo and hi <= F(9, 10)


def test_load_block_refuses_an_animation() -> None:
    with pytest.raises(FormatError, match="expected a block"):
        load_block(EXAMPLES / "smile.json")


def test_insert_shifts_renames_and_registers_an_instance() -> None:
    model = fesinc.load(EXAMPLES / "smile.json")
    block = load_block(library()["smile"])
    out = insert_block(model, block, "2", prefix="s2_")
    inst = out.instances[-1]
    assert inst.name == "s2" and inst.block == block.name and inst.at == 2
    assert inst.control_points == tuple(f"s2_{c.id}" for c in block.control_points)
    assert inst.constraints == tuple(f"s2_{c.id}" for c in block.constraints)
    for c in block.control_points:
        new = out.cp[f"s2_{c.id}"]
        assert (new.t, new.v, new.parameter) == (c.t + 2, c.v, c.parameter)
    start = out.constraint["s2_start"]
    assert isinstance(start, TimeRange) and start.cp == "s2_ly0"
    assert start.interval == block.constraint["start"].interval.shifted(F(2))
    sync = out.constraint["s2_sync1"]
    assert isinstance(sync, Linear) and dict(sync.terms) == {"s2_ly1.t": 1, "s2_ry1.t": -1}
    assert sync.interval == block.constraint["sync1"].interval  # a time difference: unshifted
    assert out.parameters == model.parameters  # all four exist already
    # the original is untouched (pure), the result checks after re-solving
    assert len(model.control_points) == 16 and not model.instances
    solved = fesinc.solve(out, None, "exact")
    assert not evaluate(solved.system, solved.assignment())


def test_insert_adds_missing_parameters_and_refuses_other_ranges() -> None:
    model = fesinc.load(EXAMPLES / "smile.json")
    blink = load_block(library()["blink"])
    out = insert_block(model, blink, 1)
    assert {"eyelid_l_close", "eyelid_r_close"} <= set(out.parameter)
    assert out.instances[-1].name == "blink1"  # the default prefix: name + first free k
    again = insert_block(out, blink, 3)
    assert again.instances[-1].name == "blink2"
    narrow = replace(model, parameters=(*model.parameters,
                                        Parameter(name="eyelid_l_close", lo=F(0), hi=F(1, 2),
                                                  neutral=F(0))))
    with pytest.raises(ModelError, match=r"eyelid_l_close.*range"):
        insert_block(narrow, blink, 1)


def test_insert_refuses_collisions_and_starts_outside() -> None:
    model = fesinc.load(EXAMPLES / "smile.json")
    smile = load_block(library()["smile"])
    with pytest.raises(ModelError, match="exist already"):
        insert_block(model, smile, 2, prefix="")
    once = insert_block(model, smile, 2, prefix="s2_")
    with pytest.raises(ModelError, match="instance named 's2'"):
        insert_block(once, smile, 1, prefix="s2-")
    with pytest.raises(ModelError, match="outside"):
        insert_block(model, smile, 5)
    with pytest.raises(ModelError, match="not a block"):
        insert_block(model, model, 1)


def test_scene_is_built_from_block_instances() -> None:
    scene = fesinc.load(EXAMPLES / "scene.json")
    names = {i.name: i for i in scene.instances}
    assert list(names) == ["s1", "b1", "r1", "s2", "b2", "b3"]
    lib = {n: load_block(p) for n, p in library().items()}
    for inst in scene.instances:
        block = next(b for b in lib.values() if b.name == inst.block)
        assert len(inst.control_points) == len(block.control_points)
        for c in block.control_points:
            assert scene.cp[f"{inst.name}_{c.id}"].t == c.t + inst.at
    assert not evaluate(scene.system, scene.assignment())


def test_embedded_blocks_are_found_by_name_and_round_trip(tmp_path: Path) -> None:
    model = fesinc.load(EXAMPLES / "smile.json")
    blink = load_block(library()["blink"])
    carrying = replace(model, blocks=(replace(blink, name="quick blink"),))
    assert find_block(carrying, "quick blink").name == "quick blink"
    assert find_block(carrying, "blink") == blink  # the library
    assert find_block(carrying, str(library()["blink"])) == blink  # a path
    with pytest.raises(ModelError, match="quick blink"):
        find_block(carrying, "wink")
    path = tmp_path / "with_blocks.json"
    fesinc.save(carrying, path)
    assert fesinc.load(path) == carrying
    assert json.loads(path.read_text())["blocks"][0]["kind"] == "block"


def test_remove_instance_takes_its_points_and_constraints() -> None:
    scene = fesinc.load(EXAMPLES / "scene.json")
    out = remove_instance(scene, "b2", cascade=True)
    assert not any(c.startswith("b2_") for c in out.cp)
    assert "blink_after_smile" not in out.constraint  # named b2_l0: cascaded
    with pytest.raises(ModelError, match="blink_after_smile"):
        remove_instance(scene, "b2")


def test_the_library_is_package_data_so_installs_have_it() -> None:
    from pathlib import Path

    import fesinc
    from fesinc.blocks import LIBRARY, library

    assert LIBRARY.is_relative_to(Path(fesinc.__file__).parent)
    assert {"smile", "blink", "brow_raise"} <= set(library())
