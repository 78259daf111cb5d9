"""``fesinc batch import|check|domains|solve|variants PATHS... -o OUTDIR`` on Dask.

An in-process-managed local cluster by default; ``--scheduler tcp://HOST:PORT`` for a
running one. Exit 0 when every file is done or skipped, 1 when any failed (the summary
``OUTDIR/batch-JOB.json`` says which and why), 2 on bad usage.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from fesinc.cli_support import JsonOption, note, print_json

PathsArgument = Annotated[list[Path], typer.Argument(
    help="The input files.", metavar="PATH", show_default=False)]
OutdirOption = Annotated[Path, typer.Option(
    "-o", "--out", metavar="OUTDIR", show_default=False,
    help="The folder for the outputs and the summary batch-JOB.json.")]
SchedulerOption = Annotated[str | None, typer.Option(
    "--scheduler", metavar="tcp://HOST:PORT", show_default=False,
    help="A running Dask scheduler; default: a local cluster on this machine.")]
WorkersOption = Annotated[int | None, typer.Option(
    "--workers", metavar="N", show_default=False,
    help="Worker processes of the local cluster; default: the cores (up to 8).")]
ForceOption = Annotated[bool, typer.Option(
    "--force", help="Redo every file, also those the last summary records as done with "
                    "these options (a rerun skips them otherwise).")]
BackendOption = Annotated[str | None, typer.Option(
    "--backend", "-b", metavar="NAME", show_default=False,
    help="The backend for check/domains/solve/variants; default: the configured one.")]


def _run(job: str, paths: list[Path], outdir: Path, scheduler: str | None,
         workers: int | None, force: bool, as_json: bool, **options: Any) -> None:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from fesinc.batch import Options, check_inputs, connect, local_client, run_batch
    from fesinc.errors import FormatError

    if workers is not None and workers <= 0:
        raise FormatError(f"must be positive, got {workers}", path="--workers")
    if scheduler is not None and workers is not None:
        raise FormatError("--workers applies to the local cluster only", path="--workers")
    if outdir.exists() and not outdir.is_dir():
        raise FormatError("not a folder", file=str(outdir))
    opts = Options(**options)
    check_inputs(job, paths, outdir, opts)  # before any cluster starts
    console = Console(stderr=True)
    show = console.is_terminal and not as_json
    bar = Progress(TextColumn(f"{job}"), BarColumn(), MofNCompleteColumn(),
                   TextColumn("{task.fields[last]}"), console=console, disable=not show)
    with bar:
        task = bar.add_task(job, total=len(paths), last="")

        def advance(entry: dict[str, Any]) -> None:
            bar.update(task, advance=1, last=f"{Path(entry['file']).name}: {entry['status']}")

        ctx = connect(scheduler) if scheduler is not None else local_client(workers)
        with ctx as client:
            summary = run_batch(client, job, paths, outdir, opts, force=force,
                                on_result=advance)
    counts = summary.counts
    if as_json:
        print_json(summary.to_json())
    else:
        for f in summary.files:
            if f["status"] == "failed":  # errors about a file name it already
                named = Path(f["file"]).name in f["error"]
                note(f"failed: {f['error'] if named else f['file'] + ': ' + f['error']}")
        note(f"{job}: {counts['done']} done, {counts['skipped']} skipped (up to date), "
             f"{counts['failed']} failed in {summary.seconds:.1f} s; summary "
             f"{outdir / f'batch-{job}.json'}")
    if counts["failed"]:
        raise typer.Exit(1)


def _model_command(job: str) -> Any:
    """The command of a job over model files that takes only the backend."""
    def command(paths: PathsArgument, outdir: OutdirOption, backend: BackendOption = None,
                scheduler: SchedulerOption = None, workers: WorkersOption = None,
                force: ForceOption = False, as_json: JsonOption = False) -> None:
        _run(job, paths, outdir, scheduler, workers, force, as_json, backend=backend)
    return command


def register(app: typer.Typer) -> None:
    """Add the ``batch`` group to ``app``."""
    batch = typer.Typer(help="Run a command on many files on a Dask cluster (local by "
                             "default): outputs in OUTDIR, a summary batch-JOB.json.",
                        no_args_is_help=True)
    app.add_typer(batch, name="batch")

    @batch.command("import")
    def import_(paths: PathsArgument, outdir: OutdirOption,
                tolerance: Annotated[str, typer.Option(
                    "--tolerance", "-t", metavar="E|P%",
                    help="Maximum fit error (as for fesinc import).")] = "0.5%",
                on_samples: Annotated[bool, typer.Option(
                    "--on-samples", help="Keep every control point on a recorded sample.")
                ] = False,
                fps: Annotated[int | None, typer.Option(
                    "--fps", metavar="N", show_default=False,
                    help="Frame rate of the CSV takes' timecodes; default: inferred per "
                         "take (as for fesinc import).")] = None,
                scheduler: SchedulerOption = None, workers: WorkersOption = None,
                force: ForceOption = False, as_json: JsonOption = False) -> None:
        """Import recordings (FAP, Live Link Face CSV): OUTDIR/STEM.json each."""
        from fesinc.errors import FormatError
        from fesinc.interop import Tolerance

        Tolerance.parse(tolerance)  # a bad tolerance is one error, not one per file
        if fps is not None and fps <= 0:
            raise FormatError(f"must be positive, got {fps}", path="--fps")
        _run("import", paths, outdir, scheduler, workers, force, as_json,
             tolerance=tolerance, on_samples=on_samples, fps=fps)

    for job, doc in (
            ("check", "Check models: OUTDIR/STEM.check.json each (as fesinc check --json)."),
            ("domains", "Domains of every CP: OUTDIR/STEM.domains.json each (as fesinc "
                        "domains --json)."),
            ("solve", "Re-solve models by their strategies: OUTDIR/STEM.json each.")):
        batch.command(job, help=doc)(_model_command(job))

    @batch.command("variants")
    def variants(paths: PathsArgument, outdir: OutdirOption,
                 count: Annotated[int, typer.Option(
                     "--count", "-n", metavar="N", min=1, max=1000,
                     help="Variants per file (as fesinc variants).")] = 4,
                 seed: Annotated[int, typer.Option(
                     "--seed", metavar="S",
                     help="The seed; variant K depends on S and K only.")] = 0,
                 backend: BackendOption = None, scheduler: SchedulerOption = None,
                 workers: WorkersOption = None, force: ForceOption = False,
                 as_json: JsonOption = False) -> None:
        """Make N variants of each model, as fesinc variants does (its order, the random
        value choice seeded per variant, each checked exactly): OUTDIR/STEM.variant-K.json."""
        _run("variants", paths, outdir, scheduler, workers, force, as_json,
             backend=backend, count=count, seed=seed)
