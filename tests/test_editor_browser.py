"""The editor in real headless Chromium (Debian's ``chromium`` driven by Playwright).

The server runs in a thread on a free port of 127.0.0.1; the page is driven with
the mouse and keyboard as a person would. Set ``FESINC_SCREENSHOTS=DIR`` to also
write the documentation's screenshots of ``examples/scene.json`` into DIR.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable, Iterator
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

import fesinc
from fesinc.editor.server import Editor, LocalServer, recovery_path

CHROMIUM = shutil.which("chromium")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed "
                                "(apt-get install chromium); .ci/run installs it")
sync_api = pytest.importorskip("playwright.sync_api")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


class Running:
    """A server for one file and a page on it."""

    def __init__(self, browser: Any, path: Path, *, width: int = 1500, height: int = 900) -> None:
        self.path = path
        self.server = LocalServer(Editor.open(path)).start()
        try:  # a page that cannot attach must not leave the server running
            self.attach(browser, width, height)
        except BaseException:
            self.server.stop()
            raise

    def attach(self, browser: Any, width: int, height: int) -> None:
        """Open a page of that size on the server, page errors collected."""
        # bypass_csp: Playwright's wait_for_function evaluates strings, which the page's
        # Content-Security-Policy (rightly) forbids
        self.context = browser.new_context(viewport={"width": width, "height": height},
                                           bypass_csp=True)
        self.page = self.context.new_page()
        self.errors: list[str] = []
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.open()

    def open(self) -> None:
        self.page.goto(self.server.url)
        self.settle()

    def settle(self) -> None:
        """Wait until the page has drawn a state and has no call in flight."""
        self.page.wait_for_function("document.body.dataset.version !== undefined && "
                                    "document.body.dataset.busy !== '1'")

    def version(self) -> int:
        """How many API calls the page has had answered so far."""
        return int(self.page.evaluate("+(document.body.dataset.calls || 0)"))

    def do(self, action: Callable[[], object]) -> None:
        """Run a user action and wait for the server's answer to it."""
        before = self.version()
        action()
        self.after(before)

    def after(self, calls: int) -> None:
        """Wait until a call after the first ``calls`` was answered and none is in flight."""
        self.page.wait_for_function(f"+(document.body.dataset.calls || 0) > {calls} && "
                                    "document.body.dataset.busy !== '1'")

    def state(self) -> dict[str, Any]:
        st: dict[str, Any] = self.page.evaluate("window.fesincEditor.state()")
        return st

    def cp_xy(self, cp: str) -> tuple[float, float]:
        """The centre of a point as drawn now (measured in one go: the page redraws often)."""
        self.page.wait_for_function("window.fesincEditor.previewSettled()")
        x, y = self.page.evaluate("id => { const r = document.getElementById(id)"
                                  ".getBoundingClientRect(); return [r.x + r.width / 2, "
                                  "r.y + r.height / 2]; }", f"cp-{cp}")
        return float(x), float(y)

    def box(self, selector: str) -> dict[str, float]:
        """The bounding box of the element ``selector`` as drawn now."""
        box: dict[str, float] = self.page.evaluate(
            "s => { const r = document.querySelector(s).getBoundingClientRect(); "
            "return {x: r.x, y: r.y, width: r.width, height: r.height}; }", selector)
        return box

    def close(self) -> None:
        self.context.close()
        self.server.stop()


@pytest.fixture
def smile(tmp_path: Path) -> Path:
    return copied("smile.json", tmp_path)


def editing(browser: Any, path: Path, **viewport: int) -> Iterator[Running]:
    """The editor on ``path`` for a fixture to yield; fails on any script error of the page."""
    running = Running(browser, path, **viewport)
    try:
        yield running
        assert running.errors == []
    finally:
        running.close()


def copied(example: str, tmp_path: Path) -> Path:
    """A copy of ``examples/EXAMPLE`` in ``tmp_path`` (the editor saves into its file)."""
    target = tmp_path / Path(example).name
    shutil.copy(EXAMPLES / example, target)
    return target


@pytest.fixture
def run(browser: Any, smile: Path) -> Iterator[Running]:
    """The editor on a copy of examples/smile.json; fails on any script error of the page."""
    yield from editing(browser, smile)


