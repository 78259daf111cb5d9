"""Batch throughput on a local Dask cluster with one and two worker processes: importing the
eight Xface files at 2 FAPU (free vertices) a few times over.

Run with ``python -m pytest benchmarks/bench_batch.py --benchmark-only -s``, or
``python benchmarks/bench_batch.py`` for files per second alone.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest

from fesinc.batch import Options, local_client, run_batch

DATA = Path(__file__).resolve().parent.parent / "tests" / "data" / "fap-xface"
COPIES = 3  # 24 files


def _inputs(folder: Path) -> list[Path]:
    out = []
    for k in range(COPIES):
        for src in sorted(DATA.glob("*.fap")):
            dst = folder / f"{src.stem}-{k}.fap"
            shutil.copy(src, dst)
            out.append(dst)
    return out


def _workers_cpu(client: Any) -> float:
    """The CPU seconds the cluster's worker processes have used so far, summed."""
    return float(sum(client.run(time.process_time).values()))


def measure(workers: int) -> tuple[float, float]:
    """One forced batch import (cluster start not counted): files per wall second, and
    the workers' CPU seconds per file (wall time on a shared machine says as much about
    the neighbours as about fesinc; the CPU per file shows what the work itself cost)."""
    with tempfile.TemporaryDirectory() as tmp, local_client(workers) as client:
        files = _inputs(Path(tmp))
        client.run(lambda: __import__("fesinc.interop.freefit"))  # warm the workers
        cpu = _workers_cpu(client)
        start = time.perf_counter()
        summary = run_batch(client, "import", files, Path(tmp) / "out",
                            Options(tolerance="2"), force=True)
        took = time.perf_counter() - start
        cpu = _workers_cpu(client) - cpu
        assert summary.counts["done"] == len(files)
        return len(files) / took, cpu / len(files)


def throughput(workers: int) -> float:
    """Files per second for one forced batch import (cluster start not counted)."""
    return measure(workers)[0]


@pytest.mark.benchmark(group="batch import, local cluster")
@pytest.mark.parametrize("workers", [1, 2])
def test_batch_throughput(benchmark: Any, workers: int) -> None:
    rate = benchmark.pedantic(throughput, (workers,), rounds=1, iterations=1)
    print(f"\n{workers} worker(s): {rate:.2f} files/s")
    assert rate > 0


if __name__ == "__main__":
    for n in (1, 2):
        rate, per_file = measure(n)
        print(f"{n} worker(s): {rate:.2f} files/s, {per_file:.2f} s worker CPU a file "
              f"({COPIES * 8} Xface files, 2 FAPU)")
