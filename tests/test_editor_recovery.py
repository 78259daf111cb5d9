"""The recovery file's writer waits for a quiet moment: no change and no request (a drag's
live previews), and writes at the latest ``max_wait`` seconds after the change."""

from __future__ import annotations

import time
from pathlib import Path

import fesinc
from fesinc.editor.recovery import RecoveryWriter

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def written_within(path: Path, seconds: float) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if path.exists():
            return True
        time.sleep(0.02)
    return path.exists()


def test_requests_postpone_the_write_until_they_stop(tmp_path: Path) -> None:
    model = fesinc.load(EXAMPLES / "smile.json")
    target = tmp_path / "rec.json"
    writer = RecoveryWriter(delay=1.0, max_wait=60.0)
    writer.put(target, model)
    end = time.monotonic() + 2.5  # requests every 50 ms, far closer than the quiet time
    while time.monotonic() < end:
        writer.activity()
        time.sleep(0.05)
        assert not target.exists(), "written while requests kept coming"
    assert written_within(target, 30.0)
    assert fesinc.load(target).cp.keys() == model.cp.keys()


def test_a_change_is_written_by_max_wait_however_busy(tmp_path: Path) -> None:
    target = tmp_path / "rec.json"
    writer = RecoveryWriter(delay=60.0, max_wait=0.3)
    writer.put(target, fesinc.load(EXAMPLES / "smile.json"))
    end = time.monotonic() + 30.0
    while not target.exists() and time.monotonic() < end:
        writer.activity()
        time.sleep(0.02)
    assert target.exists()
    writer.put(target, None)  # saved: the file goes, on flush at the latest
    assert writer.flush()
    assert not target.exists()