def cps(state: dict[str, Any]) -> dict[str, tuple[str, str]]:
    return {c["id"]: (c["t_text"], c["v_text"]) for c in state["cps"]}


def test_drag_refuse_undo_save_reload(run: Running, smile: Path) -> None:
    page = run.page
    before = run.state()
    hi_text = before["domains"]["bounds"]["ly1.v"]["hi_text"]
    assert Fraction(hi_text) < 1, "the test needs a value domain narrower than the range"

    # drag ly1 straight up, far beyond the top of its value domain
    x, y = run.cp_xy("ly1")
    top = run.box('[data-dom="ly1.v"]')
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(x, y - 20 * k)
    # still pressed: the point stops at the end of its grey value bar
    _, y_drag = run.cp_xy("ly1")
    assert abs(y_drag - top["y"]) < 1.5, (y_drag, top)
    assert "domain end" in (page.locator("#drag-tip").text_content() or "")
    run.do(lambda: page.mouse.up())

    after = run.state()
    ly1 = next(c for c in after["cps"] if c["id"] == "ly1")
    assert Fraction(ly1["v_text"]) == Fraction(hi_text)
    assert ly1["t_text"] == "0.9", "a vertical drag keeps the time exactly"
    moved = {k for k, v in cps(after).items() if cps(before)[k] != v} - {"ly1"}
    assert moved, "the strategy re-solved other control points"
    assert after["dirty"]
    assert run.server.editor.recovery.flush()  # written in the background
    assert recovery_path(smile).is_file()

    # save: the file on disk passes `fesinc check`
    run.do(lambda: page.click("#save"))
    report = fesinc.check(fesinc.load(smile))
    assert report.consistent and report.satisfied
    from typer.testing import CliRunner

    from fesinc.cli import app
    result = CliRunner().invoke(app, ["check", str(smile)])
    assert result.exit_code == 0, result.output
    assert run.server.editor.recovery.flush()
    assert not recovery_path(smile).exists()

    # a contradictory constraint: refused, the conflict shown on the curves
    saved = run.state()
    page.click("#add-constraint summary")
    page.select_option("#add-type", "duration")
    page.locator("#cp-ly0").click()
    page.locator("#cp-ly3").click()
    assert page.input_value('[data-slot="from"]') == "ly0"
    assert page.input_value('[data-slot="to"]') == "ly3"
    page.fill("#add-lo", "5")
    run.do(lambda: page.click("#add-submit"))
    assert "Refused" in page.locator("#status").inner_text()
    assert page.locator(".halo").count() >= 2
    assert page.locator(".link.conflict").count() >= 1
    refused = run.state()
    assert cps(refused) == cps(saved)
    assert [c["id"] for c in refused["constraints"]] == [c["id"] for c in saved["constraints"]]

    # undo (Ctrl+Z) takes back the drag
    page.locator("#score").click(position={"x": 5, "y": 5})
    run.do(lambda: page.keyboard.press("Control+z"))
    assert cps(run.state()) == cps(before)
    assert run.state()["can_redo"]

    # save again (Ctrl+S), reload: the page shows the file as saved
    run.do(lambda: page.keyboard.press("Control+s"))
    assert fesinc.load(smile).cp["ly1"].v == Fraction("0.6")
    run.open()
    reloaded = run.state()
    assert cps(reloaded) == cps(before) and not reloaded["dirty"]
    assert reloaded["recovery"] is None
    assert not page.locator("#modal").is_visible()


def test_live_re_solve_while_dragging_agrees_with_the_release(run: Running) -> None:
    page = run.page
    x, y = run.cp_xy("ly1")
    ry = run.cp_xy("ry1")[1]
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 6):
        page.mouse.move(x, y - 12 * k)
    # still pressed: ry1 (tied to ly1 by sym1) follows, drawn where the strategy puts it
    page.wait_for_selector("#cp-ry1.previewed")
    page.wait_for_function("window.fesincEditor.previewSettled()")
    live = run.cp_xy("ry1")
    assert abs(live[1] - ry) > 1
    run.do(page.mouse.up)
    final = run.cp_xy("ry1")
    assert abs(final[0] - live[0]) < 0.5 and abs(final[1] - live[1]) < 0.5
    assert page.locator(".previewed").count() == 0


