"""The free-vertex fit on the Xface files at 2 FAPU: control points against the on-samples
fit and the issue's quantised search, and the time per file.

Run with ``python -m pytest benchmarks/bench_freefit.py --benchmark-only -s`` (``-s``
shows the table). ``python benchmarks/bench_freefit.py`` prints the table alone.
"""

from __future__ import annotations

import time
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

from fesinc.interop.fap import read_fap
from fesinc.interop.fit import fit_polyline
from fesinc.interop.freefit import fit_free, kernel
from fesinc.interop.recording import Recording

DATA = Path(__file__).resolve().parent.parent / "tests" / "data" / "fap-xface"
#: The issue's search over frame-time vertices with values on a 0.25-FAPU grid (2 FAPU).
QUANTISED = {"anger": 1513, "beg": 1407, "disgust": 1588, "fear": 1668, "happy-for": 1440,
             "hate": 1434, "joy": 1451, "pride": 1503}
TOLERANCE = Fraction(2)


def _fit_all(rec: Recording, free: bool, use_kernel: bool | None = None) -> int:
    count = 0
    for tr in rec.tracks:
        values = [v for _, v in tr.samples]
        lo, hi = min(tr.lo, *values), max(tr.hi, *values)
        for run in tr.runs:
            xs, ys = [f for f, _ in run], [v for _, v in run]
            count += (len(fit_free(xs, ys, TOLERANCE, lo, hi, use_kernel=use_kernel).frames)
                      if free
                      else len(fit_polyline(xs, ys, TOLERANCE).kept))
    return count


def table() -> str:
    compiled = kernel() is not None
    if compiled:  # compiled (or loaded from the cache) before the timing
        fit_free([0, 2, 4], [Fraction(0), Fraction(1), Fraction(0)], Fraction(1, 4))
    lines = ["| file | samples | on samples | quantised (issue) | free vertices | free vs "
             "quantised | fit CPU (free, compiled) | fit CPU (free, Python) |",
             "|---|---|---|---|---|---|---|---|"]
    for name in sorted(QUANTISED):
        rec = read_fap(DATA / f"{name}.fap")
        samples = sum(len(tr.samples) for tr in rec.tracks)
        ons = _fit_all(rec, free=False)
        start = time.process_time()  # CPU time: the machine is shared
        free = _fit_all(rec, free=True)
        took = time.process_time() - start
        start = time.process_time()
        python = _fit_all(rec, free=True, use_kernel=False)
        took_py = time.process_time() - start
        assert python == free  # the same optimum either way
        q = QUANTISED[name]
        lines.append(f"| {name}.fap | {samples} | {ons} ({ons / samples:.1%}) | {q} | "
                     f"{free} ({free / samples:.1%}) | {free - q:+d} ({(free - q) / q:+.1%}) "
                     f"| {f'{took:.2f} s' if compiled else '-'} | {took_py:.2f} s |")
    return "\n".join(lines)


@pytest.mark.benchmark(group="free-vertex fit, 2 FAPU")
@pytest.mark.parametrize("name", sorted(QUANTISED))
def test_free_fit_xface(benchmark: Any, name: str) -> None:
    rec = read_fap(DATA / f"{name}.fap")
    count = benchmark.pedantic(_fit_all, (rec, True), rounds=1, iterations=1)
    assert count <= QUANTISED[name]


def test_print_table(capsys: pytest.CaptureFixture[str]) -> None:
    text = table()
    with capsys.disabled():
        print("\n" + text)
    assert text.count("\n") == len(QUANTISED) + 1


if __name__ == "__main__":
    print(table())
