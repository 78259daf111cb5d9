"""``fesinc import`` / ``fesinc export`` through typer's runner: output, files, errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

import fesinc
from fesinc.cli import app
from fesinc.interop.cli import register
from fesinc.interop.fap import read_fap
from fesinc.interop.gltf import read_weights

DATA = Path(__file__).resolve().parent / "data"
BEG = DATA / "fap-xface" / "beg.fap"
TAKE = DATA / "arkit" / "smile-blink.csv"
runner = CliRunner()


def _ok(*args: str) -> str:
    result = runner.invoke(app, list(args))
    assert result.exit_code == 0, result.stdout + result.stderr
    return result.stdout


def _error(*args: str) -> str:
    """Exit 2, one ``error:`` line on stderr, no traceback."""
    result = runner.invoke(app, list(args))
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    return lines[0]


def test_import_fap_writes_a_model_and_prints_the_report(tmp_path: Path) -> None:
    out = tmp_path / "beg.json"
    text = _ok("import", str(BEG), "--tolerance", "2", "-o", str(out))
    assert "open_jaw" in text and "close_t_l_eyelid" in text and "wrote" in text
    assert "0-28, 35-106" in text  # the blink's frames without data
    model = fesinc.load(out)
    assert fesinc.check(model, "interval").satisfied
    assert model.parameter["open_jaw"].fap == 3


def test_import_json_report(tmp_path: Path) -> None:
    out = tmp_path / "take.json"
    report = json.loads(_ok("import", str(TAKE), "-t", "0.01", "-o", str(out), "--json"))
    assert report["output"] == str(out) and report["fps"] == 60 and report["frames"] == 180
    assert report["tolerance"] == "0.01"
    rows = {r["parameter"]: r for r in report["parameters"]}
    assert rows["eyeBlinkLeft"]["cps"] < 20 and rows["eyeBlinkLeft"]["samples"] == 180
    assert all(r["max_error"] <= 0.01 for r in rows.values())
    assert report["cps"] == sum(r["cps"] for r in rows.values()) == len(
        fesinc.load(out).control_points)
    assert any("inferred" in n for n in report["notes"])


def test_import_without_output_only_reports(tmp_path: Path) -> None:
    text = _ok("import", str(TAKE), "--fps", "60")
    assert "not written" in text
    out = tmp_path / "new" / "folder" / "take.json"
    _ok("import", str(TAKE), "-o", str(out), "--json")
    assert fesinc.load(out).fps == 60


def test_export_each_format(tmp_path: Path) -> None:
    model = tmp_path / "beg.json"
    _ok("import", str(BEG), "-t", "0", "-o", str(model))
    fap = tmp_path / "beg.fap"
    _ok("export", str(model), "--format", "fap", "-o", str(fap))
    original, again = read_fap(BEG), read_fap(fap)
    assert [t.runs for t in again.tracks] == [t.runs for t in original.tracks]
    csv = tmp_path / "beg.csv"
    _ok("export", str(model), "-o", str(csv), "--fps", "50")
    lines = csv.read_text().splitlines()
    assert lines[0].startswith("frame,time,open_jaw,") and len(lines) == 1 + 213  # 0..4.24 s
    glb = tmp_path / "beg.glb"
    summary = json.loads(_ok("export", str(model), "-o", str(glb), "--json"))
    assert summary["format"] == "gltf" and summary["skipped"] == []
    assert "open_jaw" in read_weights(glb)


def test_export_gltf_into_a_user_model(tmp_path: Path) -> None:
    take = tmp_path / "take.json"
    _ok("import", str(TAKE), "-o", str(take))
    face = tmp_path / "face.glb"
    _ok("export", str(take), "-o", str(face))  # the placeholder has every target
    out = tmp_path / "out.gltf"
    result = runner.invoke(app, ["export", str(take), "-o", str(out), "--model", str(face)])
    assert result.exit_code == 0, result.stderr
    assert "wrote" in result.stderr
    assert len(read_weights(out)) == 61


@pytest.mark.parametrize(("args", "what"), [
    (["import", "missing.fap"], "cannot read"),
    (["import", "take.txt"], "cannot tell the format"),
    (["import", "{BEG}", "--fps", "30"], "fps applies to CSV takes only"),
    (["import", "{TAKE}", "--fps", "0"], "--fps: must be positive"),
    (["import", "{BEG}", "-t", "-1"], "tolerance must be >= 0"),
    (["import", "{BEG}", "-t", "abc"], "tolerance"),
    (["import", "{BEG}", "-o", "{BAD}/out.json"], "is a file, not a folder"),
    (["import", "{BAD}"], "bad.fap: line 3: too few values"),
    (["export", "{MODEL}", "-o", "x.bin"], "cannot tell the format"),
    (["export", "{MODEL}", "-o", "x.csv", "--format", "bvh"], "unknown format 'bvh'"),
    (["export", "{MODEL}", "-o", "x.csv", "--format", "usd"], "a USD file ends in"),
    (["export", "{MODEL}", "-o", "x.usda", "--fps", "30"], "--fps: does not apply to usd"),
    (["export", "{MODEL}", "-o", "x.vrma", "--mapping", "{BAD}"], "not a JSON mapping"),
    (["export", "{MODEL}", "-o", "x.csv", "--pointer"], "--pointer applies to the gltf"),
    (["export", "{MODEL}", "-o", "x.glb", "--mapping", "m.json"], "--mapping applies to"),
    (["export", "{MODEL}", "-o", "x.vrma", "--mapping", "nothere.json"], "cannot read"),
    (["import", "{BEG}", "--format", "bvh"], "unknown format 'bvh'"),
    (["export", "{MODEL}", "-o", "x.csv", "--model", "f.glb"], "--model applies to the gltf"),
    (["export", "{MODEL}", "-o", "x.glb", "--fps", "30"], "--fps: does not apply to gltf"),
    (["export", "{MODEL}", "-o", "x.csv", "--fps", "-3"], "--fps: must be positive"),
    (["export", "{MODEL}", "-o", "x.fap"], "no parameter maps to a FAP"),
    (["export", "{MODEL}", "-o", "x.glb", "--model", "{BAD}"], "not a glTF"),
])
def test_errors_are_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str],
                             what: str) -> None:
    monkeypatch.chdir(tmp_path)
    bad = tmp_path / "bad.fap"
    bad.write_text("2.1 x 25 1\n" + " ".join(["1"] * 2 + ["0"] * 66) + "\n0 5\n")
    model = tmp_path / "m.json"
    model.write_text(json.dumps({"fesinc": 1, "duration": 1, "control_points": [],
                                 "parameters": [{"name": "s", "range": [0, 1], "neutral": 0}]}))
    names = {"{BEG}": str(BEG), "{TAKE}": str(TAKE), "{BAD}": str(bad), "{MODEL}": str(model)}
    for key, value in names.items():
        args = [a.replace(key, value) for a in args]
    line = _error(*args)
    assert what in line
    # nothing half-written, no temporary file left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.fap", "m.json"]


@pytest.mark.parametrize("name", ["x.usda", "x.usdc", "x.vrma", "x.glb"])
def test_a_folder_that_takes_no_file_is_one_line(tmp_path: Path, name: str) -> None:
    if not Path("/proc/self").is_dir():
        pytest.skip("needs /proc (a folder no one may create files in)")
    model = tmp_path / "m.json"
    model.write_text(json.dumps({"fesinc": 1, "duration": 1, "control_points": [],
                                 "parameters": [{"name": "s", "range": [0, 1], "neutral": 0}]}))
    line = _error("export", str(model), "-o", f"/proc/{name}")
    assert line.startswith(f"error: /proc/{name}: cannot write: ") and "pxr" not in line


def test_register_on_a_plain_typer_app(tmp_path: Path) -> None:
    plain = typer.Typer()
    register(plain)
    result = runner.invoke(plain, ["import", str(BEG), "--json"])
    assert result.exit_code == 0 and json.loads(result.stdout)["frames"] == 107
