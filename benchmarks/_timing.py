"""The median time of a call, for the benchmarks' printed tables (pytest-benchmark times
its own rounds). CPU time by default: the machine is shared, and wall time says more
about the neighbours than about fesinc."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median_seconds(fn: Callable[[], object], repeat: int,
                   clock: Callable[[], float] = time.process_time) -> float:
    """Median seconds of ``fn`` over ``repeat`` calls, read on ``clock``."""
    times = []
    for _ in range(repeat):
        t = clock()
        fn()
        times.append(clock() - t)
    return statistics.median(times)
