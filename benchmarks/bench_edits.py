"""Edits against full recomputation (issue 12): what adding, refusing, freezing and
unfreezing cost next to the full domains computation of the same model, in CPU seconds.

Scenes: generated ones (:func:`~fesinc.testing.scenes.generate_scene`), long takes whose
expressions are chained by relative constraints
(:func:`~fesinc.testing.scenes.generate_chain_scene`) and the Live Link Face take with
constraints added (:func:`~fesinc.testing.scenes.recording_scene`), at about 1000 and
4000 CPs. For each: the full ``lp`` domains, plain and certified; the session's edits:

- ``add``: add a constraint the animation satisfies (the domains refreshed);
- ``refuse``: add one beyond a coordinate's domain (refused, with its conflict);
- ``freeze`` / ``unfreeze``: a free CP, both coordinates.

Each edit's median CPU time is divided by the plain full domains of the model it
starts from (the issue's target: ≤ 0.1×); the long takes' full domains are divided by
the generated scene's of the same size (target: ≤ 2×). Figures go to ``extra_info``
and are printed. Between rounds the session undoes what the round did, so every
round edits the same model, each with a different constraint or CP. Times are CPU
times (``time.process_time``): the machine is shared.

- ``python -m pytest benchmarks/bench_edits.py --benchmark-only -s`` runs the 1000-CP
  cases (a few minutes); ``FESINC_BENCH_LARGE=1`` adds the 4000-CP ones;
- ``python benchmarks/bench_edits.py [SIZES...]`` prints one table (default 1000 4000).
"""

from __future__ import annotations

import os
import random
import statistics
import sys
import time
from collections.abc import Callable
from fractions import Fraction
from functools import cache
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from _timing import median_seconds

from fesinc.backends.lp import LpBackend
from fesinc.errors import InconsistentError
from fesinc.model.animation import Model
from fesinc.model.constraints import Constraint, Duration, Speed, TimeRange, ValueChange
from fesinc.model.interval import Interval
from fesinc.session import Session
from fesinc.testing.scenes import generate_chain_scene, generate_scene, recording_scene

TAKE = Path(__file__).resolve().parent.parent / "tests" / "data" / "livelinkface" / \
    "alex_rom_4.csv"
SIZES = (1000, 4000)
KINDS = ("generated", "chain", "recording")
RECORDING_SECONDS = {1000: 8, 4000: 26}  # of the take, fitted on samples at 0.5 %: ~n CPs
ROUNDS = {1000: 3, 4000: 2}  # rounds per edit (the long takes' edits take seconds)
WARM_UP_CPS = 2000
TARGET_EDIT = 0.1  # an edit's CPU time over a full domains computation's (issue 12)
TARGET_CHAIN = 2.0  # a long take's full domains over a generated scene's of its size
LARGE = pytest.mark.skipif(not os.environ.get("FESINC_BENCH_LARGE"),
                           reason="a 4000-CP case: FESINC_BENCH_LARGE=1 runs it")
TENTH = Fraction(1, 10)


@cache
def scene(kind: str, n: int) -> Model:
    """The scene of ``kind`` at about ``n`` CPs (cached: models are immutable)."""
    if kind == "generated":
        return generate_scene(n)
    if kind == "chain":
        return generate_chain_scene(n)
    return recording_scene(TAKE, RECORDING_SECONDS[n])


@cache
def full_domains(kind: str, n: int, certify: bool = False) -> float:
    """CPU seconds of the full ``lp`` domains of the scene (median of 3; 1 run certified)."""
    system = scene(kind, n).system
    return median_seconds(lambda: LpBackend().domains(system, certify=certify), 1 if certify else 3)


# --- the edits -------------------------------------------------------------------------------
# Each prepares its round untimed (choosing a constraint or CP) and returns the timed call.

Prepared = Callable[[], object]


def _free_cps(model: Model) -> list[str]:
    frozen = model.frozen_variables
    return [c.id for c in model.control_points
            if f"{c.id}.t" not in frozen and f"{c.id}.v" not in frozen]


