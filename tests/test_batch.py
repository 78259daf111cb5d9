"""``fesinc batch`` against a real Dask cluster: a ``dask scheduler`` and two ``dask worker``
processes on 127.0.0.1, started and stopped by the fixture; one broken file in every batch."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fesinc.cli import app
from fesinc.io import load

pytest.importorskip("distributed")

DATA = Path(__file__).resolve().parent / "data"
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
START_TIMEOUT = 30.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _dask() -> list[str]:
    exe = shutil.which("dask")
    return [exe] if exe else [sys.executable, "-m", "dask"]


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path_factory.mktemp("dask")
    # the workers import the fesinc under test (this checkout), whatever else is installed
    root = str(Path(__file__).resolve().parent.parent)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (root, os.environ.get("PYTHONPATH")) if p)}
    procs: list[subprocess.Popen[bytes]] = []
    try:
        procs.append(subprocess.Popen(
            [*_dask(), "scheduler", "--host", "127.0.0.1", "--port", str(port),
             "--no-dashboard"], stdout=subprocess.DEVNULL, env=env,
            stderr=(logs / "scheduler.log").open("wb"), start_new_session=True))
        procs.append(subprocess.Popen(
            [*_dask(), "worker", address, "--nworkers", "2", "--nthreads", "1",
             "--no-dashboard", "--host", "127.0.0.1"], stdout=subprocess.DEVNULL, env=env,
            stderr=(logs / "worker.log").open("wb"), start_new_session=True))
        deadline = time.monotonic() + START_TIMEOUT
        with Client(address, timeout=START_TIMEOUT) as client:
            client.wait_for_workers(2, timeout=max(1.0, deadline - time.monotonic()))
            assert len(client.scheduler_info()["workers"]) == 2
        yield address
    finally:
        for proc in reversed(procs):
            _stop(proc)


def _batch(*args: str) -> tuple[int, dict[str, object]]:
    result = CliRunner().invoke(app, ["batch", *args, "--json"])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    return result.exit_code, json.loads(result.stdout)


def test_import_on_the_cluster_records_the_broken_file_and_reruns_idempotently(
        scheduler: str, tmp_path: Path) -> None:
    inputs = tmp_path / "in"
    inputs.mkdir()
    for name in ("anger", "beg", "joy"):
        shutil.copy(DATA / "fap-xface" / f"{name}.fap", inputs)
    (inputs / "broken.fap").write_text("2.1 broken 25 3\n0 1\n")
    paths = sorted(str(p) for p in inputs.iterdir())
    out = tmp_path / "out"
    code, summary = _batch("import", *paths, "-t", "2", "-o", str(out),
                           "--scheduler", scheduler)
    assert code == 1
    assert (summary["done"], summary["skipped"], summary["failed"]) == (3, 0, 1), summary
    files = {Path(str(f["file"])).name: f for f in summary["files"]}  # type: ignore[attr-defined]
    assert files["broken.fap"]["status"] == "failed"
    assert "broken.fap" in files["broken.fap"]["error"] and "line" in files["broken.fap"]["error"]
    model_cps = {}
    for name in ("anger", "beg", "joy"):
        model = load(out / f"{name}.json")
        assert files[f"{name}.fap"]["result"]["cps"] == len(model.control_points)
        model_cps[name] = model.control_points
    assert json.loads((out / "batch-import.json").read_text())["failed"] == 1
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files left
    before = (out / "anger.json").stat().st_mtime_ns
    code, again = _batch("import", *paths, "-t", "2", "-o", str(out), "--scheduler", scheduler)
    assert (again["done"], again["skipped"], again["failed"]) == (0, 3, 1)
    assert (out / "anger.json").stat().st_mtime_ns == before
    kept = {Path(str(f["file"])).name: f for f in again["files"]}  # type: ignore[attr-defined]
    assert kept["anger.fap"]["result"] == files["anger.fap"]["result"]  # the run that made it
    # another tolerance is another fit: nothing is skipped, and the summary says which
    code, other = _batch("import", *paths, "-t", "3", "-o", str(out), "--scheduler", scheduler)
    assert (other["done"], other["skipped"], other["failed"]) == (3, 0, 1)
    assert json.loads((out / "batch-import.json").read_text())["options"]["tolerance"] == "3"
    assert len(load(out / "anger.json").control_points) < len(model_cps["anger"])
    code, back = _batch("import", *paths, "-t", "2", "-o", str(out), "--scheduler", scheduler)
    assert (back["done"], back["skipped"], back["failed"]) == (3, 0, 1)  # made at 3, not 2
    code, forced = _batch("import", *paths, "-t", "2", "-o", str(out), "--scheduler", scheduler,
                          "--force")
    assert (forced["done"], forced["skipped"], forced["failed"]) == (3, 0, 1)


def test_a_take_large_enough_for_a_process_pool_imports_on_a_worker(
        scheduler: str, tmp_path: Path) -> None:
    """A Dask worker is a daemonic process, which may start no processes of its own: a
    take above recording.PARALLEL_SAMPLES must be fitted in the worker itself."""
    from fesinc.interop import recording

    lines = (DATA / "livelinkface" / "alex_rom_4.csv").read_text(encoding="utf-8").splitlines()
    rows = recording.PARALLEL_SAMPLES // 61 + 10  # just above the pool's threshold
    take = tmp_path / "take.csv"
    take.write_text("\n".join(lines[: rows + 1]) + "\n", encoding="utf-8")
    code, summary = _batch("import", str(take), "--on-samples", "-o", str(tmp_path / "out"),
                           "--scheduler", scheduler)
    assert code == 0 and summary["done"] == 1, summary
    assert load(tmp_path / "out" / "take.json").control_points


def test_an_interrupted_batch_keeps_what_it_finished(scheduler: str, tmp_path: Path) -> None:
    from distributed import Client

    from fesinc.batch import Options, run_batch

    inputs = []
    for name in ("anger", "beg", "joy"):
        shutil.copy(DATA / "fap-xface" / f"{name}.fap", tmp_path)
        inputs.append(tmp_path / f"{name}.fap")
    out = tmp_path / "out"

    def stop(entry: dict[str, object]) -> None:
        raise KeyboardInterrupt

    with Client(scheduler, timeout=START_TIMEOUT) as client:
        with pytest.raises(KeyboardInterrupt):
            run_batch(client, "import", inputs, out, Options(tolerance="2"), on_result=stop)
        written = json.loads((out / "batch-import.json").read_text())
        assert written["done"] == 1 and len(written["files"]) == 1  # the one finished
        first = written["files"][0]["file"]
        again = run_batch(client, "import", inputs, out, Options(tolerance="2"))
    assert again.counts == {"done": 2, "skipped": 1, "failed": 0}
    assert [f["file"] for f in again.files if f["status"] == "skipped"] == [first]


def test_check_domains_solve_variants_on_the_cluster(scheduler: str, tmp_path: Path) -> None:
    good = EXAMPLES / "scene.json"
    broken = tmp_path / "broken.json"
    broken.write_text('{"version": 1, "parameters": [')
    paths = [str(good), str(broken)]
    for job, outputs in (("check", ["scene.check.json"]), ("domains", ["scene.domains.json"]),
                         ("solve", ["scene.json"]),
                         ("variants", ["scene.variant-1.json", "scene.variant-2.json"])):
        out = tmp_path / job
        extra = ["-n", "2"] if job == "variants" else []
        code, summary = _batch(job, *paths, "-o", str(out), "--scheduler", scheduler, *extra)
        assert code == 1 and (summary["done"], summary["failed"]) == (1, 1), (job, summary)
        for name in outputs:
            assert (out / name).exists(), (job, name)
    report = json.loads((tmp_path / "check" / "scene.check.json").read_text())
    assert report["consistent"] and report["satisfied"]
    domains = json.loads((tmp_path / "domains" / "scene.domains.json").read_text())
    assert domains["domains"]
    import fesinc

    one = load(tmp_path / "variants" / "scene.variant-1.json")
    two = load(tmp_path / "variants" / "scene.variant-2.json")
    assert fesinc.check(one, "exact").satisfied and fesinc.check(two, "exact").satisfied
    assert one.assignment() != two.assignment()  # two seeds, two animations
    from fesinc.expressions import variants

    local = [v.model for v in variants(load(good), 2, 0)]  # what `fesinc variants` writes
    assert [one.assignment(), two.assignment()] == [m.assignment() for m in local]


def test_bad_usage_is_one_line(tmp_path: Path) -> None:
    runner = CliRunner()
    result = runner.invoke(app, ["batch", "import", str(tmp_path / "x.fap"), "-o",
                                 str(tmp_path), "--scheduler", "tcp://127.0.0.1:9",
                                 "--workers", "2"])
    assert result.exit_code == 2 and "--workers" in result.output
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for d in ("a", "b"):
        shutil.copy(DATA / "fap-xface" / "anger.fap", tmp_path / d)
    result = runner.invoke(app, ["batch", "import", str(tmp_path / "a" / "anger.fap"),
                                 str(tmp_path / "b" / "anger.fap"), "-o", str(tmp_path / "o"),
                                 "--workers", "1"])
    assert result.exit_code == 2 and "would both write" in result.output


def test_the_default_local_cluster_names_files_as_given(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, recwarn: pytest.WarningsRecorder
) -> None:
    """Without --scheduler: a local cluster started and stopped by the command, on no
    fixed port (8787 is taken here); a broken file's error names it as the command line
    did, not as the worker resolved it."""
    monkeypatch.chdir(tmp_path)
    shutil.copy(DATA / "fap-xface" / "beg.fap", tmp_path)
    Path("bad.fap").write_text("junk\n")
    with socket.socket() as busy:
        try:
            busy.bind(("127.0.0.1", 8787))
            busy.listen()
        except OSError:
            pass  # taken already: as good
        result = CliRunner().invoke(app, ["batch", "import", "beg.fap", "bad.fap", "-t", "2",
                                          "-o", "out", "--workers", "1"])
    assert not [w for w in recwarn if "8787" in str(w.message)]
    assert result.exit_code == 1, result.output
    assert "failed: bad.fap: line 1: header must be" in result.stderr
    assert str(tmp_path) not in result.stderr
    summary = json.loads((tmp_path / "out" / "batch-import.json").read_text())
    assert (summary["done"], summary["failed"]) == (1, 1)
    assert load(tmp_path / "out" / "beg.json").control_points


def test_batch_import_takes_the_csv_rate(tmp_path: Path) -> None:
    from fesinc.batch import Options, run_job

    take = tmp_path / "take.csv"
    lines = (DATA / "livelinkface" / "alex_rom_4.csv").read_text(encoding="utf-8").splitlines()
    take.write_text("\n".join(lines[:40]) + "\n", encoding="utf-8")  # FF 0..58
    for fps, expected in ((None, 60), (120, 120)):
        out = tmp_path / f"out-{fps}"
        out.mkdir()
        entry = run_job("import", str(take), str(out), Options(fps=fps))
        assert entry["status"] == "done", entry
        assert load(out / "take.json").fps == expected
    bad = CliRunner().invoke(app, ["batch", "import", str(take), "-o", str(tmp_path / "o"),
                                   "--fps", "0"])
    assert bad.exit_code == 2 and "--fps" in bad.output


def test_batch_outputs_rebase_a_relative_audio(tmp_path: Path) -> None:
    from fesinc.batch import Options, run_job

    doc = json.loads((EXAMPLES / "scene.json").read_text(encoding="utf-8"))
    src = tmp_path / "scene.json"
    src.write_text(json.dumps({**doc, "audio": "take.wav"}), encoding="utf-8")
    for job, names in (("solve", ["scene.json"]),
                       ("variants", ["scene.variant-1.json", "scene.variant-2.json"])):
        out = tmp_path / job
        out.mkdir()
        entry = run_job(job, str(src), str(out), Options(count=2))
        assert entry["status"] == "done", entry
        for name in names:
            assert load(out / name).audio == "../take.wav", (job, name)


def test_batch_variants_use_the_seed_as_fesinc_variants_does(tmp_path: Path) -> None:
    from fesinc.batch import Options, run_job
    from fesinc.expressions import variant_seed, variants

    src = EXAMPLES / "scene.json"
    entry = run_job("variants", str(src), str(tmp_path), Options(count=2, seed=7))
    assert entry["status"] == "done", entry
    # the seeds are variant_seed(S, K), not 1..N, and the files are what fesinc variants makes
    assert entry["result"]["seeds"] == [variant_seed(7, 1), variant_seed(7, 2)]
    local = [v.model for v in variants(load(src), 2, 7)]
    made = [load(tmp_path / f"scene.variant-{k}.json") for k in (1, 2)]
    assert [m.assignment() for m in made] == [m.assignment() for m in local]
    (tmp_path / "seed0").mkdir()
    other = run_job("variants", str(src), str(tmp_path / "seed0"), Options(count=2, seed=0))
    assert other["result"]["seeds"] != entry["result"]["seeds"]
