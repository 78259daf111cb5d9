"""``lp`` domains against the baseline "two warm-started HiGHS LPs per variable".

One run compares both methods on the same generated scenes (every constraint
type, some freezes) of about 100, 400, 1000 and 4000 control points:

- ``python benchmarks/bench_lp.py`` prints medians and ratios (the figures quoted
  in the report), checking outside the timing that both give the same domains
  within the stated tolerance;
- ``python -m pytest benchmarks/bench_lp.py`` runs the same through
  pytest-benchmark (grouped by scene size), also checking the domains.

The baseline is built well: one HiGHS model for the whole system loaded in one
call from the CSR arrays (one-term rows as column bounds, the same lowering as
``lp``), then for every variable a min and a max LP that only change the
objective and hot-start from the previous basis with the primal simplex, the
fastest restart after an objective change (DESIGN.md). Building the shared
``system.csr`` happens before timing for both.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from _timing import median_seconds

from fesinc.backends import _highs
from fesinc.backends._highs import INF, Floats
from fesinc.backends.lp import TOLERANCE, LpBackend
from fesinc.model.linear import LinearSystem
from fesinc.testing.scenes import generate_scene

SIZES = (100, 400, 1000, 4000)


def baseline(system: LinearSystem) -> tuple[Floats, Floats]:
    """Min and max of every variable: two hot-started LPs each on the full model."""
    low = _highs.lower(system, {})
    h = _highs.new_highs()
    _highs.pass_model(h, low.col_lo, low.col_hi, low.indptr, low.indices, low.data,
                      low.row_lo, low.row_hi)
    if _highs.run(h) != "optimal":
        raise AssertionError("baseline: the scene should be feasible")
    h.setOptionValue("simplex_strategy", 4)
    lo, hi = np.empty(low.n), np.empty(low.n)
    one, zero = np.ones(1), np.zeros(1)
    for i in range(low.n):
        idx = np.array([i], dtype=np.int32)
        for sign, out in ((1.0, lo), (-1.0, hi)):
            h.changeColsCost(1, idx, sign * one)
            status = _highs.run(h)
            out[i] = h.getSolution().col_value[i] if status == "optimal" else -sign * INF
        h.changeColsCost(1, idx, zero)
    return lo, hi


def scene_system(n_cps: int) -> LinearSystem:
    system = generate_scene(n_cps).system
    _ = system.csr  # the shared float lowering is cached per system: built before timing
    return system


def check_same(system: LinearSystem, lo: Floats, hi: Floats) -> None:
    """Assert that ``lp``'s domains equal the baseline's within the stated tolerance."""
    dom = LpBackend().domains(system)
    tol = 2 * float(TOLERANCE)
    for i, name in enumerate(system.variables):
        for got, want in zip(dom[name], (lo[i], hi[i]), strict=True):
            if got is None:
                assert not np.isfinite(want), (name, got, want)
            else:
                assert abs(float(got) - want) <= tol * max(1.0, abs(want)), (name, got, want)


@pytest.mark.parametrize("n_cps", SIZES)
@pytest.mark.parametrize("method", ["lp", "baseline"])
def test_domains(benchmark: object, n_cps: int, method: str) -> None:
    system = scene_system(n_cps)
    run: Callable[[], object]
    if method == "lp":
        backend = LpBackend()
        backend.domains(system)  # HiGHS's one-off start-up outside the timing

        def run() -> object:
            return backend.domains(system)
    else:
        def run() -> object:
            return baseline(system)
    rounds = 1 if (method == "baseline" and n_cps >= 4000) else 3
    benchmark.group = f"{n_cps} CPs"  # type: ignore[attr-defined]
    result = benchmark.pedantic(run, rounds=rounds, iterations=1)  # type: ignore[attr-defined]
    if method == "baseline":
        check_same(system, *result)


def main(sizes: tuple[int, ...] = SIZES) -> None:
    print(f"{'CPs':>6} {'vars':>6} {'rows':>6} {'lp (s)':>9} {'baseline (s)':>13} {'ratio':>7}")
    backend = LpBackend()
    for n in sizes:
        system = scene_system(n)
        backend.domains(system)
        t_lp = median_seconds(lambda s=system: backend.domains(s),  # type: ignore[misc]
                              7, time.perf_counter)
        times = []
        result = None
        for _ in range(1 if n >= 4000 else 3):
            t = time.perf_counter()
            result = baseline(system)
            times.append(time.perf_counter() - t)
        assert result is not None
        check_same(system, *result)
        t_base = statistics.median(times)
        print(f"{n:>6} {len(system.variables):>6} {len(system.rows):>6} {t_lp:>9.4f} "
              f"{t_base:>13.3f} {t_base / t_lp:>7.1f}", flush=True)


if __name__ == "__main__":
    main(tuple(int(a) for a in sys.argv[1:]) or SIZES)
