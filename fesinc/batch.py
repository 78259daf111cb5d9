"""Batch work on a Dask cluster: import, check, domains, solve or make variants of many files.

:func:`run_batch` sends one task per input file to a ``dask.distributed.Client`` and
collects the results as they finish: one file's failure (a bad file, an inconsistent
model) is recorded as that file's error and never stops the others. Every output is
written atomically by the worker that made it (:func:`fesinc.io.atomic.atomic_write`),
so an output that exists is complete; a rerun skips a file whose outputs all exist and
are newer than the input and that the last summary records as done with the same
options (idempotent) unless ``force``. The summary (the options, each file's result or
error) is written atomically to ``OUTDIR/batch-JOB.json``, also when the batch is
interrupted (with the files finished by then).

Dask is imported only inside the functions that use it (``pip install fesinc[batch]``).
Without a client, :func:`local_client` starts an in-process-managed local cluster.
A cluster of several machines: ``dask scheduler --host HOST --port 8786`` on one,
``dask worker tcp://HOST:8786 --nworkers N --nthreads 1`` on each (fesinc installed
on all), then ``fesinc batch ... --scheduler tcp://HOST:8786``.
"""

from __future__ import annotations

import json
import os
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fesinc.errors import FesincError, FormatError, InconsistentError

if TYPE_CHECKING:
    from distributed import Client

JOBS = ("import", "check", "domains", "solve", "variants")


@dataclass(frozen=True, slots=True)
class Options:
    """What a job needs beyond its file (the CLI's options)."""

    tolerance: str = "0.5%"
    on_samples: bool = False
    fps: int | None = None  # a CSV take's timecode rate (None: inferred)
    backend: str | None = None
    count: int = 4  # variants per file
    seed: int = 0  # the variants' seed (variant K depends on it and K only)


@dataclass(slots=True)
class Summary:
    """The batch as a whole: one entry per input file, in the order given."""

    job: str
    outdir: str
    files: list[dict[str, Any]] = field(default_factory=list)
    seconds: float = 0.0
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def counts(self) -> dict[str, int]:
        """How many files were done, skipped (up to date) and failed."""
        out = {"done": 0, "skipped": 0, "failed": 0}
        for f in self.files:
            out[f["status"]] += 1
        return out

    def to_json(self) -> dict[str, Any]:
        """The summary as written to ``batch-JOB.json``: the job, the counts, each file."""
        return {"job": self.job, "outdir": self.outdir, "options": self.options,
                "seconds": round(self.seconds, 3), **self.counts, "files": self.files}


def outputs_for(job: str, path: Path, outdir: Path, options: Options) -> list[Path]:
    """The files a job writes for ``path``."""
    stem = path.stem
    if job in ("import", "solve"):
        return [outdir / f"{stem}.json"]
    if job == "variants":
        return [outdir / f"{stem}.variant-{k}.json" for k in range(1, options.count + 1)]
    return [outdir / f"{stem}.{job}.json"]


def _up_to_date(path: Path, outputs: Sequence[Path]) -> bool:
    try:
        source = path.stat().st_mtime
        return all(o.stat().st_mtime >= source for o in outputs)
    except OSError:
        return False


def _previous(summary: Path, options: dict[str, Any]) -> dict[Path, dict[str, Any]]:
    """The entries of the last summary that were done with ``options``, by input path:
    the files a rerun may skip (a summary that is missing, unreadable or made with other
    options gives none, so changing ``--tolerance`` or ``--seed`` redoes every file)."""
    try:
        data = json.loads(summary.read_text(encoding="utf-8"))
        if data.get("options") != options:
            return {}
        return {Path(e["file"]).resolve(): e for e in data["files"]
                if e.get("status") in ("done", "skipped")}
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return {}


def run_job(job: str, path: str, outdir: str, options: Options) -> dict[str, Any]:
    """One file's work, on a worker: never raises; the entry for the summary."""
    from fesinc.io.atomic import atomic_write

    start = time.perf_counter()
    entry: dict[str, Any] = {"file": path, "status": "done"}
    src = Path(path)
    outs = outputs_for(job, src, Path(outdir), options)
    try:
        entry["outputs"] = [str(o) for o in outs]
        entry["result"] = _work(job, src, outs, options, atomic_write)
    except FesincError as exc:
        entry.update(status="failed", error=str(exc))
    except Exception as exc:  # a worker must report, not die: the batch goes on
        entry.update(status="failed", error=f"internal error: {type(exc).__name__}: {exc}",
                     traceback=traceback.format_exc(limit=5))
    entry["seconds"] = round(time.perf_counter() - start, 4)
    return entry


def _work(job: str, src: Path, outs: Sequence[Path], options: Options,
          write: Callable[[Path, str], None]) -> dict[str, Any]:
    from fesinc.io import dumps, load
    from fesinc.io.jsonformat import moved_to

    if job == "import":
        from fesinc.interop import import_recording

        # one process per task: a Dask worker is daemonic and may start no pool of its
        # own (the cluster's workers are the parallelism)
        model, report = import_recording(src, options.tolerance, fps=options.fps,
                                         on_samples=options.on_samples, workers=1)
        write(outs[0], dumps(model))
        return {"samples": report.samples, "cps": report.cps,
                "max_error": str(report.max_error), "parameters": len(report.parameters)}
    model = load(src)
    if job == "check":
        from fesinc.api import check

        answer = check(model, options.backend).to_json()
        write(outs[0], json.dumps(answer, indent=2, default=str) + "\n")
        return {"consistent": answer["consistent"], "satisfied": answer["satisfied"]}
    if job == "domains":
        from fesinc.api import domains
        from fesinc.backends.base import Status
        from fesinc.cli import domains_json

        d = domains(model, options.backend)
        if d.status is Status.INFEASIBLE:
            raise InconsistentError("the constraints are inconsistent",
                                    conflict=d.conflict or ())
        write(outs[0], json.dumps(domains_json(model, d), indent=2) + "\n")
        return {"variables": len(d.bounds), "backend": d.backend}
    if job == "solve":
        from fesinc import strategies

        solved = strategies.solve(model, model.strategy, options.backend)
        write(outs[0], dumps(moved_to(solved, src, outs[0])))
        return {"variables": len(model.variables)}
    if job == "variants":  # what ``fesinc variants`` writes, file by file
        from fesinc.expressions import variants

        made = list(variants(model, options.count, options.seed, options.backend))
        for v, out in zip(made, outs, strict=True):
            write(out, dumps(moved_to(v.model, src, out)))
        return {"variants": len(made), "seeds": [v.seed for v in made]}
    raise FormatError(f"unknown batch job {job!r} (choose {', '.join(JOBS)})", path="job")