def test_shift_drag_in_time_stays_inside_the_time_domain(run: Running) -> None:
    page = run.page
    st = run.state()
    thi_text = st["domains"]["bounds"]["ly2.t"]["hi_text"]
    x, y = run.cp_xy("ly2")
    bar = run.box('[data-dom="ly2.t"]')
    page.mouse.move(x, y)
    page.mouse.down()
    page.keyboard.down("Shift")
    for k in range(1, 16):
        page.mouse.move(x + 40 * k, y + 3)
    x_drag, y_drag = run.cp_xy("ly2")
    assert abs(x_drag - (bar["x"] + bar["width"])) < 1.5
    run.do(page.mouse.up)
    page.keyboard.up("Shift")
    ly2 = next(c for c in run.state()["cps"] if c["id"] == "ly2")
    assert Fraction(ly2["t_text"]) == Fraction(thi_text)
    # shift sends the time only; at the end of its time domain the constraints move the
    # value too, and the live preview showed it before the release (issue 12)
    x_end, y_end = run.cp_xy("ly2")
    assert abs(x_end - x_drag) < 0.5 and abs(y_end - y_drag) < 0.5
    assert ly2["v_text"] != st["cps"][[c["id"] for c in st["cps"]].index("ly2")]["v_text"]
    assert abs(y_drag - y) > 1, "the preview showed the value the release gives"


def test_freeze_by_alt_click_and_inspector(run: Running) -> None:
    page = run.page
    run.do(lambda: page.locator("#cp-ly2").click(modifiers=["Alt"]))
    ly2 = next(c for c in run.state()["cps"] if c["id"] == "ly2")
    assert ly2["frozen_t"] and ly2["frozen_v"]
    assert page.locator("#cp-ly2").evaluate("e => e.tagName") == "rect"  # drawn as a square
    run.do(lambda: page.click("#insp-freeze"))
    assert not next(c for c in run.state()["cps"] if c["id"] == "ly2")["frozen_t"]
    run.do(lambda: page.click("#insp-freeze-t"))
    ly2 = next(c for c in run.state()["cps"] if c["id"] == "ly2")
    assert ly2["frozen_t"] and not ly2["frozen_v"]


def test_screenshots_of_the_scene(browser: Any, tmp_path: Path) -> None:
    scene = tmp_path / "scene.json"
    shutil.copy(EXAMPLES / "scene.json", scene)
    out = Path(os.environ.get("FESINC_SCREENSHOTS", tmp_path))
    run = Running(browser, scene, width=1600, height=960)
    page = run.page
    try:
        page.evaluate("window.fesincEditor.zoomTo(-0.05, 5.2)")
        page.evaluate("window.fesincEditor.setPlayhead(1.2)")
        page.locator("#cp-s1_ly2").click()
        page.mouse.move(5, 5)
        page.screenshot(path=str(out / "editor.png"))
        # mid-drag: the point held at its domain's end, the others re-solved live
        x, y = run.cp_xy("s1_ly2")
        page.mouse.move(x, y)
        page.mouse.down()
        for k in range(1, 13):
            page.mouse.move(x + 9 * k, y - 9 * k)
        page.wait_for_selector(".cp.previewed")
        page.wait_for_function("window.fesincEditor.previewSettled()")
        page.screenshot(path=str(out / "editor-drag.png"))
        run.do(page.mouse.up)
        run.do(lambda: page.keyboard.press("Control+z"))
        # a refused constraint, as the animator sees it
        page.click("#add-constraint summary")
        page.select_option("#add-type", "duration")
        page.locator("#cp-s1_ly0").click()
        page.locator("#cp-s1_ly1").click()
        page.fill("#add-lo", "1")  # the smile's attack lasts 0.2 to 0.6 s
        run.do(lambda: page.click("#add-submit"))
        page.mouse.move(5, 5)
        assert "Refused" in page.locator("#status").inner_text()
        assert page.locator("#conflict-banner").is_visible()
        page.screenshot(path=str(out / "editor-conflict.png"))
        page.click("#conflict-close")
        # a group of keys dragged to the end of its own domain
        page.locator("#cp-s1_ly1").click()
        for other in ("s1_ly2", "s1_ry1", "s1_ry2"):
            page.locator(f"#cp-{other}").click(modifiers=["Shift"])
        x, y = run.cp_xy("s1_ly1")
        page.mouse.move(x, y)
        page.mouse.down()
        for k in range(1, 14):
            page.mouse.move(x + 25 * k, y + 1)
            if k == 1:
                page.wait_for_function("window.fesincEditor.previewSettled()")
        page.screenshot(path=str(out / "editor-group.png"))
        run.do(page.mouse.up)
        run.do(lambda: page.keyboard.press("Control+z"))
        page.keyboard.press("Escape")
        # why here: s1_ly1 dragged up to its value domain's end
        x, y = run.cp_xy("s1_ly1")
        page.mouse.move(x, y)
        page.mouse.down()
        for k in range(1, 12):
            page.mouse.move(x, y - 15 * k)
        run.do(page.mouse.up)
        page.wait_for_function("+(document.body.dataset.why || 0) > 0")
        page.mouse.move(5, 5)
        page.screenshot(path=str(out / "editor-why.png"))
        for name in ("editor.png", "editor-drag.png", "editor-conflict.png", "editor-group.png",
                     "editor-why.png"):
            assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert run.errors == []
    finally:
        run.close()


