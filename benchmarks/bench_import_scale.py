"""Import time against take length: 15 s, 60 s and 240 s of 61 channels at 30 rows per
second (60-fps timecodes), synthesised from the real Live Link Face take (its rows repeated,
timecodes continued), read and fitted at 0.5 %, free vertices and on samples.

Times are CPU seconds (``time.process_time``: the machine is shared, so wall time says
more about the neighbours than about fesinc), with the fit in this process
(``workers=1``) so that the CPU time is all of it. Linear cost shows as a constant CPU
time per second of take; each result's ``extra_info`` records it, and the growth against
the shortest take measured in the same run (``growth``: CPU ratio / length ratio, 1.0 for
linear).

Run with ``python -m pytest benchmarks/bench_import_scale.py --benchmark-only -s``, or
``python benchmarks/bench_import_scale.py [SECONDS...]`` for the table alone.
"""

from __future__ import annotations

import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from fesinc.interop import import_recording, read_recording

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


def measure(seconds: int, on_samples: bool) -> Measured:
    """Read, then import, a synthesised take of ``seconds``: CPU times and counts."""
    with tempfile.TemporaryDirectory() as tmp:
        path = synthesise(seconds, Path(tmp))
        start = time.process_time()
        read_recording(path)
        read = time.process_time() - start
        start = time.process_time()
        _, report = import_recording(path, "0.5%", on_samples=on_samples, workers=1)
        return Measured(seconds, read, time.process_time() - start, report.samples,
                        report.cps)


_SHORTEST: dict[bool, Measured] = {}


def growth(m: Measured, base: Measured) -> float:
    """CPU-time ratio over length ratio against ``base`` (1.0: linear in take length)."""
    return (m.total / base.total) / (m.seconds / base.seconds)


@pytest.mark.benchmark(group="import a Live Link Face take (CPU time)")
@pytest.mark.parametrize("on_samples", [True, False], ids=["on-samples", "free"])
@pytest.mark.parametrize("seconds", LENGTHS)
def test_import_scale(benchmark: Any, seconds: int, on_samples: bool) -> None:
    m = benchmark.pedantic(measure, (seconds, on_samples), rounds=1, iterations=1)
    base = _SHORTEST.setdefault(on_samples, m)
    benchmark.extra_info.update(
        take_seconds=seconds, samples=m.samples, cps=m.cps, read_cpu_s=round(m.read, 3),
        import_cpu_s=round(m.total, 3), cpu_per_take_second=round(m.per_take_second, 4),
        growth_vs_shortest=round(growth(m, base), 3), shortest=base.seconds)
    print(f"\n{seconds} s, {'on samples' if on_samples else 'free'}: read {m.read:.2f} s, "
          f"import {m.total:.2f} s CPU ({m.per_take_second:.3f} s per take second, growth "
          f"{growth(m, base):.2f} vs {base.seconds} s), {m.samples} samples -> {m.cps} CPs")
    assert m.cps <= m.samples


def table(lengths: tuple[int, ...]) -> str:
    """The Markdown table of CPU times per take length, on samples and free."""
    lines = ["| take | samples | read | import, on samples (CPs) | per take s | growth | "
             "import, free vertices (CPs) | per take s | growth |",
             "|---|---|---|---|---|---|---|---|---|"]
    first: dict[bool, Measured] = {}
    for secs in lengths:
        on, free = measure(secs, True), measure(secs, False)
        b_on, b_free = first.setdefault(True, on), first.setdefault(False, free)
        lines.append(f"| {secs} s | {on.samples} | {on.read:.2f} s | {on.total:.2f} s "
                     f"({on.cps}) | {on.per_take_second:.3f} s | {growth(on, b_on):.2f} | "
                     f"{free.total:.2f} s ({free.cps}) | {free.per_take_second:.3f} s | "
                     f"{growth(free, b_free):.2f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(tuple(int(a) for a in sys.argv[1:]) or LENGTHS))
