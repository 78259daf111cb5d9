"""``fesinc import`` and ``fesinc export``: recordings in, FAP / glTF / CSV out.

:func:`register` adds both commands to the ``fesinc`` app (``fesinc/cli.py`` calls it);
errors follow the shared rules of :mod:`fesinc.cli_support` (one ``error:`` line,
exit 2).
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path
from typing import Annotated, Any

import typer

from fesinc.cli_support import (
    JsonOption,
    load_model,
    note,
    output_path,
    parse_number,
    print_json,
    progress,
    set_current_file,
    write_output,
)
from fesinc.errors import FormatError
from fesinc.interop import FORMATS as IMPORT_FORMATS

EXPORT_FORMATS = ("fap", "gltf", "csv", "usd", "vrma")
DEFAULT_TOLERANCE = "0.5%"


def _checked(given: str, choices: tuple[str, ...]) -> str:
    if given not in choices:
        raise FormatError(f"unknown format {given!r} (choose {', '.join(choices)})",
                          path="--format")
    return given


def _export_format(out: Path, given: str | None) -> str:
    if given is not None:
        return _checked(given, EXPORT_FORMATS)
    suffix = out.suffix.lower()
    found = {".fap": "fap", ".csv": "csv", ".gltf": "gltf", ".glb": "gltf", ".usda": "usd",
             ".usdc": "usd", ".usd": "usd", ".vrma": "vrma"}.get(suffix)
    if found is None:
        raise FormatError("cannot tell the format from the output name (.fap, .csv, .gltf, "
                          ".glb, .usda, .usdc, .usd, .vrma); give --format "
                          "fap|gltf|csv|usd|vrma", path="-o")
    return found


def _positive(text: str | None, option: str) -> Fraction | None:
    if text is None:
        return None
    value = parse_number(text, option)
    if value <= 0:
        raise FormatError(f"must be positive, got {text}", path=option)
    return value


def _print_import(report: Any, out: Path | None) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from fesinc.model.numbers import fraction_text

    def num(x: Fraction) -> str:
        return str(x.numerator) if x.denominator == 1 else f"{float(x):.4g}"

    faps = any(p.fap is not None for p in report.parameters)
    gaps = any(p.gaps for p in report.parameters)
    table = Table(title=escape(f"{report.source}: {report.frames} frames at "
                               f"{fraction_text(report.fps)} fps, tolerance {report.tolerance}"))
    table.add_column("parameter", no_wrap=True)
    if faps:
        table.add_column("FAP", justify="right")
    for col in ("samples", "CPs", "tolerance", "max error"):
        table.add_column(col, justify="right")
    if gaps:
        table.add_column("no data (frames)")
    for p in report.parameters:
        row = [escape(p.name)]
        if faps:
            row.append("" if p.fap is None else str(p.fap))
        row += [str(p.samples), str(p.cps), num(p.tolerance), num(p.max_error)]
        if gaps:
            row.append(", ".join(f"{a}-{b}" if a != b else str(a) for a, b in p.gaps))
        table.add_row(*row)
    console = Console()
    if not console.is_terminal:  # a file or a pipe: no terminal to fit, keep rows whole
        console = Console(width=140)
    console.print(table)
    ratio = report.cps / report.samples if report.samples else 0.0
    console.print(f"{len(report.parameters)} parameters, {report.samples} samples -> "
                  f"{report.cps} control points ({ratio:.1%}); every parameter within its "
                  "tolerance")
    for line in report.notes:
        console.print(f"note: {escape(line)}")
    console.print(f"wrote {escape(str(out))}" if out is not None
                  else "no -o given: the model was not written")


def _import_rhubarb(file: Path, out: Path | None, blocks: Path | None, as_json: bool) -> None:
    """``fesinc import TRACK --format rhubarb``: one viseme instance per mouth cue."""
    from fesinc.api import check
    from fesinc.interop.rhubarb import rhubarb_model
    from fesinc.io import dumps

    output_path(out)
    set_current_file(file)
    model = rhubarb_model(file, blocks)
    report = check(model)
    if not (report.consistent and report.satisfied):
        raise FormatError("the viseme blocks give an animation that breaks its constraints "
                          "(check the --blocks folder with 'fesinc check')", file=str(file))
    if out is not None:
        write_output(out, dumps(model))
    shapes: dict[str, int] = {}
    for inst in model.instances:
        shape = inst.name.rstrip("0123456789")
        shapes[shape] = shapes.get(shape, 0) + 1
    if as_json:
        print_json({"format": "rhubarb", "cues": len(model.instances), "shapes": shapes,
                    "duration": float(model.duration), "control_points":
                    len(model.control_points), "output": None if out is None else str(out)})
        return
    from rich.console import Console
    from rich.markup import escape

    console = Console()
    mix = ", ".join(f"{k} {n}" for k, n in sorted(shapes.items()))
    console.print(escape(f"{file}: {len(model.instances)} mouth cues ({mix}) over "
                         f"{float(model.duration):g} s as viseme instances: "
                         f"{len(model.control_points)} control points, "
                         f"{len(model.constraints)} constraints"), soft_wrap=True)
    console.print(escape(f"wrote {out}") if out is not None
                  else "no -o given: the model was not written", soft_wrap=True)


def register(app: typer.Typer) -> None:
    """Add ``import`` and ``export`` to ``app``."""

    @app.command("import")
    def import_(
        file: Annotated[Path, typer.Argument(help="A .fap file or a Live Link Face .csv.",
                                             metavar="FILE", show_default=False)],
        out: Annotated[Path | None, typer.Option(
            "-o", "--out", metavar="OUT.json", show_default=False,
            help="The fesinc model to write (atomically); without it, only the report.")] = None,
        tolerance: Annotated[str, typer.Option(
            "--tolerance", "-t", metavar="E|P%",
            help="Maximum fit error: E in each parameter's units, or P% of each "
                 "parameter's range.")] = DEFAULT_TOLERANCE,
        fmt: Annotated[str | None, typer.Option(
            "--format", "-f", metavar="fap|arkit|rhubarb", show_default=False,
            help="Input format; default: from the suffix (.fap, .csv; .tsv: rhubarb). "
                 "rhubarb: a Rhubarb Lip Sync track (TSV or JSON) as viseme blocks.")] = None,
        fps: Annotated[int | None, typer.Option(
            "--fps", metavar="N", show_default=False,
            help="Frame rate of a CSV take's timecodes; default: inferred (60 if unsure).")
        ] = None,
        on_samples: Annotated[bool, typer.Option(
            "--on-samples",
            help="Keep every control point on a recorded sample (default: on the frame "
                 "grid with free values, which needs fewer).")] = False,
        blocks: Annotated[Path | None, typer.Option(
            "--blocks", metavar="DIR", show_default=False,
            help="rhubarb: your viseme blocks A.json … H.json, X.json (default: fesinc's).")
        ] = None,
        as_json: JsonOption = False,
    ) -> None:
        """Import a recording as a fesinc model: an optimal piecewise-linear fit per channel.

        Each channel gets the fewest control points (on the frame grid, values free
        within the tolerance; --on-samples: on recorded samples) whose curve stays within
        the tolerance of every sample; the report gives CPs and the error reached.
        """
        from fesinc.interop import Tolerance
        from fesinc.io import dumps

        if fmt == "rhubarb" or (fmt is None and file.suffix.lower() == ".tsv"):
            _import_rhubarb(file, out, blocks, as_json)
            return
        if blocks is not None:
            raise FormatError("--blocks applies to the rhubarb format only", path="--blocks")
        if fmt is not None:
            _checked(fmt, (*IMPORT_FORMATS, "rhubarb"))
        tol = Tolerance.parse(tolerance)
        output_path(out)
        set_current_file(file)
        if fps is not None and fps <= 0:
            raise FormatError(f"must be positive, got {fps}", path="--fps")
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

        from fesinc.interop import read_recording, to_model

        with progress(f"reading {file}", quiet=as_json):
            recording = read_recording(file, fmt, fps)
        console = Console(stderr=True)
        with Progress(TextColumn(f"fitting {file.name}"), BarColumn(), MofNCompleteColumn(),
                      TextColumn("channels"), console=console,
                      disable=as_json or not console.is_terminal) as bar:
            task = bar.add_task("fit", total=len(recording.tracks))
            model, report = to_model(recording, tol, on_samples,
                                     progress=lambda done, _: bar.update(task, completed=done))
        if out is not None:
            write_output(out, dumps(model))
        if as_json:
            print_json({**report.to_json(), "output": None if out is None else str(out)})
        else:
            _print_import(report, out)

    @app.command("export")
    def export(
        file: Annotated[Path, typer.Argument(help="The animation file (JSON).",
                                             metavar="FILE", show_default=False)],
        out: Annotated[Path, typer.Option(
            "-o", "--out", metavar="OUT", show_default=False,
            help="The file to write (atomically).")],
        fmt: Annotated[str | None, typer.Option(
            "--format", "-f", metavar="fap|gltf|csv|usd|vrma", show_default=False,
            help="Output format; default: from OUT's suffix (.fap, .gltf/.glb, .csv, "
                 ".usda/.usdc/.usd, .vrma).")] = None,
        fps: Annotated[str | None, typer.Option(
            "--fps", metavar="N", show_default=False,
            help="Frames per second for fap/csv; default: the animation's.")] = None,
        base: Annotated[Path | None, typer.Option(
            "--model", metavar="FACE.glb", show_default=False,
            help="gltf: animate this glTF/GLB's morph targets whose names match the "
                 "parameters; default: a placeholder mesh.")] = None,
        pointer: Annotated[bool, typer.Option(
            "--pointer",
            help="gltf: one KHR_animation_pointer channel per morph weight, keyed only at "
                 "its control points (default: one weights channel per node).")] = False,
        mapping: Annotated[Path | None, typer.Option(
            "--mapping", metavar="MAP.json", show_default=False,
            help='vrma: {"parameter": "expression" or null} overriding the default map '
                 "(presets by name, ARKit names to their presets, others custom).")] = None,
        as_json: JsonOption = False,
    ) -> None:
        """Export an animation: MPEG-4 FAP, glTF 2.0 morph-target animation, CSV, USD
        (UsdSkel blend-shape weights) or VRM 1.0 animation (expression tracks)."""
        kind = _export_format(out, fmt)
        rate = _positive(fps, "--fps")
        if base is not None and kind != "gltf":
            raise FormatError("--model applies to the gltf format only", path="--model")
        if pointer and kind != "gltf":
            raise FormatError("--pointer applies to the gltf format only", path="--pointer")
        if mapping is not None and kind != "vrma":
            raise FormatError("--mapping applies to the vrma format only", path="--mapping")
        if rate is not None and kind in ("gltf", "usd", "vrma"):
            raise FormatError(f"does not apply to {kind} (its keyframes are the CP times)",
                              path="--fps")
        output_path(out)
        model = load_model(file)
        summary: dict[str, Any] = {"output": str(out), "format": kind}
        with progress(f"exporting {out}", quiet=as_json):
            if kind == "csv":
                from fesinc.interop.export_csv import csv_text

                text = csv_text(model, rate)
                write_output(out, text)
                summary["frames"] = text.count("\n") - 1
                summary["parameters"] = [p.name for p in model.parameters]
            elif kind == "fap":
                from fesinc.interop.fap import fap_parameters, fap_text

                text = fap_text(model, rate)
                write_output(out, text)
                mapped = {name for _, name in fap_parameters(model)}
                summary["frames"] = (text.count("\n") - 1) // 2
                summary["parameters"] = [p.name for p in model.parameters if p.name in mapped]
                summary["skipped"] = [p.name for p in model.parameters if p.name not in mapped]
            elif kind == "vrma":
                from fesinc.interop.vrma import write_vrma

                chosen = write_vrma(model, out, mapping)
                summary["keyframes"] = sum(len(model.cps_by_parameter.get(p, ()))
                                           for p in chosen)
                summary["expressions"] = {p: name for p, (_, name) in chosen.items()}
                summary["skipped"] = [p.name for p in model.parameters if p.name not in chosen]
            elif kind == "usd":
                from fesinc.interop.usd import write_usd

                summary["keyframes"] = write_usd(model, out)
                summary["parameters"] = [p.name for p in model.parameters]
            else:
                from fesinc.interop.gltf import gltf_bytes

                data, rep = gltf_bytes(model, base=base, binary=out.suffix.lower() == ".glb",
                                       pointer=pointer)
                write_output(out, data)
                summary["keyframes"] = rep.keyframes
                summary["meshes"] = {name: list(targets) for name, targets in rep.meshes}
                summary["skipped"] = list(rep.unmatched)
        if as_json:
            print_json(summary)
            return
        what = (f"{summary['frames']} frames" if "frames" in summary
                else f"{summary['keyframes']} keyframes")
        note(f"wrote {out} ({kind}, {what})")
        if summary.get("skipped"):
            reason = {"fap": "no FAP number", "vrma": "mapped to no expression"}.get(
                kind, "no matching morph target")
            note(f"not exported ({reason}): {', '.join(summary['skipped'])}")
