"""A recording (sampled channels) and its import into a fesinc model through the fit.

Readers (:mod:`fesinc.interop.fap`, :mod:`fesinc.interop.arkit`) turn a file into a
:class:`Recording`: per channel, runs of ``(frame, value)`` samples. A *run* is a
stretch of frames where the file has a value; between runs the file has none (a FAP
masked off, say). :func:`to_model` fits every run on its own — by default with
:func:`fesinc.interop.freefit.fit_free` (the fewest CPs on the frame grid, values free
within the tolerance), with ``on_samples=True`` by
:func:`fesinc.interop.fit.fit_polyline` (every CP a recorded sample) — so both ends of
every run are CPs and no CP is ever placed outside a run. Inside a gap the model's curve is, as
every fesinc curve, the straight line between the CPs around it (before the first
or after the last run it holds the end value): that line is interpolation, not
data, and the report lists each gap so nobody mistakes it for a recording.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, overload

from fesinc.errors import ModelError
from fesinc.interop.fit import fit_polyline
from fesinc.interop.freefit import fit_free, fit_free_scaled, kernel
from fesinc.model.animation import ControlPoint, Model, Parameter
from fesinc.model.numbers import fraction_text, to_fraction

Sample = tuple[int, Fraction]


class ScaledRun(Sequence[Sample]):
    """A run of samples held as numpy integers: ``(frames[k], nums[k] / den)``, exact.

    What a fast reader hands the fit (no Python object per sample: a one-minute take
    has 110 000); it reads as the tuple of ``(frame, Fraction)`` it stands for.
    """

    __slots__ = ("den", "frames", "nums")

    def __init__(self, frames: Any, nums: Any, den: int) -> None:
        self.frames, self.nums, self.den = frames, nums, den

    def __len__(self) -> int:
        return len(self.frames)

    @overload
    def __getitem__(self, k: int) -> Sample: ...
    @overload
    def __getitem__(self, k: slice) -> tuple[Sample, ...]: ...

    def __getitem__(self, k: int | slice) -> Sample | tuple[Sample, ...]:
        if isinstance(k, slice):
            return tuple(self)[k]
        return int(self.frames[k]), Fraction(int(self.nums[k]), self.den)

    def __iter__(self) -> Iterator[Sample]:
        den = self.den
        for f, n in zip(self.frames.tolist(), self.nums.tolist(), strict=True):
            yield f, Fraction(n, den)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, ScaledRun | tuple):
            return tuple(self) == tuple(other)
        return NotImplemented

    def __hash__(self) -> int:
        return hash(tuple(self))

    def __repr__(self) -> str:
        return f"ScaledRun({len(self)} samples / {self.den})"

    def extent(self) -> tuple[Fraction, Fraction]:
        """The smallest and largest value, exactly."""
        return (Fraction(int(self.nums.min()), self.den),
                Fraction(int(self.nums.max()), self.den))


def _extent(run: Sequence[Sample]) -> tuple[Fraction, Fraction]:
    if isinstance(run, ScaledRun):
        return run.extent()
    values = [v for _, v in run]
    return min(values), max(values)


@dataclass(frozen=True, slots=True)
class Track:
    """One recorded channel: the parameter it becomes and its runs of samples.

    ``lo``/``hi`` are the default range; :func:`to_model` widens them to the observed
    values. ``runs`` are non-empty tuples of ``(frame, value)``, frames increasing
    within and across runs.
    """

    name: str
    lo: Fraction
    hi: Fraction
    runs: tuple[Sequence[Sample], ...]
    neutral: Fraction = Fraction(0)
    fap: int | None = None
    resolution: Fraction | None = None

    @property
    def samples(self) -> tuple[Sample, ...]:
        """Every sample of the track, its runs (the stretches between gaps) joined."""
        return tuple(s for run in self.runs for s in run)


@dataclass(frozen=True, slots=True)
class Recording:
    """What a reader found: frame rate, frame span, channels and remarks for the report.

    Frames are numbered from 0 (readers shift the file's first frame to 0); time of
    frame ``k`` is ``k / fps``.
    """

    name: str
    source: str
    fps: Fraction
    frames: int  # number of frames in the file (last frame index + 1)
    tracks: tuple[Track, ...]
    notes: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class Tolerance:
    """The fit's maximum error: absolute (parameter units) or a fraction of each range.

    ``Tolerance.parse("0.02")`` is 0.02 units for every parameter; ``"1%"`` is 1% of
    each parameter's range ``hi - lo`` (as imported), which suits files whose channels
    have different units (FAPU displacements next to 1e-5 rad rotations). Not of the
    recorded span: a channel that only jitters would then be fitted to its noise.
    """

    value: Fraction
    relative: bool = False

    def __post_init__(self) -> None:
        if self.value < 0:
            raise ModelError(f"tolerance must be >= 0, got {self}", where="tolerance")

    @classmethod
    def parse(cls, text: str | Fraction | int) -> Tolerance:
        """A tolerance from the command line's ``--tolerance``.

        Parameters
        ----------
        text
            An absolute amount (``"0.01"``) or a share of each parameter's range
            (``"0.25%"``).

        Returns
        -------
        Tolerance
            Absolute, or relative to the range.

        Raises
        ------
        ModelError
            Not a number.
        """
        if isinstance(text, str) and text.strip().endswith("%"):
            return cls(to_fraction(text.strip()[:-1], "tolerance") / 100, relative=True)
        return cls(to_fraction(text, "tolerance"))

    def absolute(self, lo: Fraction, hi: Fraction) -> Fraction:
        """The tolerance in units for a parameter of range ``[lo, hi]``."""
        return self.value * (hi - lo) if self.relative else self.value

    def __str__(self) -> str:
        return f"{fraction_text(self.value * 100)}%" if self.relative else fraction_text(self.value)


@dataclass(frozen=True, slots=True)
class ParameterReport:
    """How one channel was fitted."""

    name: str
    fap: int | None
    samples: int
    cps: int
    tolerance: Fraction  # absolute, in the parameter's units
    max_error: Fraction
    lo: Fraction
    hi: Fraction
    gaps: tuple[tuple[int, int], ...]  # inclusive frame ranges without a sample

    def to_json(self) -> dict[str, Any]:
        """This parameter's line of the import report, as ``fesinc import --json`` prints it."""
        return {"parameter": self.name, "fap": self.fap, "samples": self.samples,
                "cps": self.cps, "tolerance": self.tolerance, "max_error": self.max_error,
                "range": [self.lo, self.hi],
                "gaps": [list(g) for g in self.gaps]}


@dataclass(frozen=True, slots=True)
class ImportReport:
    """The import as a whole: tolerance asked for, per-parameter fits, totals, notes."""

    source: str
    fps: Fraction
    frames: int
    tolerance: Tolerance
    parameters: tuple[ParameterReport, ...]
    notes: tuple[str, ...] = field(default=())

    @property
    def samples(self) -> int:
        """The number of recorded samples, over every parameter."""
        return sum(p.samples for p in self.parameters)

    @property
    def cps(self) -> int:
        """The number of control points the fit kept, over every parameter."""
        return sum(p.cps for p in self.parameters)

    @property
    def max_error(self) -> Fraction:
        """The largest distance of a sample from its fitted curve, over every parameter."""
        return max((p.max_error for p in self.parameters), default=Fraction(0))

    def to_json(self) -> dict[str, Any]:
        """The import report as ``fesinc import --json`` prints it."""
        return {"source": self.source, "fps": self.fps, "frames": self.frames,
                "tolerance": str(self.tolerance), "samples": self.samples, "cps": self.cps,
                "max_error": self.max_error,
                "parameters": [p.to_json() for p in self.parameters],
                "notes": list(self.notes)}


def _gaps(runs: Sequence[Sequence[Sample]], frames: int) -> tuple[tuple[int, int], ...]:
    out: list[tuple[int, int]] = []
    edge = 0
    for run in runs:
        if run[0][0] > edge:
            out.append((edge, run[0][0] - 1))
        edge = run[-1][0] + 1
    if edge < frames:
        out.append((edge, frames - 1))
    return tuple(out)


def fit_run(run: Sequence[Sample], err: Fraction, lo: Fraction, hi: Fraction,
            on_samples: bool = False) -> tuple[list[tuple[int, Fraction]], Fraction]:
    """One run's CPs ``(frame, value)`` and the exact largest error they reach."""
    if isinstance(run, ScaledRun) and not on_samples:
        free = fit_free_scaled(run.frames, run.nums, run.den, err, lo, hi)
        return list(zip(free.frames, free.values, strict=True)), free.max_error
    xs = [f for f, _ in run]
    ys = [v for _, v in run]
    if on_samples:
        fit = fit_polyline(xs, ys, err)
        return [(xs[k], ys[k]) for k in fit.kept], fit.max_error
    free = fit_free(xs, ys, err, lo, hi)
    return list(zip(free.frames, free.values, strict=True)), free.max_error


#: Recordings with more samples than this fit their tracks in parallel processes.
PARALLEL_SAMPLES = 20_000
#: The same with the compiled free-vertex search: it fits about 180 000 samples a CPU
#: second, while each worker process pays about a second to load it, so a pool only
#: pays on takes of well over ten minutes.
PARALLEL_SAMPLES_COMPILED = 2_000_000

TrackFit = tuple[list[list[tuple[int, Fraction]]], Fraction]


def fit_track(runs: Sequence[Sequence[Sample]], err: Fraction, lo: Fraction, hi: Fraction,
              on_samples: bool) -> TrackFit:
    """Every run of one track: its CPs ``(frame, value)`` per run and the worst error."""
    out: list[list[tuple[int, Fraction]]] = []
    worst = Fraction(0)
    for run in runs:
        kept, reached = fit_run(run, err, lo, hi, on_samples)
        worst = max(worst, reached)
        out.append(kept)
    return out, worst


def _parallel_from(on_samples: bool) -> int:
    """The sample count from which a pool of processes pays (see the constants)."""
    return PARALLEL_SAMPLES if on_samples or kernel() is None else PARALLEL_SAMPLES_COMPILED


def _fit_all(jobs: list[tuple[tuple[Sequence[Sample], ...], Fraction, Fraction, Fraction]],
             on_samples: bool, workers: int | None,
             progress: Callable[[int, int], None] | None) -> list[TrackFit]:
    """Fit every track, in worker processes when the recording is large."""
    import os

    total = len(jobs)
    size = sum(len(run) for runs, *_ in jobs for run in runs)
    n = workers if workers is not None else (os.cpu_count() or 1)
    n = min(n, total)
    results: list[TrackFit | None] = [None] * total
    if n <= 1 or (workers is None and size < _parallel_from(on_samples)):
        for k, (runs, err, lo, hi) in enumerate(jobs):
            results[k] = fit_track(runs, err, lo, hi, on_samples)
            if progress is not None:
                progress(k + 1, total)
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=n) as pool:
            futures = {pool.submit(fit_track, runs, err, lo, hi, on_samples): k
                       for k, (runs, err, lo, hi) in enumerate(jobs)}
            for done, fut in enumerate(as_completed(futures), start=1):
                results[futures[fut]] = fut.result()
                if progress is not None:
                    progress(done, total)
    return [r for r in results if r is not None]