def _satisfied(model: Model, rng: random.Random, cid: str) -> Constraint:
    """A duration, value change or speed between two free CPs around what they do now."""
    a, b = sorted((model.cp[x] for x in rng.sample(_free_cps(model), 2)), key=lambda c: c.t)
    dt, dv = b.t - a.t, b.v - a.v
    kind = rng.choice(("duration", "value_change", "speed"))
    if kind == "speed" and dt >= model.gap:
        s = dv / dt
        return Speed(id=cid, interval=Interval(s - abs(s) / 2 - TENTH, s + abs(s) / 2 + TENTH),
                     from_cp=a.id, to_cp=b.id)
    if kind == "value_change":
        return ValueChange(id=cid, interval=Interval(dv - TENTH, dv + TENTH), from_cp=a.id,
                           to_cp=b.id)
    return Duration(id=cid, interval=Interval(dt - TENTH, dt + TENTH), from_cp=a.id,
                    to_cp=b.id)


def _add(s: Session, rng: random.Random, k: int) -> Prepared:
    c = _satisfied(s.model, rng, f"bench_add{k}")
    return lambda: s.add_constraint(c)


def _refuse(s: Session, rng: random.Random, k: int) -> Prepared:
    """A time range past the latest time a constrained CP can have (its domain's end
    lies before the animation's end, so constraints, not the range, hold it there)."""
    model = s.model
    held = [c for c in _free_cps(model) if (hi := s.domains[f"{c}.t"][1]) is not None
            and hi < model.duration - TENTH]
    cp = rng.choice(held)
    hi = s.domains[f"{cp}.t"][1]
    assert hi is not None
    c = TimeRange(id=f"bench_refuse{k}", interval=Interval(hi + TENTH / 2, hi + TENTH), cp=cp)

    def run() -> None:
        try:
            s.add_constraint(c)
        except InconsistentError as exc:
            assert c.id in exc.conflict
            conflicts.append(len(exc.conflict))
        else:  # pragma: no cover - the time range lies beyond the domain
            raise AssertionError(f"{c} was accepted")
    return run


def _freeze(s: Session, rng: random.Random, k: int) -> Prepared:
    cp = rng.choice(_free_cps(s.model))
    return lambda: s.freeze(cp)


def _unfreeze(s: Session, rng: random.Random, k: int) -> Prepared:
    cp = rng.choice(_free_cps(s.model))
    s.freeze(cp)  # untimed: the round times the unfreeze only
    return lambda: s.unfreeze(cp)


EDITS: dict[str, Callable[[Session, random.Random, int], Prepared]] = {
    "add": _add, "refuse": _refuse, "freeze": _freeze, "unfreeze": _unfreeze}
conflicts: list[int] = []  # the refusals' conflict sizes, for the report


class Edits:
    """One session on a scene; ``round(edit)`` undoes back to the opening state, then
    prepares the next round of ``edit`` (untimed) and returns its timed call."""

    def __init__(self, kind: str, n: int, seed: int = 1) -> None:
        self.session = Session(scene(kind, n), "lp")
        self.rng = random.Random(seed)
        self.count = 0

    def round(self, edit: str) -> Prepared:
        s = self.session
        while s.history:
            s.undo()
        self.count += 1
        return EDITS[edit](s, self.rng, self.count)

    def warm_up(self, edit: str) -> None:
        """One untimed round of ``edit`` (first calls import and compile) on a scene of at
        most :data:`WARM_UP_CPS` CPs (on larger ones that is noise, and a round is long)."""
        if len(self.session.model.control_points) <= WARM_UP_CPS:
            self.round(edit)()

    def measure(self, edit: str, rounds: int) -> list[float]:
        """CPU seconds of ``rounds`` rounds of ``edit`` (after a warm-up)."""
        self.warm_up(edit)
        out: list[float] = []
        for _ in range(rounds):
            _timing(out)(self.round(edit))
        return out


@cache
def edits(kind: str, n: int) -> Edits:
    """The benchmark's session on a scene (opened once per run)."""
    return Edits(kind, n)


