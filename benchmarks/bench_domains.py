"""Domains on generated scenes: building, lowering and solving timed separately.

``interval`` on every size; ``exact`` where it accepts the model (its declared
``max_variables``). Groups are per scene size, so pytest-benchmark prints the
backends of one size side by side.
"""

from __future__ import annotations

from typing import Any

import pytest

from fesinc.backends import get
from fesinc.backends.base import refusal, requirements
from fesinc.backends.interval import propagate
from fesinc.model.animation import Model, compile_model
from fesinc.model.linear import LinearSystem
from fesinc.testing.scenes import BENCHMARK_SIZES, generate_scene


def _fresh(system: LinearSystem) -> LinearSystem:
    """An equal system object with no cached lowering (to time the lowering itself)."""
    return LinearSystem(system.variables, system.rows)


@pytest.mark.parametrize("n", BENCHMARK_SIZES, ids=lambda n: f"{n}cps")
def test_build(benchmark: Any, n: int) -> None:
    benchmark.group = f"{n:>5} CPs"
    model = benchmark(generate_scene, n)
    benchmark.extra_info.update(cps=len(model.control_points), rows=len(model.system.rows))


def test_compile(benchmark: Any, scene: Model) -> None:
    benchmark.group = f"{len(scene.control_points):>5} CPs"
    system = benchmark(compile_model, scene)
    benchmark.extra_info.update(variables=len(system.variables), rows=len(system.rows))


def test_interval_lower_and_propagate(benchmark: Any, scene: Model) -> None:
    """First call on a new system: float CSR, graph lowering and the propagation."""
    benchmark.group = f"{len(scene.control_points):>5} CPs"
    system = scene.system
    benchmark.pedantic(propagate, setup=lambda: ((_fresh(system),), {}), rounds=5)


def test_interval_domains(benchmark: Any, scene: Model) -> None:
    """Domains on a lowered system (what each strategy step or drag pays)."""
    benchmark.group = f"{len(scene.control_points):>5} CPs"
    backend = get("interval")
    system = scene.system
    backend.domains(system)  # lowering cached
    d = benchmark(backend.domains, system)
    assert d.feasible
    benchmark.extra_info.update(rounds=backend.last_rounds, kind=d.kind.value)


def test_interval_domains_every_bound(benchmark: Any, scene: Model) -> None:
    """As above, and every end turned into a ``Fraction`` (a full dump)."""
    benchmark.group = f"{len(scene.control_points):>5} CPs"
    backend = get("interval")
    system = scene.system
    backend.domains(system)
    benchmark(lambda: dict(backend.domains(system).bounds))


def test_exact_domains(benchmark: Any, scene: Model) -> None:
    benchmark.group = f"{len(scene.control_points):>5} CPs"
    backend = get("exact")
    system = scene.system
    why = refusal(backend.capabilities, requirements(system))
    if why is not None:
        pytest.skip(f"exact {why}")
    rounds = 3 if len(system.variables) <= 200 else 1
    d = benchmark.pedantic(backend.domains, args=(system,), rounds=rounds, iterations=1)
    assert d.feasible
    benchmark.extra_info.update(optimisations=getattr(backend, "last_optimisations", None))
