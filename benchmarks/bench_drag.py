"""Drag steps against Cassowary: ``Session.move`` (clamp, repair, the exact check of the
rows it changed; the domains stay valid) and kiwisolver's suggest + update on the same
rows and the same targets, at 400, 1000 and 4000 CPs.

The rows of the compiled system (freezes included) are kiwisolver's required
constraints; the dragged point's ``t`` and ``v`` are its edit variables (strong). The
drags are planned once from the opening domains (a domain is a projection given the
freezes, so it stays valid while other points move), and both solvers get the same
targets in the same order. Times are CPU times (``time.process_time``: the machine is
shared), each step's the least of ``PASSES`` replays of the same plan from the same start
(a fresh session, a fresh kiwisolver solver: another engineer's process preempting one
step then shows in none of its minimum); the medians, the 95th percentiles and fesinc's
ratio to kiwisolver go to ``extra_info`` and are printed. Run with
``python -m pytest benchmarks/bench_drag.py --benchmark-only -s``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from fractions import Fraction
from typing import Any

import pytest
from bench_session import plan_drags

from fesinc.model.linear import LinearSystem
from fesinc.session import Session
from fesinc.testing.scenes import generate_scene

kiwisolver = pytest.importorskip("kiwisolver")

SIZES = (400, 1000, 4000)
ROUNDS = 30
PASSES = 3
Plan = list[tuple[str, Fraction, Fraction]]


def _quantiles(times: list[float]) -> tuple[float, float]:
    """Median and 95th percentile, in milliseconds."""
    ordered = sorted(times)
    return (1000 * ordered[len(ordered) // 2],
            1000 * ordered[min(len(ordered) - 1, round(0.95 * (len(ordered) - 1)))])


def _kiwi(system: LinearSystem) -> tuple[Any, list[Any]]:
    """A kiwisolver solver holding every row as a required constraint (no stays on the
    other variables, as the issue measured it)."""
    solver = kiwisolver.Solver()
    xs = [kiwisolver.Variable(name) for name in system.variables]
    for row in system.rows:
        if not row.terms:
            continue
        expr = sum((float(c) * xs[i] for i, c in row.terms[1:]), float(row.terms[0][1]) *
                   xs[row.terms[0][0]])
        if row.lo is not None and row.lo == row.hi:
            solver.addConstraint(expr == float(row.lo))
            continue
        if row.lo is not None:
            solver.addConstraint(expr >= float(row.lo))
        if row.hi is not None:
            solver.addConstraint(expr <= float(row.hi))
    solver.updateVariables()
    return solver, xs


def _kiwi_steps(session: Session, plan: Plan) -> list[float]:
    system = session.model.system
    solver, xs = _kiwi(system)
    index = system.index
    times = []
    for cp, t, v in plan:
        edits = [xs[index[f"{cp}.t"]], xs[index[f"{cp}.v"]]]
        for x in edits:
            solver.addEditVariable(x, "strong")
        start = time.process_time()
        solver.suggestValue(edits[0], float(t))
        solver.suggestValue(edits[1], float(v))
        solver.updateVariables()
        times.append(time.process_time() - start)
        for x in edits:
            solver.removeEditVariable(x)
    return times


def _fesinc_step(session: Session, times: list[float]) -> Callable[[str, Fraction, Fraction],
                                                                      None]:
    def step(cp: str, t: Fraction, v: Fraction) -> None:
        start = time.process_time()
        session.move(cp, t=t, v=v)
        assert session.domains.feasible  # a move changes no domain: still the session's
        times.append(time.process_time() - start)

    return step


def _least(passes: list[list[float]]) -> list[float]:
    """Each step's least time over the passes."""
    return [min(step) for step in zip(*passes, strict=True)]


@pytest.mark.parametrize("n", SIZES, ids=lambda n: f"{n}cps")
def test_drag_against_kiwisolver(benchmark: Any, n: int) -> None:
    model = generate_scene(n)
    session = Session(model, "lp")
    plan = plan_drags(session, ROUNDS + 1)
    kiwi = _least([_kiwi_steps(session, plan[1:]) for _ in range(PASSES)])
    passes: list[list[float]] = []
    for k in range(PASSES):
        if k:
            session = Session(model, "lp")  # the same start again
        times: list[float] = []
        step = _fesinc_step(session, times)
        step(*plan[0])  # warm-up: first imports, the order's keys
        times.clear()
        steps = iter(plan[1:])
        if k:
            for args in steps:
                step(*args)
        else:
            benchmark.group = f"drag {len(model.control_points):>5} CPs"
            benchmark.pedantic(lambda s=step, it=steps: s(*next(it)), rounds=ROUNDS,
                               iterations=1)
        passes.append(times)
    times = _least(passes)
    (f_med, f_p95), (k_med, k_p95) = _quantiles(times), _quantiles(kiwi)
    info = dict(cps=len(model.control_points), rows=len(model.system.rows),
                fesinc_median_ms=round(f_med, 2), fesinc_p95_ms=round(f_p95, 2),
                kiwi_median_ms=round(k_med, 3), kiwi_p95_ms=round(k_p95, 3),
                ratio_median=round(f_med / k_med, 2), ratio_p95=round(f_p95 / k_p95, 2))
    benchmark.extra_info.update(info)
    print(f"\ndrag {n} CPs: " + ", ".join(f"{k} {v}" for k, v in info.items()))