# --- pytest-benchmark --------------------------------------------------------------------------

CASES = [pytest.param(k, n, id=f"{k}-{n}", marks=[LARGE] if n > 1000 else [])
         for n in SIZES for k in KINDS]


def _timing(cpu: list[float]) -> Callable[[Prepared], None]:
    """The benchmark's target: run a prepared call, recording its CPU seconds in ``cpu``."""
    def run(call: Prepared) -> None:
        t = time.process_time()
        call()
        cpu.append(time.process_time() - t)
    return run


def _report(benchmark: Any, what: str, **info: Any) -> None:
    benchmark.extra_info.update(info)
    shown = ", ".join(f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}"
                      for k, v in info.items())
    print(f"\n{what}: {shown}")


@pytest.mark.parametrize("certify", [False, True], ids=["plain", "certified"])
@pytest.mark.parametrize(("kind", "n"), CASES)
def test_full_domains(benchmark: Any, kind: str, n: int, certify: bool) -> None:
    """The full ``lp`` domains of the scene (the denominator of every ratio)."""
    system = scene(kind, n).system
    benchmark.group = f"full domains {n}"
    cpu: list[float] = []
    call = (lambda: LpBackend().domains(system, certify=certify),)
    benchmark.pedantic(_timing(cpu), setup=lambda: (call, {}), rounds=1 if certify else 3,
                       iterations=1)
    info: dict[str, Any] = {"cps": len(scene(kind, n).control_points),
                            "cpu_s": statistics.median(cpu)}
    if kind != "generated":
        info["vs_generated"] = info["cpu_s"] / full_domains("generated", n, certify)
        info["target_vs_generated"] = TARGET_CHAIN
    _report(benchmark, f"full domains {kind} {n} {'certified' if certify else 'plain'}",
            **info)


@pytest.mark.parametrize("edit", list(EDITS))
@pytest.mark.parametrize(("kind", "n"), CASES)
def test_edit(benchmark: Any, kind: str, n: int, edit: str) -> None:
    """One session edit, its CPU time and its ratio to the model's full domains."""
    e = edits(kind, n)
    benchmark.group = f"edits {kind} {n}"
    cpu: list[float] = []
    e.warm_up(edit)
    del conflicts[:]
    benchmark.pedantic(_timing(cpu), setup=lambda: ((e.round(edit),), {}), rounds=ROUNDS[n],
                       iterations=1)
    median = statistics.median(cpu)
    full = full_domains(kind, n)
    info: dict[str, Any] = {"cps": len(e.session.model.control_points), "cpu_s": median,
                            "full_domains_s": full, "ratio": median / full,
                            "target_ratio": TARGET_EDIT}
    if conflicts:
        info["conflict_size"] = statistics.median(conflicts)
    _report(benchmark, f"{edit} {kind} {n}", **info)


# --- one table ---------------------------------------------------------------------------------

def main(sizes: tuple[int, ...]) -> None:
    """Print every figure of this benchmark for ``sizes``."""
    print(f"{'scene':>10} {'CPs':>5} {'full lp':>8} {'certified':>9} {'vs gen':>6}  "
          + "  ".join(f"{e:>15}" for e in EDITS), flush=True)
    for n in sizes:
        for kind in KINDS:
            full = full_domains(kind, n)
            certified = full_domains(kind, n, True)
            ratio = full / full_domains("generated", n)
            e = edits(kind, n)
            cells = []
            for edit in EDITS:
                t = statistics.median(e.measure(edit, ROUNDS[n]))
                cells.append(f"{t:>7.3f}s {t / full:>5.2f}x")
            print(f"{kind:>10} {len(scene(kind, n).control_points):>5} {full:>7.3f}s "
                  f"{certified:>8.2f}s {ratio:>5.2f}x  " + "  ".join(cells), flush=True)
    print(f"targets: each edit <= {TARGET_EDIT}x the full domains; long takes <= "
          f"{TARGET_CHAIN}x the generated scene's full domains")


if __name__ == "__main__":
    main(tuple(int(a) for a in sys.argv[1:]) or SIZES)
