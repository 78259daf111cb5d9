"""Shared benchmark fixtures: generated scenes, built once per size and seed.

Run with ``python -m pytest benchmarks/<file>.py --benchmark-only``; the default
test run collects ``tests/`` only. Building a scene is itself timed in
``bench_domains.py`` (``test_build``); everything else reuses the cached models.
"""

from __future__ import annotations

from functools import cache

import pytest

from fesinc.model.animation import Model
from fesinc.testing.scenes import BENCHMARK_SIZES, generate_scene


@cache
def scene_for(n_cps: int, seed: int = 0) -> Model:
    """The generated scene of about ``n_cps`` CPs (cached: models are immutable)."""
    return generate_scene(n_cps, seed=seed)


@pytest.fixture(params=BENCHMARK_SIZES, ids=lambda n: f"{n}cps")
def scene(request: pytest.FixtureRequest) -> Model:
    """One generated scene per benchmark size (16, 100, 400, 1000, 4000 CPs)."""
    n: int = request.param
    return scene_for(n)
