"""The editor's live protocol in real headless Chromium (issue 12), on generated scenes of
1000 and 4000 points: an update is a delta in proportion to the change, the live preview
shows the dragged point where the release puts it and never switches itself off, and
the page-side timings are printed (preview round trip, release -> redrawn and -> the
frame after it painted, medians and p95, bytes per update). Timings are printed, not
asserted: they depend on the machine and on the engine.
The editor runs as ``fesinc edit`` does, in a process of its own (in the test's process
it would share its interpreter with the browser's driver).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

from fesinc.io.jsonformat import save
from fesinc.testing.scenes import generate_scene
from tests.test_editor_browser import CHROMIUM, Running, browser  # noqa: F401

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed")
ROOT = Path(__file__).resolve().parent.parent


class Served(Running):
    """A page on ``fesinc edit PATH`` run in its own process (stopped by :meth:`close`)."""

    def __init__(self, browser: Any, path: Path, *, width: int, height: int) -> None:  # noqa: F811
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(
            [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
        self.proc = subprocess.Popen(
            [sys.executable, "-c", "from fesinc.cli import main; main()", "edit", str(path),
             "--no-browser"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
            env=env)
        try:  # a page that cannot attach must not leave the server running
            assert self.proc.stdout is not None
            url = self.proc.stdout.readline().strip()
            assert url.startswith("http://127.0.0.1:"), url
            self.path = path
            self.server = SimpleNamespace(url=url)  # type: ignore[assignment]
            self.attach(browser, width, height)
        except BaseException:
            self.proc.kill()
            self.proc.wait(timeout=30)
            raise

    def close(self) -> None:
        self.context.close()
        self.proc.terminate()
        self.proc.wait(timeout=30)


@pytest.fixture(scope="module", params=[1000, 4000], ids=["1000 points", "4000 points"])
def scene(request: pytest.FixtureRequest, browser: Any,  # noqa: F811
          tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[int, Running]]:
    n = int(request.param)
    path = tmp_path_factory.mktemp("live") / "scene.json"
    save(generate_scene(n, seed=3), path)
    run = Served(browser, path, width=1600, height=960)
    try:
        yield n, run
        assert run.errors == []
    finally:
        run.close()


def p95(xs: list[float]) -> float:
    return sorted(xs)[min(len(xs) - 1, round(0.95 * (len(xs) - 1)))]


def spread(xs: list[float]) -> str:
    """Median and p95 (ms) of some timings, as printed."""
    return f"median {statistics.median(xs):.0f} ms, p95 {p95(xs):.0f} ms"


def movable(run: Running) -> str:
    """A point whose time and value domains are both wider than nothing, shown on screen."""
    point: str = run.page.evaluate("""() => {
        const S = window.fesincEditor.state(), b = S.domains.bounds;
        const wide = (v) => b[v] && b[v].lo !== null && b[v].hi !== null &&
            b[v].hi - b[v].lo > 0.05;
        const shown = (c) => { const e = document.getElementById(`cp-${c.id}`);
            if (!e) return false; const r = e.getBoundingClientRect();
            return r.x > 300 && r.x < 1200 && r.y > 80 && r.y < 900; };
        return S.cps.find((c) => wide(`${c.id}.t`) && wide(`${c.id}.v`) && shown(c)).id;
    }""")
    return point


def drag(run: Running, point: str, steps: int, dx: float, dy: float) -> dict[str, Any]:
    """Drag ``point`` by (dx, dy) pixels in ``steps`` pointer moves about 16 ms apart; before
    the release, wait for the preview of the last position. Returns the preview's position
    of the dragged point and the state's after the release."""
    page = run.page
    x, y = run.cp_xy(point)
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, steps + 1):
        page.mouse.move(x + dx * k / steps, y + dy * k / steps)
        page.wait_for_timeout(16)
    page.wait_for_function("window.fesincEditor.previewSettled()", timeout=120_000)
    shown = run.cp_xy(point)
    run.do(page.mouse.up)
    return {"shown": shown, "released": run.cp_xy(point)}


def test_drags_on_the_live_protocol(scene: tuple[int, Running],
                                    capsys: pytest.CaptureFixture[str]) -> None:
    n, run = scene
    page = run.page
    page.evaluate("() => { const t = window.fesincEditor.timings(); "
                  "t.preview.length = 0; t.redraw.length = 0; t.painted.length = 0; }")
    first = page.evaluate("window.fesincEditor.traffic()")
    assert first and not first[0]["delta"], "the first load is a whole state"
    full = first[0]["bytes"]
    point = movable(run)
    moves: list[dict[str, Any]] = []
    served: list[float] = []  # the server's share of each preview (its Server-Timing)
    # diagonal, in time, in value, and back: six releases for the printed median and p95
    for k, (dx, dy) in enumerate([(40, -25), (-30, 0), (0, 30), (-40, 25), (30, 0), (0, -30)]):
        before = len(page.evaluate("window.fesincEditor.traffic()"))
        where = drag(run, point, 30, dx, dy)
        sx, sy = where["shown"]
        rx, ry = where["released"]
        assert abs(sx - rx) < 0.5 and abs(sy - ry) < 0.5, (k, where)  # preview == release
        answers = page.evaluate("window.fesincEditor.traffic()")[before:]
        served += [a["server"] for a in answers if a["op"] == "preview"]
        states = [a for a in answers if a["op"] in ("move", "state")]  # no whole state
        assert [a["op"] for a in states] == ["move"] and states[0]["delta"], states
        moves.append(states[0])
    page.wait_for_function(f"window.fesincEditor.timings().painted.length >= {len(moves)}")
    t = page.evaluate("window.fesincEditor.timings()")
    previews, redraws, painted = t["preview"], t["redraw"], t["painted"]
    # one in flight, the newest position only: a preview answered for each drag, even
    # when one takes longer than the old 0.4 s patience
    assert len(previews) >= len(moves)
    assert max(m["bytes"] for m in moves) < full / 50, (moves, full)
    with capsys.disabled():
        print(f"\n[editor live] {n} points: preview round trip {spread(previews)} "
              f"({len(previews)} previews over {len(moves)} drags of 30 moves), of which the "
              f"server {spread(served)}; release -> redrawn {spread(redraws)}, -> painted "
              f"{spread(painted)}, of which the server {spread([m['server'] for m in moves])}; "
              f"payload: whole state {full} B, a move's delta "
              f"{', '.join(str(m['bytes']) for m in moves)} B")