def test_closing_with_unsaved_changes_asks_first(run: Running) -> None:
    page = run.page
    run.do(lambda: page.locator("#cp-ly2").click(modifiers=["Alt"]))  # a change: freeze
    assert run.state()["dirty"]
    asked: list[str] = []

    def on_dialog(dialog: Any) -> None:
        asked.append(dialog.type)
        dialog.dismiss()  # stay on the page

    page.on("dialog", on_dialog)
    page.close(run_before_unload=True)
    page.wait_for_timeout(300)
    assert asked == ["beforeunload"]


def test_recovered_changes_are_offered_in_the_page(browser: Any, smile: Path) -> None:
    first = Running(browser, smile)
    try:
        first.do(lambda: first.page.locator("#cp-ly2").click(modifiers=["Alt"]))
    finally:
        first.close()  # the editor "crashes": nothing saved
    assert recovery_path(smile).is_file()
    second = Running(browser, smile)
    try:
        page = second.page
        page.wait_for_selector("#modal:not([hidden])")
        assert "Restore" in page.locator("#modal").inner_text()
        second.do(lambda: page.click("#modal-buttons button:text('Restore')"))
        st = second.state()
        assert st["dirty"] and st["recovery"] is None
        assert next(c for c in st["cps"] if c["id"] == "ly2")["frozen_t"]
        assert second.errors == []
    finally:
        second.close()


def test_the_page_keeps_to_its_content_security_policy(browser: Any, smile: Path) -> None:
    """Without Playwright's CSP bypass: the page must work under its own strict policy."""
    server = LocalServer(Editor.open(smile)).start()
    context = browser.new_context(viewport={"width": 1300, "height": 800})
    try:
        page = context.new_page()
        messages: list[str] = []
        page.on("console", lambda m: messages.append(m.text))
        page.on("pageerror", lambda e: messages.append(str(e)))
        page.goto(server.url)
        page.wait_for_selector("#cp-ly2")
        page.locator("#cp-ly2").click(modifiers=["Alt"])
        page.wait_for_selector("rect#cp-ly2")  # redrawn frozen, from the server's answer
        page.wait_for_selector("#face path")
        assert not [m for m in messages if "Content Security Policy" in m or "Error" in m], \
            messages
    finally:
        context.close()
        server.stop()


def test_a_failed_move_puts_the_point_back(run: Running, monkeypatch: pytest.MonkeyPatch) -> None:
    """The page never keeps a position the session did not take."""
    from fesinc.errors import DeadEndError

    def dead_end(*args: object, **kwargs: object) -> None:
        raise DeadEndError("the strategy reached an empty domain", variable="ly2.t",
                           backend="interval")

    monkeypatch.setattr(run.server.editor.session, "move", dead_end)
    page = run.page
    x, y = run.cp_xy("ly2")
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 6):
        page.mouse.move(x + 15 * k, y)
    assert run.cp_xy("ly2")[0] > x + 20
    run.do(page.mouse.up)
    back = run.cp_xy("ly2")
    assert abs(back[0] - x) < 0.5 and abs(back[1] - y) < 0.5
    assert "empty domain" in page.locator("#status").inner_text()
    assert not run.state()["dirty"]