def _distributed() -> Any:
    """``dask.distributed`` (untyped), imported on first use; a one-line error without it."""
    import importlib

    try:
        return importlib.import_module("distributed")
    except ImportError:
        raise FormatError("batch work needs Dask: pip install 'fesinc[batch]'",
                          path="batch") from None


@contextmanager
def local_client(workers: int | None = None) -> Iterator[Any]:
    """A local cluster (worker processes on this machine, one thread each) and its client."""
    dist = _distributed()
    Client, LocalCluster = dist.Client, dist.LocalCluster
    n = workers if workers is not None else max(1, min(os.cpu_count() or 1, 8))
    # the scheduler's HTTP server (health, metrics) on a free local port, not on the
    # shared 8787 of every other cluster ("Port 8787 is already in use") nor on all
    # interfaces
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                      dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False},
                      host="127.0.0.1") as cluster, Client(cluster) as client:
        yield client


@contextmanager
def connect(scheduler: str, timeout: float = 10) -> Iterator[Any]:
    """A client of the scheduler at ``scheduler`` (``tcp://HOST:PORT``), or a one-line error."""
    try:
        client = _distributed().Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise FormatError(f"cannot reach the Dask scheduler ({exc})",
                          path="--scheduler") from None
    try:
        yield client
    finally:
        client.close()


def check_inputs(job: str, paths: Sequence[Path], outdir: Path, options: Options) -> None:
    """Refuse a batch before it starts: unknown job, no files, an output folder that is a
    file, or two inputs that would write the same output (:class:`FormatError`)."""
    if job not in JOBS:
        raise FormatError(f"unknown batch job {job!r} (choose {', '.join(JOBS)})", path="job")
    if not paths:
        raise FormatError("no input files", path="PATHS")
    if outdir.exists() and not outdir.is_dir():
        raise FormatError("not a folder", file=str(outdir))
    seen: dict[Path, Path] = {}
    for p in paths:
        for out in outputs_for(job, p, outdir, options):
            if out in seen:
                raise FormatError(f"'{seen[out]}' and '{p}' would both write '{out}'"
                                  " (rename one)", path="PATHS")
            seen[out] = p


def run_batch(client: Client, job: str, paths: Sequence[str | os.PathLike[str]],
              outdir: str | os.PathLike[str], options: Options | None = None, *,
              force: bool = False,
              on_result: Callable[[dict[str, Any]], None] | None = None) -> Summary:
    """Run ``job`` on every file of ``paths`` through ``client``; write the summary.

    A file is skipped (unless ``force``) when the last summary records it as done with
    the same ``options`` and its outputs are all newer than it; its entry keeps that
    run's result. ``on_result`` is called with each file's entry as it finishes (a
    progress bar).
    """
    as_completed = _distributed().as_completed
    opts = options if options is not None else Options()
    files = [Path(p) for p in paths]
    out = Path(outdir)
    check_inputs(job, files, out, opts)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    recorded = asdict(opts)
    done_before = {} if force else _previous(out / f"batch-{job}.json", recorded)
    entries: dict[int, dict[str, Any]] = {}
    pending: dict[Any, int] = {}
    for k, p in enumerate(files):
        outs = outputs_for(job, p, out, opts)
        before = done_before.get(p.resolve())
        if before is not None and _up_to_date(p, outs):
            entries[k] = {"file": str(p), "status": "skipped",
                          "outputs": [str(o) for o in outs]}
            if "result" in before:  # the result of the run that made the outputs
                entries[k]["result"] = before["result"]
            if on_result is not None:
                on_result(entries[k])
            continue
        fut = client.submit(run_job, job, str(p.resolve()), str(out.resolve()), opts,
                            key=f"fesinc-{job}-{k}-{p.name}-{time.time_ns()}", pure=False)
        pending[fut] = k
    try:
        for fut in as_completed(list(pending)):
            k = pending[fut]
            try:
                entry = fut.result()
            except Exception as exc:  # the worker died or the task could not run at all
                entry = {"file": str(files[k]), "status": "failed", "error":
                         f"the task failed on the cluster: {type(exc).__name__}: {exc}"}
            entry["file"] = str(files[k])
            if "error" in entry:  # the worker saw the absolute path; say the one given
                entry["error"] = entry["error"].replace(str(files[k].resolve()), str(files[k]))
            entries[k] = entry
            if on_result is not None:
                on_result(entry)
    finally:  # interrupted: the files finished so far still count for a rerun
        summary = Summary(job, str(out), [entries[k] for k in sorted(entries)],
                          time.perf_counter() - start, recorded)
        from fesinc.io.atomic import atomic_write

        atomic_write(out / f"batch-{job}.json",
                     json.dumps(summary.to_json(), indent=2) + "\n")
    return summary
