"""The ``fesinc`` command: every command, every exit code, the JSON shapes, bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

import fesinc
from fesinc import backends
from fesinc.cli import app
from tests.conftest import EXAMPLES, ROOT

runner = CliRunner()

TINY: dict[str, Any] = {
    "fesinc": 1, "name": "tiny", "duration": 2, "fps": 25,
    "parameters": [{"name": "jaw", "range": [0, 1], "neutral": 0},
                   {"name": "brow", "range": [-1, 1], "neutral": 0}],
    "control_points": [{"id": "a", "parameter": "jaw", "t": 0.5, "v": 0},
                       {"id": "b", "parameter": "jaw", "t": 1, "v": 0.5},
                       {"id": "c", "parameter": "brow", "t": 0.5, "v": 0.2}],
    "constraints": [{"id": "open", "type": "duration", "from": "a", "to": "b", "in": [0.25, 1]},
                    {"id": "lift", "type": "value_change", "from": "a", "to": "b",
                     "in": [0.2, 0.8]}],
    "frozen": ["c"],
}


def tiny(**changes: Any) -> dict[str, Any]:
    doc = json.loads(json.dumps(TINY))
    doc.update(changes)
    return doc


def violated_doc() -> dict[str, Any]:
    """Consistent constraints, but b is 1.4 s after a (``open`` allows at most 1 s)."""
    doc = tiny()
    doc["control_points"][1]["t"] = 1.9
    return doc


def inconsistent_doc() -> dict[str, Any]:
    doc = tiny()
    doc["constraints"].append(
        {"id": "short", "type": "duration", "from": "a", "to": "b", "in": [0, 0.1]})
    return doc


def write(tmp_path: Path, doc: dict[str, Any] | str, name: str = "model.json") -> Path:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
    return path


def run(*args: str | Path, env: dict[str, str] | None = None) -> Any:
    return runner.invoke(app, [str(a) for a in args], env=env)


def needs(*names: str) -> None:
    for name in names:
        if name not in backends.names() or not backends.registration(name).availability().ok:
            pytest.skip(f"backend {name} is not available")


def assert_one_error(result: Any, *mentions: str) -> str:
    """Exit 2, exactly one ``error:`` line on stderr and no traceback anywhere."""
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: "), lines
    assert "Traceback" not in result.stderr + result.stdout
    for m in mentions:
        assert m in lines[0], (m, lines[0])
    return lines[0]


# --- version, schema, backends -----------------------------------------------------------------

def test_version() -> None:
    result = run("--version")
    assert result.exit_code == 0
    assert result.stdout.strip() == f"fesinc {fesinc.__version__}"


def test_schema_is_the_library_schema_and_accepts_the_examples() -> None:
    import jsonschema

    result = run("schema")
    assert result.exit_code == 0
    printed = json.loads(result.stdout)
    assert printed == fesinc.schema()
    for example in ("smile.json", "scene.json"):
        jsonschema.validate(json.loads((EXAMPLES / example).read_text()), printed)


def test_backends_json_lists_the_registry() -> None:
    result = run("backends", "--json")
    assert result.exit_code == 0
    rows = json.loads(result.stdout)
    assert [r["name"] for r in rows] == backends.names()
    for r in rows:
        reg = backends.registration(r["name"])
        assert r["kind"] == reg.capabilities.domain_kind.value
        assert r["available"] is reg.availability().ok
        assert (r["reason"] is None) is r["available"]
    assert sum(r["default"] for r in rows) == (1 if rows else 0)


def test_backends_table_names_every_backend() -> None:
    result = run("backends")
    assert result.exit_code == 0
    for name in backends.names():
        assert name in result.stdout


def test_no_command_prints_help_and_exits_2() -> None:
    result = run()
    assert result.exit_code == 2
    assert "check" in result.stdout + result.stderr


def test_usage_errors_are_one_line() -> None:
    assert_one_error(run("check", "--no-such-option", "x.json"), "--no-such-option")
    assert_one_error(run("check"), "FILE")
    assert_one_error(run("no-such-command"), "no-such-command")


# --- check -------------------------------------------------------------------------------------

def test_check_satisfied_exits_0_with_the_json_shape(tmp_path: Path) -> None:
    result = run("check", write(tmp_path, tiny()), "--json")
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout) == {"consistent": True, "satisfied": True,
                                         "violated": [], "conflict": []}


def test_check_examples_exit_0() -> None:
    for example in ("smile.json", "scene.json"):
        result = run("check", EXAMPLES / example)
        assert result.exit_code == 0, result.stdout + result.stderr
        assert "satisfies all" in result.stdout


def test_check_violated_exits_1_and_says_by_how_much(tmp_path: Path) -> None:
    path = write(tmp_path, violated_doc())
    result = run("check", path, "--json")
    assert result.exit_code == 1
    assert json.loads(result.stdout) == {"consistent": True, "satisfied": False,
                                         "violated": ["open"], "conflict": []}
    text = run("check", path)
    assert text.exit_code == 1
    assert "open (duration)" in text.stdout
    assert "a → b lasts between 0.25 and 1 s" in text.stdout  # Constraint.describe()
    assert "off by 0.4 s" in text.stdout
    assert "consistent" in text.stdout


def test_check_inconsistent_exits_1_and_names_the_conflict(tmp_path: Path) -> None:
    path = write(tmp_path, inconsistent_doc())
    result = run("check", path, "--json")
    assert result.exit_code == 1
    doc = json.loads(result.stdout)
    assert set(doc) == {"consistent", "satisfied", "violated", "conflict"}
    assert doc["consistent"] is False and doc["satisfied"] is False
    assert doc["violated"] == ["short"]
    caps = backends.get().capabilities
    if caps.explains:
        assert {"open", "short"} <= set(doc["conflict"])
    if caps.irreducible:
        assert set(doc["conflict"]) == {"open", "short"}
    text = run("check", path)
    assert text.exit_code == 1
    assert "inconsistent" in text.stdout
    if caps.explains:
        assert "short (duration): a → b lasts between 0 and 0.1 s" in text.stdout


def test_check_report_says_when_the_backend_cannot_tell(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import fesinc.api
    from fesinc.api import CheckReport
    from fesinc.backends.base import Status

    path = write(tmp_path, violated_doc())
    model = fesinc.load(path)
    violated = tuple(fesinc.evaluate(model.system, model.assignment()))
    undecided = CheckReport(False, False, violated, (), "outerone", None, Status.UNKNOWN)
    monkeypatch.setattr(fesinc.api, "check", lambda *a, **k: undecided)
    result = run("check", path)
    assert result.exit_code == 1
    assert "backend outerone could neither prove the constraints consistent nor find a " \
           "conflict" in result.stdout
    assert "inconsistent" not in result.stdout


def test_check_report_describes_implicit_rows(tmp_path: Path) -> None:
    doc = tiny()
    doc["control_points"][1]["t"] = 0.52  # 0.02 s after a: closer than min_gap = 1/25
    doc["constraints"] = []
    result = run("check", write(tmp_path, doc))
    assert result.exit_code == 1
    assert "order:a<b: a comes at least 0.04 s before b" in result.stdout
    assert "off by 0.02 s" in result.stdout


# --- domains -----------------------------------------------------------------------------------

def test_domains_json_shape_and_values(tmp_path: Path) -> None:
    result = run("domains", write(tmp_path, tiny()), "--json")
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    assert set(doc) == {"backend", "kind", "domains"}
    assert doc["backend"] == backends.resolve_name()[0]
    assert doc["kind"] in ("exact", "outer", "lattice")
    assert set(doc["domains"]) == {"a", "b", "c"}
    for dom in doc["domains"].values():
        assert set(dom) == {"t", "v"}
        for lo, hi in dom.values():
            assert isinstance(lo, int | float) and isinstance(hi, int | float)
            assert lo <= hi
    # the current (satisfying) animation lies inside every domain; freezes are points
    for cp in TINY["control_points"]:
        for k in ("t", "v"):
            lo, hi = doc["domains"][cp["id"]][k]
            assert lo <= cp[k] <= hi
    assert doc["domains"]["c"] == {"t": [0.5, 0.5], "v": [0.2, 0.2]}
    if doc["kind"] == "exact":  # worked out by hand (difference rows: tight bounds)
        assert doc["domains"]["a"] == {"t": [0, 1.75], "v": [0, 0.8]}
        assert doc["domains"]["b"] == {"t": [0.25, 2], "v": [0.2, 1]}


def test_domains_json_of_the_scene_covers_every_cp() -> None:
    model = fesinc.load(EXAMPLES / "scene.json")
    result = run("domains", EXAMPLES / "scene.json", "--json")
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    assert list(doc["domains"]) == [c.id for c in model.control_points]
    for name in model.frozen_variables:
        cp, coord = name.split(".")
        lo, hi = doc["domains"][cp][coord]
        assert lo == hi == float(getattr(model.cp[cp], coord))


def test_domains_inconsistent_exits_1_with_the_check_json(tmp_path: Path) -> None:
    result = run("domains", write(tmp_path, inconsistent_doc()), "--json")
    assert result.exit_code == 1
    doc = json.loads(result.stdout)
    assert set(doc) == {"consistent", "satisfied", "violated", "conflict"}
    assert doc["consistent"] is False
    assert doc["violated"] == ["short"]


def test_domains_table_per_parameter(tmp_path: Path) -> None:
    result = run("domains", write(tmp_path, tiny()))
    assert result.exit_code == 0, result.stderr
    for word in ("jaw", "brow", "t domain", "v domain", "[0.5, 0.5]", "[0.2, 0.2]"):
        assert word in result.stdout
    row_c = next(line for line in result.stdout.splitlines() if "│ c " in line)
    assert "t v" in row_c  # c is frozen: both coordinates marked


def test_domains_json_numbers_exact_decimals_and_null() -> None:
    from fesinc.backends.base import DomainKind, Domains, Status
    from fesinc.cli import domains_json
    from fesinc.cli_support import json_text

    model = fesinc.loads(json.dumps(tiny()))
    b: dict[str, tuple[Fraction | None, Fraction | None]] = {
        v: (Fraction(1, 10), Fraction(1, 3)) for v in model.variables}
    b["a.t"] = (None, Fraction(7, 4))
    doc = json.loads(json_text(domains_json(model, Domains(Status.FEASIBLE, "x",
                                                           DomainKind.OUTER, b))))
    assert doc["domains"]["a"]["t"] == [None, 1.75]
    assert doc["domains"]["b"]["v"] == [0.1, 1 / 3]
    assert doc["kind"] == "outer"
    assert '"t": [null, 1.75]' in json_text(domains_json(
        model, Domains(Status.FEASIBLE, "x", DomainKind.OUTER, b)))


# --- backend precedence ------------------------------------------------------------------------

def test_backend_precedence_option_env_config(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    needs("interval", "lp")
    path = write(tmp_path, tiny())
    monkeypatch.chdir(tmp_path)

    def used(*extra: str, env: dict[str, str] | None = None) -> str:
        result = run("domains", path, "--json", *extra, env=env)
        assert result.exit_code == 0, result.stderr
        backend: str = json.loads(result.stdout)["backend"]
        return backend

    (tmp_path / "fesinc.toml").write_text('backend = "interval"\n')
    assert used() == "interval"  # config file
    assert used(env={"FESINC_BACKEND": "lp"}) == "lp"  # env beats config
    assert used("--backend", "interval", env={"FESINC_BACKEND": "lp"}) == "interval"
    (tmp_path / "fesinc.toml").write_text('backend = "lp"\n')
    assert used("-b", "interval") == "interval"  # option beats config


# --- bad input ---------------------------------------------------------------------------------

def _bad_files(tmp_path: Path) -> dict[str, Path]:
    smile = (EXAMPLES / "smile.json").read_text()
    unknown_cp = tiny()
    unknown_cp["constraints"][0]["to"] = "zz"
    reversed_interval = tiny()
    reversed_interval["constraints"][0]["in"] = [1, 0.25]
    nan = json.dumps(tiny()).replace('"v": 0.5', '"v": NaN')
    assert "NaN" in nan
    return {
        "malformed JSON": write(tmp_path, "{ this is not json", "malformed.json"),
        "truncated file": write(tmp_path, smile[: len(smile) // 2], "truncated.json"),
        "unknown CP id": write(tmp_path, unknown_cp, "unknown_cp.json"),
        "NaN": write(tmp_path, nan, "nan.json"),
        "lo > hi": write(tmp_path, reversed_interval, "reversed.json"),
        "missing file": tmp_path / "missing.json",
        "not an object": write(tmp_path, "[1, 2, 3]", "array.json"),
        "a folder": tmp_path,
        **{case: write(tmp_path, smile.replace('"t": 0.9', f'"t": {number}', 1),
                       f"number{k}.json")
           for k, (case, (number, _)) in enumerate(NUMBERS.items())},
        "lone surrogate": write(tmp_path, smile.replace('"generic smile"', '"\\ud800 smile"'),
                                "surrogate.json"),
        **{case: write(tmp_path, smile.replace('"fesinc": 1,',
                                               f'"fesinc": 1, "audio": {value},', 1),
                       f"audio{k}.json")
           for k, (case, (value, _)) in enumerate(AUDIO.items())},
    }


NINES = "999999999999… (5000 characters)"
# The numbers of the adversarial run (issue 16): each once took seconds to minutes, or
# ended in an internal error; now each is refused at load, with its field, at once.
NUMBERS = {
    "exponent literal": ("1e99999999", "1e99999999 is too large"),
    "exponent string": ('"1e99999999"', "1e99999999 is too large"),
    "tiny string": ('"1e-30000"', "1e-30000 is too small"),
    "tinier string": ('"1e-300000"', "1e-300000 is too small"),
    "1e5000": ("1e5000", "1e5000 is too large"),
    "5000-digit string": ('"' + "9" * 5000 + '"', f"{NINES} has 5000 significant digits"),
    "5000-digit literal": ("9" * 5000, f"{NINES} has 5000 significant digits"),
}
# bad values of the optional audio field: each refused at load, naming $.audio
AUDIO = {
    "audio not a string": ("3", "$.audio: expected a string"),
    "audio empty": ('""', "$.audio: audio must name a sound file, got an empty path"),
    "audio lone surrogate": ('"take\\ud800.wav"', "$.audio: text that cannot be written as UTF-8"),
    "audio absurdly long": ('"' + "a" * 5000 + '"', "$.audio: audio is 5000 characters long"),
}
BAD = ("malformed JSON", "truncated file", "unknown CP id", "NaN", "lo > hi", "missing file",
       "not an object", "a folder", *NUMBERS, "lone surrogate", *AUDIO)
COMMANDS = ("check", "domains", "solve", "plot", "insert")


def _command_args(command: str, path: Path, tmp_path: Path) -> list[str | Path]:
    if command == "plot":
        return [command, path, "-o", tmp_path / "out.png"]
    if command == "solve":
        return [command, path, "-o", tmp_path / "out.json"]
    if command == "insert":
        return [command, path, "blink", "--at", "0.2", "-o", tmp_path / "out.json"]
    return [command, path]


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("case", BAD)
def test_bad_input_exits_2_with_one_error_line(case: str, command: str, tmp_path: Path) -> None:
    path = _bad_files(tmp_path)[case]
    started = time.perf_counter()
    line = assert_one_error(run(*_command_args(command, path, tmp_path)), str(path))
    assert time.perf_counter() - started < 2.0, "a bad input must be answered within 2 s"
    expected = {"unknown CP id": "zz", "NaN": "NaN", "lo > hi": "empty interval",
                "missing file": "cannot read", "malformed JSON": "malformed JSON",
                **{k: f"$.control_points[2].t: {m}" for k, (_, m) in NUMBERS.items()},
                "lone surrogate": "$.name: text that cannot be written as UTF-8",
                **{k: m for k, (_, m) in AUDIO.items()}}
    if case in expected:
        assert expected[case] in line
    assert not (tmp_path / "out.json").exists() and not (tmp_path / "out.png").exists()


@pytest.mark.parametrize("command", COMMANDS)
def test_unknown_backend_exits_2_listing_the_registered(command: str, tmp_path: Path) -> None:
    path = write(tmp_path, tiny())
    line = assert_one_error(run(*_command_args(command, path, tmp_path), "--backend", "nosuch"),
                            "nosuch", str(path))
    for name in backends.names():
        assert name in line


def test_a_bad_backend_from_the_environment_or_config_says_so(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write(tmp_path, tiny())
    monkeypatch.chdir(tmp_path)
    assert_one_error(run("check", path, env={"FESINC_BACKEND": "nosuch"}), "'nosuch'",
                     "(set by FESINC_BACKEND)")
    (tmp_path / "fesinc.toml").write_text('backend = "fromfile"\n')
    assert_one_error(run("check", path), "'fromfile'", "fesinc.toml")
    (tmp_path / "fesinc.toml").write_text('backend = [\n')
    assert_one_error(run("check", path), "fesinc.toml", "malformed TOML")


@pytest.mark.parametrize("command", ["solve", "plot", "insert"])
def test_unwritable_out_exits_2(command: str, tmp_path: Path) -> None:
    path = write(tmp_path, violated_doc())
    blocker = write(tmp_path, "x", "a_file")
    suffix = ".png" if command == "plot" else ".json"
    extra = ["blink", "--at", "0.2"] if command == "insert" else []
    for out in (blocker / f"out{suffix}", blocker / "sub" / f"dir{suffix}", tmp_path):
        assert_one_error(run(command, path, *extra, "-o", out), str(out))


@pytest.mark.parametrize("command", ["solve", "plot"])
def test_out_folder_is_created_only_on_success(command: str, tmp_path: Path) -> None:
    suffix = ".png" if command == "plot" else ".json"
    out = tmp_path / "new" / "folder" / f"out{suffix}"
    failed = run(command, write(tmp_path, "{", "bad.json"), "-o", out)
    assert failed.exit_code == 2
    assert not (tmp_path / "new").exists()
    result = run(command, write(tmp_path, violated_doc()), "-o", out)
    assert result.exit_code == 0, result.stderr
    assert out.is_file()


def test_unsupported_model_names_the_backend_and_the_file(tmp_path: Path) -> None:
    from fesinc.backends.base import refusal, requirements

    model = fesinc.load(EXAMPLES / "smile.json")
    refusing = [r.name for r in backends.registrations() if r.availability().ok
                and refusal(r.capabilities, requirements(model.system)) is not None]
    if not refusing:
        pytest.skip("every available backend takes the smile")
    assert_one_error(run("domains", EXAMPLES / "smile.json", "--backend", refusing[0]),
                     refusing[0], "smile.json")


def test_internal_error_is_one_line_and_debug_shows_the_traceback(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import fesinc.api

    def boom(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("boom")

    monkeypatch.setattr(fesinc.api, "check", boom)
    path = write(tmp_path, tiny())
    assert_one_error(run("check", path), "internal error: RuntimeError: boom", "--debug")
    result = run("--debug", "check", path)
    assert result.exit_code == 2
    assert "Traceback" in result.stderr
    assert result.stderr.splitlines()[-1].startswith("error: ")


# --- solve -------------------------------------------------------------------------------------

def test_solve_writes_a_model_that_passes_check(tmp_path: Path) -> None:
    source = write(tmp_path, violated_doc())
    out = tmp_path / "solved.json"
    result = run("solve", source, "-o", out)
    assert result.exit_code == 0, result.stderr
    assert result.stdout == ""
    assert f"wrote {out}" in result.stderr
    before, after = fesinc.load(source), fesinc.load(out)
    assert after.constraints == before.constraints
    assert after.frozen == before.frozen
    assert after.strategy == before.strategy
    assert after.parameters == before.parameters
    assert [c.id for c in after.control_points] == [c.id for c in before.control_points]
    assert not fesinc.evaluate(after.system, after.assignment())
    assert run("check", out).exit_code == 0


def test_outputs_in_another_folder_keep_naming_the_same_sound_file(tmp_path: Path) -> None:
    (tmp_path / "out").mkdir()
    source = write(tmp_path, {**violated_doc(), "audio": "sound/take.wav"})
    solved = tmp_path / "out" / "solved.json"
    assert run("solve", source, "-o", solved).exit_code == 0
    assert fesinc.load(solved).audio == "../sound/take.wav"
    assert run("solve", source, "-o", tmp_path / "here.json").exit_code == 0
    assert fesinc.load(tmp_path / "here.json").audio == "sound/take.wav"
    result = run("solve", source)  # stdout: the field as written
    assert result.exit_code == 0 and fesinc.loads(result.stdout).audio == "sound/take.wav"
    smile = json.loads((EXAMPLES / "smile.json").read_text(encoding="utf-8"))
    source = write(tmp_path, {**smile, "audio": "/abs/take.wav"}, "abs.json")
    inserted = tmp_path / "out" / "inserted.json"
    assert run("insert", source, "blink", "--at", "0.2", "-o", inserted).exit_code == 0
    assert fesinc.load(inserted).audio == "/abs/take.wav"
    source = write(tmp_path, {**smile, "audio": "take.wav"}, "rel.json")
    inserted = tmp_path / "out" / "rel-inserted.json"
    assert run("insert", source, "blink", "--at", "0.2", "-o", inserted).exit_code == 0
    assert fesinc.load(inserted).audio == "../take.wav"
    assert run("variants", source, "-n", "2", "-o", tmp_path / "out").exit_code == 0
    for k in (1, 2):
        assert fesinc.load(tmp_path / "out" / f"rel.variant-{k}.json").audio == "../take.wav"


def test_solve_to_stdout_is_the_model_file(tmp_path: Path) -> None:
    result = run("solve", EXAMPLES / "smile.json")
    assert result.exit_code == 0, result.stderr
    solved = fesinc.loads(result.stdout)
    assert not fesinc.evaluate(solved.system, solved.assignment())
    assert solved.constraints == fesinc.load(EXAMPLES / "smile.json").constraints


def test_solve_strategy_options(tmp_path: Path) -> None:
    from fesinc import strategies

    source = write(tmp_path, violated_doc())
    for order in strategies.orders():
        for value in strategies.values():
            result = run("solve", source, "--order", order, "--value", value, "--seed", "3")
            assert result.exit_code == 0, (order, value, result.stderr)
            solved = fesinc.loads(result.stdout)
            assert not fesinc.evaluate(solved.system, solved.assignment())
            assert solved.strategy == fesinc.load(source).strategy  # the file's is kept
    explicit = run("solve", source, "--order", "b.t,a.t")
    assert explicit.exit_code == 0, explicit.stderr


def test_solve_bad_strategy_names_the_option(tmp_path: Path) -> None:
    source = write(tmp_path, violated_doc())
    assert_one_error(run("solve", source, "--order", "sideways"), "--order", "sideways",
                     str(source))
    assert_one_error(run("solve", source, "--value", "loudest"), "--value", "loudest")
    assert_one_error(run("solve", source, "--order", "zz.t,a.t"), "zz.t")


def test_solve_inconsistent_exits_1(tmp_path: Path) -> None:
    result = run("solve", write(tmp_path, inconsistent_doc()))
    assert result.exit_code == 1
    assert result.stdout == ""
    assert result.stderr.startswith("refused: ")
    assert len(result.stderr.splitlines()) == 1


def test_failed_solve_leaves_an_existing_out_byte_for_byte(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "out.json"
    original = b"precious bytes \x00\xff that must survive\n"
    out.write_bytes(original)
    failures = [
        run("solve", write(tmp_path, inconsistent_doc(), "bad1.json"), "-o", out),
        run("solve", write(tmp_path, "{", "bad2.json"), "-o", out),
        run("solve", write(tmp_path, violated_doc(), "ok.json"), "-o", out, "-b", "nosuch"),
        run("solve", tmp_path / "ok.json", "-o", out, "--order", "sideways"),
    ]
    import fesinc.io

    def broken(model: Any) -> str:
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(fesinc.io, "dumps", broken)
    failures.append(run("solve", tmp_path / "ok.json", "-o", out))
    for result in failures:
        assert result.exit_code in (1, 2), result.stderr
        assert out.read_bytes() == original
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad1.json", "bad2.json", "ok.json",
                                                         "out.json"]  # no temporary left


# --- insert ------------------------------------------------------------------------------------

def _library() -> dict[str, Path]:
    from fesinc import blocks

    lib = {k: Path(v) for k, v in blocks.library().items()}
    if not lib:
        pytest.skip("no block in the library")
    return lib


def test_insert_a_library_block_by_name_and_by_path(tmp_path: Path) -> None:
    lib = _library()
    name, path = next(iter(sorted(lib.items())))
    base = fesinc.load(EXAMPLES / "scene.json")
    for block in (name, str(path)):
        out = tmp_path / "inserted.json"
        result = run("insert", EXAMPLES / "scene.json", block, "--at", "8.5", "--prefix", "new",
                     "-o", out)
        assert result.exit_code == 0, result.stderr
        model = fesinc.load(out)
        assert len(model.control_points) > len(base.control_points)
        assert any(i.name == "new" for i in model.instances)
        assert run("check", out).exit_code == 0


def test_insert_refused_names_the_conflict(tmp_path: Path) -> None:
    from fesinc import blocks

    lib = _library()
    name, path = next(iter(sorted(lib.items())))
    block = blocks.load_block(path)
    first = min(block.control_points, key=lambda c: c.t)
    p = block.parameter[first.parameter]
    at = Fraction(1, 2)
    t = float(at + first.t)
    # two frozen points 0.04 s apart around where the block's first point lands: with a
    # min_gap of 0.04 s nothing fits between them
    doc = tiny(duration=float(at + max(c.t for c in block.control_points) + 1), min_gap=0.04)
    doc["parameters"] = [{"name": p.name, "range": [float(p.lo), float(p.hi)],
                          "neutral": float(p.neutral)}]
    doc["control_points"] = [{"id": "f1", "parameter": p.name, "t": t - 0.02, "v": float(p.lo)},
                             {"id": "f2", "parameter": p.name, "t": t + 0.02, "v": float(p.lo)}]
    doc["constraints"], doc["frozen"] = [], ["f1", "f2"]
    source = write(tmp_path, doc)
    out = tmp_path / "out.json"
    result = run("insert", source, name, "--at", "1/2", "--prefix", "x_", "-o", out)
    assert result.exit_code == 1, result.stderr
    assert len(result.stderr.splitlines()) == 1
    assert result.stderr.startswith(f"refused: {source}: inserting block '{name}' at 0.5 s")
    if backends.get().capabilities.explains:
        assert f"order:f1<x_{first.id}" in result.stderr
        assert f"order:x_{first.id}<f2" in result.stderr
    assert not out.exists()


def test_insert_into_an_inconsistent_file_is_refused(tmp_path: Path) -> None:
    name = next(iter(sorted(_library())))
    source = write(tmp_path, inconsistent_doc())
    result = run("insert", source, name, "--at", "0.2")
    assert result.exit_code == 1
    assert result.stderr.startswith(f"refused: {source}: the constraints of the file are "
                                    "inconsistent already")
    assert result.stdout == ""


def test_insert_bad_arguments(tmp_path: Path) -> None:
    source = write(tmp_path, tiny())
    assert_one_error(run("insert", source, "no-such-block", "--at", "1"), "no-such-block")
    lib = _library()
    name = next(iter(sorted(lib)))
    assert_one_error(run("insert", source, name, "--at", "soon"), "--at", "soon")
    assert_one_error(run("insert", source, name), "--at")


# --- plot --------------------------------------------------------------------------------------

def test_plot_png_and_svg(tmp_path: Path) -> None:
    png, svg = tmp_path / "scene.png", tmp_path / "scene.svg"
    result = run("plot", EXAMPLES / "scene.json", "-o", png)
    assert result.exit_code == 0, result.stderr
    assert png.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    result = run("plot", EXAMPLES / "smile.json", "-o", svg, "-p", "mouth_l_y,mouth_r_y")
    assert result.exit_code == 0, result.stderr
    assert b"<svg" in svg.read_bytes()[:500]


def test_plot_default_out_is_the_file_name_in_the_working_folder(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = run("plot", EXAMPLES / "smile.json")
    assert result.exit_code == 0, result.stderr
    assert (tmp_path / "smile.png").is_file()


def test_plot_bad_options(tmp_path: Path) -> None:
    assert_one_error(run("plot", EXAMPLES / "smile.json", "-o", tmp_path / "x.gif"), ".gif")
    assert_one_error(run("plot", EXAMPLES / "smile.json", "-o", tmp_path / "x.png",
                         "--parameters", "nose"), "--parameters", "nose")
    assert not list(tmp_path.iterdir())


def test_plot_inconsistent_draws_curves_and_exits_1(tmp_path: Path) -> None:
    out = tmp_path / "x.png"
    result = run("plot", write(tmp_path, inconsistent_doc()), "-o", out)
    assert result.exit_code == 1
    assert out.read_bytes().startswith(b"\x89PNG")
    assert "inconsistent" in result.stderr


# --- plugins -----------------------------------------------------------------------------------

def test_plugin_modules_register_and_share_the_error_handling(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import typer

    from fesinc.cli import register_plugins
    from fesinc.cli_support import FesincGroup

    (tmp_path / "fesinc_test_plugin.py").write_text(
        "from fesinc.cli_support import load_model\n"
        "from fesinc.errors import FormatError, InconsistentError\n"
        "def register(app):\n"
        "    @app.command('hello')\n"
        "    def hello(file: str, refuse: bool = False) -> None:\n"
        "        model = load_model(file)\n"
        "        if refuse:\n"
        "            raise InconsistentError('no way', conflict=['x', 'y'])\n"
        "        raise FormatError('bad thing', path='$.somewhere')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    sub = typer.Typer(cls=FesincGroup)

    @sub.command("other")
    def other() -> None:
        """A second command, so the group keeps its sub-command names."""

    done = register_plugins(sub, ["fesinc_test_plugin", "fesinc_no_such_plugin_module"])
    assert done == ["fesinc_test_plugin"]
    path = write(tmp_path, tiny())
    result = runner.invoke(sub, ["hello", str(path)])
    assert_one_error(result, f"{path}: $.somewhere: bad thing")
    refused = runner.invoke(sub, ["hello", str(path), "--refuse"])
    assert refused.exit_code == 1
    assert refused.stderr == f"refused: {path}: no way (conflicting: x, y)\n"


def test_known_plugin_modules_are_registered() -> None:
    import importlib

    from fesinc.cli import PLUGIN_MODULES

    commands = {c.name for c in app.registered_commands} | {
        g.name for g in app.registered_groups}
    expected = {"fesinc.interop.cli": {"import", "export"}, "fesinc.editor.cli": {"edit"},
                "fesinc.batch_cli": {"batch"},
                "fesinc.expressions_cli": {"compose", "controls", "variants"}}
    assert set(PLUGIN_MODULES) == set(expected)
    for module in PLUGIN_MODULES:
        try:
            importlib.import_module(module)
        except ImportError:
            continue  # not there (yet): the core commands must work without it
        assert expected[module] <= commands, (module, commands)


# --- the installed command ---------------------------------------------------------------------

def _fesinc(*args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("FESINC_BACKEND", None)
    return subprocess.run([sys.executable, "-m", "fesinc.cli", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT, timeout=120, check=False)


def test_console_script_exit_codes_and_clean_stdout(tmp_path: Path) -> None:
    ok = _fesinc("domains", "examples/smile.json", "--json")
    assert ok.returncode == 0, ok.stderr
    json.loads(ok.stdout)  # nothing but the JSON on stdout (no solver banner)
    violated = _fesinc("check", str(write(tmp_path, violated_doc())), "--json")
    assert violated.returncode == 1
    assert json.loads(violated.stdout)["violated"] == ["open"]
    missing = _fesinc("check", "nope.json")
    assert missing.returncode == 2
    assert missing.stderr == "error: nope.json: cannot read: No such file or directory\n"


def test_import_fesinc_cli_is_light() -> None:
    code = ("import sys, fesinc.cli; heavy = [m for m in ('matplotlib', 'highspy', 'ortools', "
            "'sympy', 'numpy') if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, check=True)
    assert "matplotlib" not in out.stdout and "highspy" not in out.stdout, out.stdout


# --- progress ----------------------------------------------------------------------------------

def test_progress_shows_on_a_terminal_only_and_never_with_json(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import rich.console

    from fesinc.cli_support import progress

    with progress("working"):
        pass
    assert capsys.readouterr().err == ""  # not a terminal: quiet
    monkeypatch.setattr(rich.console.Console, "is_terminal", property(lambda self: True))
    with progress("working", quiet=True):
        pass
    assert capsys.readouterr().err == ""  # --json: quiet
    with progress("working on it"):
        pass
    assert "working on it" in capsys.readouterr().err


def test_native_prints_do_not_reach_stdout(capfd: pytest.CaptureFixture[str]) -> None:
    from fesinc.cli_support import native_stdout_silenced

    with native_stdout_silenced():
        os.write(1, b"a native banner\n")
    print("the output")
    assert capfd.readouterr().out == "the output\n"


@pytest.mark.parametrize("args, mentions", [
    (["--at", "1e99999999"], ["--at", "1e99999999 is too large"]),
    (["--at", "1e-300000"], ["--at", "1e-300000 is too small"]),
    (["--at", "9" * 5000], ["--at", "has 5000 significant digits"]),
    (["--at", "0.2", "--prefix", "\udcff"], []),
])
def test_number_options_go_through_the_bounded_parser(args: list[str], mentions: list[str],
                                                      tmp_path: Path) -> None:
    out = tmp_path / "out.json"
    started = time.perf_counter()
    result = run("insert", EXAMPLES / "smile.json", "blink", *args, "-o", out)
    assert time.perf_counter() - started < 2.0
    if mentions:
        assert_one_error(result, *mentions)
    else:  # a prefix that cannot be written: refused, not an encoding crash
        assert result.exit_code == 2 and "Traceback" not in result.stderr + result.stdout
    assert not out.exists()


def test_help_shows_no_metavar_for_flags() -> None:
    """``--json``, ``--debug``, ``--help``: flags take no value, so ``--help`` shows none."""
    from typer.main import get_command

    root = get_command(app)
    for name in [None, *root.commands]:  # type: ignore[attr-defined]
        out = runner.invoke(app, [*([name] if name else []), "--help"],
                            env={"COLUMNS": "120"})
        assert out.exit_code == 0, out.output
        assert "--help" in out.stdout
        assert "<bool>" not in out.stdout, (name, out.stdout)


def test_the_readme_first_command_re_solves_a_draft_and_says_what_moved(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """README: `fesinc solve examples/draft.json -o out/scene.json && fesinc plot ...`."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    first = readme.split("```bash\n", 1)[1].splitlines()[0]
    parts = [p.strip() for p in first.split("&&")]
    assert parts[0] == 'pip install -e ".[dev]"', parts
    draft = run("check", EXAMPLES / "draft.json")
    assert draft.exit_code == 1 and "violates 4 constraints" in draft.stdout  # "breaks four"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "examples").symlink_to(EXAMPLES)
    solve = run(*parts[1].split()[1:])
    plot = run(*parts[2].split()[1:])
    assert solve.exit_code == 0, solve.stderr
    assert "wrote out/scene.json: 6 of 80 control points moved, furthest:" in solve.stderr
    assert "s2_lx1  t 6.5 → 6.2 s" in solve.stderr and "… and 3 more" in solve.stderr
    assert plot.exit_code == 0 and (tmp_path / "out" / "scene.png").is_file()
    assert run("check", tmp_path / "out" / "scene.json").exit_code == 0
    again = run("solve", tmp_path / "out" / "scene.json", "-o", tmp_path / "again.json")
    assert "0 of 80 control points moved (the animation already satisfied" in again.stderr
