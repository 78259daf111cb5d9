"""Certified domains against plain ``lp`` domains, and ``exact``, in one run (issue 11).

- ``python benchmarks/bench_certify.py [SIZES...]`` prints (after loading sympy once), per
  generated scene of about
  100, 400, 1000 and 4000 control points, and per chained and recorded scene of
  ``bench_edits`` (1000 and 4000), in CPU seconds: plain ``lp`` (median of 5), ``lp`` with
  ``certify=True`` and, on generated scenes, ``exact`` (one run each: they take seconds),
  the ratio certified / plain, and how the ends were closed; outside the timing it checks
  that every certificate verifies and that plain ends lie within lp's tolerance of them;
- ``python -m pytest benchmarks/bench_certify.py`` runs the small sizes through
  pytest-benchmark.
"""

from __future__ import annotations

import sys
import time
from functools import partial
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from _timing import median_seconds

from fesinc.backends._certify import certify_domains
from fesinc.backends.exact import ExactBackend
from fesinc.backends.lp import TOLERANCE, LpBackend
from fesinc.checker import verify_certificates
from fesinc.model.linear import LinearSystem
from fesinc.testing.scenes import generate_scene

SIZES = (100, 400, 1000, 4000)


def _agree(system: LinearSystem) -> str:
    plain = LpBackend().domains(system)
    proved = LpBackend().domains(system, certify=True)
    assert proved.certificates is not None
    count = verify_certificates(system, proved.certificates, proved.bounds)
    for name, (lo, hi) in proved.bounds.items():
        plo, phi = plain.bounds[name]
        assert lo is not None and hi is not None and plo is not None and phi is not None
        assert abs(lo - plo) <= TOLERANCE and abs(hi - phi) <= TOLERANCE, name
    return f"{count} certificates verified"


def main(sizes: tuple[int, ...]) -> None:
    """Print the table: generated scenes at every size, then the chained and the recorded
    scenes of ``bench_edits`` at the sizes it has them (1000, 4000)."""
    from bench_edits import RECORDING_SECONDS, scene

    certify_domains(generate_scene(20).system, backend="lp")  # sympy and flint loaded once
    print(f"{'scene':>10} {'CPs':>5} {'vars':>6} {'plain lp':>10} {'certified':>10} {'ratio':>7} "
          f"{'exact':>9}  local/fallback  check")
    for kind in ("generated", "chain", "recording"):
        for n in sizes:
            if kind != "generated" and n not in RECORDING_SECONDS:
                continue
            system: LinearSystem = scene(kind, n).system
            plain = median_seconds(partial(LpBackend().domains, system), 5)
            t = time.process_time()
            got = certify_domains(system, backend="lp")
            certified = time.process_time() - t
            exact = median_seconds(partial(ExactBackend().domains, system), 1) \
                if kind == "generated" else float("nan")
            note = _agree(system)
            print(f"{kind:>10} {n:>5} {len(system.variables):>6} {plain:>9.3f}s "
                  f"{certified:>9.2f}s {certified / plain:>6.1f}x {exact:>8.2f}s  "
                  f"{got.local}/{got.fallbacks}  {note}", flush=True)


@pytest.mark.parametrize("n", [100, 400])
def test_certified(benchmark: object, n: int) -> None:
    system = generate_scene(n).system
    benchmark.group = f"certify-{n}"  # type: ignore[attr-defined]
    benchmark(lambda: LpBackend().domains(system, certify=True))  # type: ignore[operator]
    _agree(system)


@pytest.mark.parametrize("n", [100, 400])
def test_plain(benchmark: object, n: int) -> None:
    system = generate_scene(n).system
    benchmark.group = f"certify-{n}"  # type: ignore[attr-defined]
    benchmark(lambda: LpBackend().domains(system))  # type: ignore[operator]


if __name__ == "__main__":
    main(tuple(int(a) for a in sys.argv[1:]) or SIZES)
