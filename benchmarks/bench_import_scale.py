"""Import time against take length: 15 s, 60 s and 240 s of 61 channels at 30 rows per
second (60-fps timecodes), synthesised from the real Live Link Face take (its rows repeated,
timecodes continued), read and fitted at 0.5 %, free vertices (with the compiled search,
numba, and with the pure-Python one, in the same run) and on samples.

Times are CPU seconds (``time.process_time``: the machine is shared, so wall time says
more about the neighbours than about fesinc), with the fit in this process
(``workers=1``) so that the CPU time is all of it. Linear cost shows as a constant CPU
time per second of take; each result's ``extra_info`` records it, and the growth against
the shortest take measured in the same run (``growth``: CPU ratio / length ratio, 1.0 for
linear).

The compiled search is measured warm (compiled once before); :func:`compile_times`
measures its first compile and a later load from the on-disk cache in fresh processes.

Run with ``python -m pytest benchmarks/bench_import_scale.py --benchmark-only -s``, or
``python benchmarks/bench_import_scale.py [SECONDS...]`` for the table alone.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

from fesinc.interop import freefit, import_recording, read_recording

TAKE = Path(__file__).resolve().parent.parent / "tests" / "data" / "livelinkface" / \
    "alex_rom_4.csv"
LENGTHS = (15, 60, 240)


def synthesise(seconds: int, folder: Path) -> Path:
    """A take of ``seconds`` made of the real take's rows (repeated as needed)."""
    lines = TAKE.read_text(encoding="utf-8").splitlines()
    header, rows = lines[0], lines[1:]
    out = [header]
    for k in range(seconds * 30):
        frame = 2 * k
        s, ff = divmod(frame, 60)
        m, s = divmod(s, 60)
        rest = rows[k % len(rows)].split(",", 1)[1]
        out.append(f"00:{m:02d}:{s:02d}:{ff:02d}.000,{rest}")
    path = folder / f"take-{seconds}s.csv"
    path.write_text("\n".join(out) + "\n", encoding="utf-8")
    return path


@dataclass(frozen=True)
class Measured:
    """One import: CPU seconds for reading alone and for read + fit, samples, CPs."""

    seconds: int
    read: float
    total: float
    samples: int
    cps: int

    @property
    def per_take_second(self) -> float:
        """CPU seconds of import per second of take (constant when cost is linear)."""
        return self.total / self.seconds


@contextlib.contextmanager
def python_search() -> Iterator[None]:
    """The free-vertex fit without the compiled search (as without numba)."""
    saved = freefit.kernel
    freefit.kernel = lambda: None
    try:
        yield
    finally:
        freefit.kernel = saved


def warm() -> None:
    """Compile (or load) the compiled search before timing it."""
    if freefit.kernel() is not None:
        freefit.fit_free([0, 2, 4], [Fraction(0), Fraction(1), Fraction(0)], Fraction(1, 4))


def measure(seconds: int, on_samples: bool, compiled: bool = True) -> Measured:
    """Read, then import, a synthesised take of ``seconds``: CPU times and counts."""
    warm()
    with tempfile.TemporaryDirectory() as tmp:
        path = synthesise(seconds, Path(tmp))
        start = time.process_time()
        read_recording(path)
        read = time.process_time() - start
        with contextlib.nullcontext() if compiled else python_search():
            start = time.process_time()
            _, report = import_recording(path, "0.5%", on_samples=on_samples, workers=1)
            took = time.process_time() - start
        return Measured(seconds, read, took, report.samples, report.cps)


def compile_times() -> tuple[float, float]:
    """CPU seconds of a fresh process's first free-vertex fit: with an empty numba cache
    (the compile) and again with the cache it left (the load)."""
    code = ("import time; from fractions import Fraction as F; t = time.process_time(); "
            "from fesinc.interop.freefit import fit_free; "
            "fit_free([0, 2, 4], [F(0), F(1), F(0)], F(1, 4), use_kernel=True); "
            "print(time.process_time() - t)")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold, warm_ = (float(subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                            capture_output=True, text=True).stdout)
                       for _ in range(2))
    return cold, warm_


_SHORTEST: dict[tuple[bool, bool], Measured] = {}


def growth(m: Measured, base: Measured) -> float:
    """CPU-time ratio over length ratio against ``base`` (1.0: linear in take length)."""
    return (m.total / base.total) / (m.seconds / base.seconds)


@pytest.mark.benchmark(group="import a Live Link Face take (CPU time)")
@pytest.mark.parametrize(("on_samples", "compiled"), [(True, True), (False, True),
                                                      (False, False)],
                         ids=["on-samples", "free", "free-python"])
@pytest.mark.parametrize("seconds", LENGTHS)
def test_import_scale(benchmark: Any, seconds: int, on_samples: bool, compiled: bool) -> None:
    if compiled and not on_samples:
        pytest.importorskip("numba")
    m = benchmark.pedantic(measure, (seconds, on_samples, compiled), rounds=1, iterations=1)
    base = _SHORTEST.setdefault((on_samples, compiled), m)
    benchmark.extra_info.update(
        take_seconds=seconds, samples=m.samples, cps=m.cps, read_cpu_s=round(m.read, 3),
        import_cpu_s=round(m.total, 3), cpu_per_take_second=round(m.per_take_second, 4),
        growth_vs_shortest=round(growth(m, base), 3), shortest=base.seconds)
    kind = "on samples" if on_samples else "free" if compiled else "free, Python search"
    print(f"\n{seconds} s, {kind}: read {m.read:.2f} s, "
          f"import {m.total:.2f} s CPU ({m.per_take_second:.3f} s per take second, growth "
          f"{growth(m, base):.2f} vs {base.seconds} s), {m.samples} samples -> {m.cps} CPs")
    assert m.cps <= m.samples


def table(lengths: tuple[int, ...]) -> str:
    """The Markdown table of CPU times per take length: on samples, free vertices with
    the compiled search and with the Python one (its ratio to the compiled, same run)."""
    lines = ["| take | samples | read | on samples (CPs) | growth | free, compiled (CPs) | "
             "per take s | growth | free, Python (CPs) | growth | Python / compiled |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    first: dict[str, Measured] = {}
    for secs in lengths:
        runs = {"on": measure(secs, True), "fast": measure(secs, False),
                "python": measure(secs, False, compiled=False)}
        g = {k: growth(m, first.setdefault(k, m)) for k, m in runs.items()}
        on, fast, py = runs["on"], runs["fast"], runs["python"]
        lines.append(f"| {secs} s | {on.samples} | {fast.read:.2f} s | {on.total:.2f} s "
                     f"({on.cps}) | {g['on']:.2f} | {fast.total:.2f} s ({fast.cps}) | "
                     f"{fast.per_take_second:.3f} s | {g['fast']:.2f} | {py.total:.2f} s "
                     f"({py.cps}) | {g['python']:.2f} | {py.total / fast.total:.1f}x |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(tuple(int(a) for a in sys.argv[1:]) or LENGTHS))
    if freefit.kernel() is not None:
        cold, loaded = compile_times()
        print(f"\ncompiled search, fresh process: first compile {cold:.1f} s CPU, "
              f"load from the cache {loaded:.2f} s CPU")