def to_model(recording: Recording,
             tolerance: Tolerance | Fraction | str = "1%",
             on_samples: bool = False, *, workers: int | None = None,
             progress: Callable[[int, int], None] | None = None
             ) -> tuple[Model, ImportReport]:
    """Fit every track of ``recording`` within ``tolerance`` and build a fesinc model.

    By default CPs lie on the frame grid with any value in the parameter's range (the
    fewest possible); ``on_samples=True`` keeps every CP on a recorded sample. Tracks
    are fitted in ``workers`` processes (default: one per core once the recording has
    :data:`PARALLEL_SAMPLES` samples, :data:`PARALLEL_SAMPLES_COMPILED` with the compiled
    free-vertex search); ``progress(done, total)`` is called per track.

    The model has no user constraints; its CP times are frames ``/ fps`` (so the
    implicit ``min_gap = 1/fps`` holds), its duration the last frame's time (one frame
    for a one-frame file), each range the union of the track's default range and its
    observed values.
    """
    tol = tolerance if isinstance(tolerance, Tolerance) else Tolerance.parse(tolerance)
    fps = recording.fps
    params: list[Parameter] = []
    tracks: list[Track] = []
    jobs = []
    for tr in recording.tracks:
        extents = [_extent(run) for run in tr.runs if len(run)]
        if not extents:
            continue
        lo = min(tr.lo, *(a for a, _ in extents))
        hi = max(tr.hi, *(b for _, b in extents))
        params.append(Parameter(name=tr.name, lo=lo, hi=hi,
                                neutral=min(max(tr.neutral, lo), hi),
                                fap=tr.fap, resolution=tr.resolution))
        tracks.append(tr)
        jobs.append((tr.runs, tol.absolute(lo, hi), lo, hi))
    fits = _fit_all(jobs, on_samples, workers, progress)
    cps: list[ControlPoint] = []
    reports: list[ParameterReport] = []
    times: dict[int, Fraction] = {}  # tracks share their frames: one time per frame
    for tr, (_, err, lo, hi), (runs, worst) in zip(tracks, jobs, fits, strict=True):
        count = 0
        for kept in runs:
            for frame, value in kept:
                t = times.get(frame)
                if t is None:
                    t = times[frame] = Fraction(frame) / fps
                cps.append(ControlPoint(id=f"{tr.name}-{count}", parameter=tr.name,
                                        t=t, v=value))
                count += 1
        reports.append(ParameterReport(tr.name, tr.fap, sum(len(r) for r in tr.runs), count,
                                       err, worst, lo, hi, _gaps(tr.runs, recording.frames)))
    last = max(recording.frames - 1, 1)
    model = Model(name=recording.name, duration=Fraction(last) / fps, fps=fps,
                  parameters=tuple(params), control_points=tuple(cps))
    report = ImportReport(recording.source, fps, recording.frames, tol, tuple(reports),
                          recording.notes)
    return model, report
