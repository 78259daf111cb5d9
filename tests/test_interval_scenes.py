"""Generated scenes: consistent, deterministic, every constraint type, sizes as asked."""

from __future__ import annotations

import pytest

from fesinc.backends.interval import propagate
from fesinc.model import CONSTRAINT_TYPES
from fesinc.model.constraints import RelativeValue
from fesinc.model.linear import Shape, evaluate
from fesinc.testing.scenes import BENCHMARK_SIZES, generate_scene


@pytest.mark.parametrize("n", BENCHMARK_SIZES[:4])
def test_scene_is_consistent_and_about_the_size_asked(n: int) -> None:
    model = generate_scene(n, seed=n)
    assert evaluate(model.system, model.assignment()) == []
    assert 0.8 * n <= len(model.control_points) <= n + 8
    assert set(CONSTRAINT_TYPES) <= model.system.kinds
    assert any(isinstance(c, RelativeValue) and c.sign == -1 for c in model.constraints)
    assert any(c.interval.lo is None or c.interval.hi is None for c in model.constraints)
    assert model.frozen
    assert Shape.LINEAR in model.system.shapes


def test_scene_is_deterministic_per_seed_and_varies_across_seeds() -> None:
    assert generate_scene(100, seed=4) == generate_scene(100, seed=4)
    assert generate_scene(100, seed=4) != generate_scene(100, seed=5)
    assert not generate_scene(100, freezes=False).frozen


def test_scene_links_expressions_into_larger_components() -> None:
    model = generate_scene(400)
    assert any(c.id.endswith("after") for c in model.constraints)
    assert any(c.id.endswith("cue") for c in model.constraints)
    prop = propagate(model.system)
    assert not prop.infeasible


def test_scene_size_must_be_positive() -> None:
    with pytest.raises(ValueError, match="positive"):
        generate_scene(0)