def test_the_face_follows_the_playhead(browser: Any, tmp_path: Path) -> None:
    doc = {
        "fesinc": 1, "name": "jaw", "duration": 2,
        "parameters": [{"name": "open_jaw", "range": [0, 1]},
                       {"name": "mouth_l_y", "range": [-1, 1]},
                       {"name": "tongue_out", "range": [0, 1]}],
        "control_points": [
            {"id": "j0", "parameter": "open_jaw", "t": 0, "v": 0},
            {"id": "j1", "parameter": "open_jaw", "t": 1, "v": 1},
            {"id": "m0", "parameter": "mouth_l_y", "t": 0, "v": 0},
            {"id": "m1", "parameter": "mouth_l_y", "t": 1, "v": 0.8},
            {"id": "k0", "parameter": "tongue_out", "t": 0, "v": 0.25}],
    }
    path = tmp_path / "jaw.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    run = Running(browser, path)
    try:
        page = run.page
        shapes = "() => [...document.querySelectorAll('#face path')].map(p => p.getAttribute('d'))"
        page.evaluate("window.fesincEditor.setPlayhead(0)")
        closed = page.evaluate(shapes)
        page.evaluate("window.fesincEditor.setPlayhead(1)")
        opened = page.evaluate(shapes)
        assert closed[0] != opened[0], "the chin drops with open_jaw"
        assert sum(a != b for a, b in zip(closed, opened, strict=True)) >= 3  # chin, lips
        assert "tongue_out = 0.25" in page.locator("#others").inner_text()
        assert "open_jaw" not in page.locator("#others").inner_text()
        assert run.errors == []
    finally:
        run.close()


def test_panels_drive_the_session(run: Running) -> None:
    page = run.page
    # edit an interval in place: too tight is refused, the list keeps the old sentence
    hold = page.locator('#constraints li[data-constraint="hold"]')
    hold.locator(".edit-btn").click()
    hold.locator("input.lo").fill("3.5")
    run.do(lambda: hold.locator("button.ok").click())
    assert page.locator("#conflict-banner").is_visible()
    assert "lasts 0.5 s or more" in page.locator('li[data-constraint="hold"]').inner_text()
    # a loose one is taken
    hold = page.locator('#constraints li[data-constraint="hold"]')
    hold.locator(".edit-btn").click()
    hold.locator("input.lo").fill("0.6")
    run.do(lambda: hold.locator("button.ok").click())
    assert "lasts 0.6 s or more" in page.locator('li[data-constraint="hold"]').inner_text()
    assert not page.locator("#conflict-banner").is_visible()
    # delete a constraint
    run.do(lambda: page.locator('li[data-constraint="rise"] .del-btn').click())
    assert page.locator('li[data-constraint="rise"]').count() == 0
    # strategy and backend
    run.do(lambda: page.select_option("#value", "middle"))
    assert run.state()["strategy"]["value"] == "middle"
    usable = [b["name"] for b in run.state()["backends"] if b["usable"]]
    other = next(n for n in usable if n != run.state()["domains"]["backend"])
    run.do(lambda: page.select_option("#backend", other))
    assert run.state()["domains"]["backend"] == other
    # a block at the playhead
    page.evaluate("window.fesincEditor.setPlayhead(3)")
    page.select_option("#block", "blink")
    run.do(lambda: page.click("#insert-block"))
    inst = run.state()["instances"]
    assert len(inst) == 1 and inst[0]["block"] == "blink" and inst[0]["at"] == 3
    assert page.locator(".block-span").count() == 1
    # undo with the button, redo with the keyboard
    run.do(lambda: page.click("#undo"))
    assert run.state()["instances"] == []
    page.locator("#score").click(position={"x": 5, "y": 5})
    run.do(lambda: page.keyboard.press("Control+Shift+z"))
    assert len(run.state()["instances"]) == 1


def test_two_tabs_stay_in_step(run: Running) -> None:
    other = run.context.new_page()
    other.goto(run.server.url)
    other.wait_for_selector("#cp-ly2")
    run.do(lambda: run.page.locator("#cp-ly2").click(modifiers=["Alt"]))
    other.wait_for_selector("rect#cp-ly2")  # the other tab redraws from the server by itself
    other.close()
