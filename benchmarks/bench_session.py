"""One drag step of the editor: move one CP, re-solve the rest with ``closest``, read the
domains — on generated scenes of about 100, 400 and 1000 CPs, per available backend.

The drags are planned once from the opening domains (a domain is a projection given
the freezes, so it stays valid while other CPs move): each round moves the next CP
of the plan to a fresh point of its domain, both coordinates. A move keeps the
system, so the session's domains stay valid without a backend call; the
``drag+domains`` variant adds what recomputing them would cost, for comparison.
Run with ``python -m pytest benchmarks/bench_session.py --benchmark-only``.
"""

from __future__ import annotations

import random
from fractions import Fraction
from typing import Any

import pytest

from fesinc.backends import get, registrations
from fesinc.backends.base import refusal, requirements
from fesinc.model.animation import Model
from fesinc.session import Session
from fesinc.testing.scenes import generate_scene

SIZES = (100, 400, 1000)
BACKENDS = [r.name for r in registrations()
            if r.availability().ok and r.name in ("interval", "lp", "exact", "cpsat")]
ROUNDS = 15


def plan_drags(session: Session, count: int, seed: int = 1) -> list[tuple[str, Fraction, Fraction]]:
    rng = random.Random(seed)
    model = session.model
    frozen = model.frozen_variables
    free = [c.id for c in model.control_points
            if f"{c.id}.t" not in frozen and f"{c.id}.v" not in frozen]
    plan = []
    for _ in range(count):
        cp = rng.choice(free)
        (tlo, thi), (vlo, vhi) = session.domains[f"{cp}.t"], session.domains[f"{cp}.v"]
        assert None not in (tlo, thi, vlo, vhi)
        t = tlo + (thi - tlo) * Fraction(rng.randrange(101), 100)  # type: ignore[operator]
        v = vlo + (vhi - vlo) * Fraction(rng.randrange(101), 100)  # type: ignore[operator]
        plan.append((cp, t, v))
    return plan


def _session(n: int, backend: str) -> tuple[Session, Model]:
    model = generate_scene(n)
    why = refusal(get(backend).capabilities, requirements(model.system))
    if why is not None:
        pytest.skip(f"{backend} {why}")
    return Session(model, backend), model


@pytest.mark.parametrize("recompute", [False, True], ids=["drag", "drag+domains"])
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("n", SIZES, ids=lambda n: f"{n}cps")
def test_drag_step(benchmark: Any, n: int, backend: str, recompute: bool) -> None:
    """``recompute``: also recompute the domains from scratch (what a move does not need)."""
    session, model = _session(n, backend)
    benchmark.group = f"drag {len(model.control_points):>5} CPs"
    plan = iter(plan_drags(session, ROUNDS + 1))
    changed: list[int] = []

    def step() -> None:
        cp, t, v = next(plan)
        result = session.move(cp, t=t, v=v)
        changed.append(len(result.changed))
        d = session.backend.domains(session.model.system) if recompute else session.domains
        assert d.feasible

    benchmark.pedantic(step, rounds=ROUNDS, iterations=1)
    benchmark.extra_info.update(cps=len(model.control_points),
                                moved_median=sorted(changed)[len(changed) // 2])
