"""The benchmark scenes of issue 12: the long chained take and the constrained recording."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from fesinc.backends import get
from fesinc.backends.base import Status
from fesinc.io.jsonformat import dumps
from fesinc.model.animation import Model
from fesinc.model.linear import evaluate
from fesinc.testing.scenes import generate_chain_scene, generate_scene, recording_scene

TAKE = Path(__file__).resolve().parent / "data" / "livelinkface" / "alex_rom_4.csv"


def largest_component(model: Model) -> set[str]:
    """The variables of the largest connected component of the rows' variable graph."""
    system = model.system
    parent = list(range(len(system.variables)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for row in system.rows:
        first, *rest = [i for i, _ in row.terms]
        for j in rest:
            parent[root(j)] = root(first)
    roots = [root(i) for i in range(len(system.variables))]
    big, _ = Counter(roots).most_common(1)[0]
    return {v for v, r in zip(system.variables, roots, strict=True) if r == big}


# --- the long chain ----------------------------------------------------------------------------

@pytest.mark.parametrize("n", [16, 100, 400, 1000])
def test_the_chain_has_the_size_asked_and_is_consistent(n: int) -> None:
    take = generate_chain_scene(n, seed=2)
    assert len(take.control_points) == n
    assert evaluate(take.system, take.assignment()) == []
    assert {c.parameter for c in take.control_points} <= {p.name for p in take.parameters}
    assert take.duration >= max(c.t for c in take.control_points)


def test_the_chain_is_one_component_over_the_whole_take() -> None:
    take = generate_chain_scene(1000)
    times = {f"{c.id}.t" for c in take.control_points}
    assert times <= largest_component(take)
    # the generated scene of the same size falls apart into characters and cycles
    assert not {f"{c.id}.t" for c in generate_scene(1000).control_points} <= \
        largest_component(generate_scene(1000))
    kinds = Counter(c.TYPE for c in take.constraints)
    assert kinds["relative_duration"] > 50 and kinds["relative_value"] > 50
    assert take.duration > 100  # 25 cycles of 4 s: one long take
    assert not take.frozen


def test_the_chain_is_deterministic_per_seed() -> None:
    assert dumps(generate_chain_scene(200, seed=5)) == dumps(generate_chain_scene(200, seed=5))
    assert dumps(generate_chain_scene(200, seed=5)) != dumps(generate_chain_scene(200, seed=6))


def test_the_chain_with_freezes_is_feasible_for_lp() -> None:
    take = generate_chain_scene(120, seed=1, freezes=True)
    assert take.frozen and evaluate(take.system, take.assignment()) == []
    d = get("lp").domains(take.system)
    assert d.status is Status.FEASIBLE
    for name in take.frozen_variables:
        value = take.assignment()[name]
        assert d.bounds[name] == (value, value)


def test_the_chain_refuses_no_size() -> None:
    with pytest.raises(ValueError, match="positive"):
        generate_chain_scene(0)


# --- the recording with constraints ------------------------------------------------------------

def test_the_recording_scene_is_the_take_cut_and_constrained() -> None:
    short = recording_scene(TAKE, 1)
    longer = recording_scene(TAKE, 2)
    for take in (short, longer):
        assert evaluate(take.system, take.assignment()) == []
        assert take.fps == 60 and take.constraints
        assert all(set(c.cps()) <= set(take.cp) for c in take.constraints)
    assert max(c.t for c in short.control_points) < 1
    assert len(short.control_points) < len(longer.control_points)
    assert len(short.constraints) < len(longer.constraints)
    kinds = {c.TYPE for c in longer.constraints}
    assert {"duration", "speed", "value_change", "relative_value"} <= kinds
    assert get("lp").domains(longer.system).status is Status.FEASIBLE


def test_the_recording_scene_is_deterministic_per_seed() -> None:
    assert dumps(recording_scene(TAKE, 1, seed=3)) == dumps(recording_scene(TAKE, 1, seed=3))
    assert dumps(recording_scene(TAKE, 1, seed=3)) != dumps(recording_scene(TAKE, 1, seed=4))
