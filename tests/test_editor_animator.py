"""The editor as an animator uses it (issue 14), in real headless Chromium with real mouse
and keyboard events: double-click, box select, a group move clamped at the group's domain
end, a retiming refused, copy/paste, a block that shifts to fit, solo, the ruler that stays
in view, the face of each character, "why here?", keymaps, audio scrubbing; and the
page-side timings of a drag on the example and on a 1000-point scene (printed)."""

from __future__ import annotations

import contextlib
import json
import math
import shutil
import statistics
import struct
import wave
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

import fesinc
from fesinc.editor.server import Editor, LocalServer
from fesinc.io.jsonformat import save
from fesinc.testing.scenes import generate_scene
from tests.test_editor_browser import CHROMIUM, EXAMPLES, Running, browser  # noqa: F401

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed")


@pytest.fixture
def scene(browser: Any, tmp_path: Path) -> Iterator[Running]:  # noqa: F811
    path = tmp_path / "scene.json"
    shutil.copy(EXAMPLES / "scene.json", path)
    running = Running(browser, path, width=1600, height=960)
    try:
        yield running
        assert running.errors == []
    finally:
        running.close()


@pytest.fixture
def smile(browser: Any, tmp_path: Path) -> Iterator[Running]:  # noqa: F811
    path = tmp_path / "smile.json"
    shutil.copy(EXAMPLES / "smile.json", path)
    running = Running(browser, path)
    try:
        yield running
        assert running.errors == []
    finally:
        running.close()


def cp(st: dict[str, Any], cid: str) -> dict[str, Any]:
    return next(c for c in st["cps"] if c["id"] == cid)


def lane_point(run: Running, lane: str, t: float, frac: float) -> tuple[float, float]:
    """Screen position of time t, frac of the way down lane ``lane`` (from its top)."""
    y = run.page.evaluate("""([lane, frac]) => {
        const bg = document.querySelector(`#score [data-lane="${lane}"]`).getBoundingClientRect();
        return bg.y + frac * bg.height;
    }""", [lane, frac])
    x = run.page.evaluate("""t => {  // from two drawn points at different times
        const cps = window.fesincEditor.state().cps;
        const a = cps[0], b = cps.find((c) => c.t !== a.t);
        const ra = document.getElementById(`cp-${a.id}`).getBoundingClientRect();
        const rb = document.getElementById(`cp-${b.id}`).getBoundingClientRect();
        const xa = ra.x + ra.width / 2, xb = rb.x + rb.width / 2;
        return xa + (t - a.t) * (xb - xa) / (b.t - a.t);
    }""", t)
    return float(x), float(y)


def test_a_real_double_click_on_a_lane_adds_a_point(smile: Running) -> None:
    run, page = smile, smile.page
    before = run.state()
    x, y = lane_point(run, "mouth_l_y", 3.0, 0.5)
    run.do(lambda: page.mouse.dblclick(x, y))
    after = run.state()
    new = [c for c in after["cps"] if c["id"] not in {c["id"] for c in before["cps"]}]
    assert len(new) == 1 and new[0]["parameter"] == "mouth_l_y", new
    assert abs(new[0]["t"] - 3.0) < 0.05
    assert page.evaluate("window.fesincEditor.selection()") == [new[0]["id"]]
    assert "added" in page.locator("#status").inner_text()


def test_box_select_then_a_group_move_stops_at_the_group_domain_end(scene: Running) -> None:
    run, page = scene, scene.page
    page.evaluate("window.fesincEditor.zoomTo(0, 3)")
    # Shift-drag on the background around s1_ly1 and s1_ly2 (mouth_l_y's attack and hold)
    a, b = run.cp_xy("s1_ly1"), run.cp_xy("s1_ly2")
    page.keyboard.down("Shift")
    page.mouse.move(a[0] - 8, min(a[1], b[1]) - 8)
    page.mouse.down()
    page.mouse.move((a[0] + b[0]) / 2, max(a[1], b[1]))
    page.mouse.move(b[0] + 8, max(a[1], b[1]) + 8)
    page.mouse.up()
    page.keyboard.up("Shift")
    chosen = page.evaluate("window.fesincEditor.selection()")
    assert {"s1_ly1", "s1_ly2"} <= set(chosen), chosen
    assert all(cp(run.state(), c)["parameter"] == "mouth_l_y" for c in chosen)
    # Ctrl-click adds one more key on another lane
    page.locator("#cp-s1_ry1").click(modifiers=["Control"])
    chosen = page.evaluate("window.fesincEditor.selection()")
    assert "s1_ry1" in chosen
    before = run.state()
    group = sorted(chosen)
    _, hi = run.server.editor.session.group_domain([f"{c}.t" for c in group])
    assert hi is not None
    # drag one of them far to the right: all move together and stop at the group's end
    x, y = run.cp_xy("s1_ly1")
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 16):
        page.mouse.move(x + 30 * k, y + 1)
        if k == 1:
            page.wait_for_function("window.fesincEditor.previewSettled()")
    assert "group domain end" in (page.locator("#group-tip").text_content() or "")
    run.do(page.mouse.up)
    after = run.state()
    for c in group:
        assert Fraction(cp(after, c)["t_text"]) == Fraction(cp(before, c)["t_text"]) + hi, c
    assert "(the group's domain end)" in page.locator("#status").inner_text()
    assert run.server.editor.session.history[-1] == f"move {len(group)} coordinates"
    # why there: the constraints that stop the group, from the proof of its domain's end
    page.wait_for_function("document.body.dataset.why !== undefined")
    text = page.locator("#why-box").inner_text()
    assert f"the {len(group)} selected keys cannot move later together because:" in text, text
    origins = page.evaluate(
        "[...document.querySelectorAll('#why-box li')].map(l => l.dataset.origin)")
    assert origins and not any(o.startswith("group:") for o in origins)


def test_retiming_that_breaks_a_constraint_is_refused(scene: Running) -> None:
    run, page = scene, scene.page
    page.evaluate("window.fesincEditor.zoomTo(0, 3)")
    page.locator("#cp-s1_ly1").click()
    page.locator("#cp-s1_ly2").click(modifiers=["Shift"])
    assert page.locator("#selection-panel").is_visible()
    before = run.state()
    page.fill("#scale-factor", "0.3")  # the hold would last 0.33 s
    run.do(lambda: page.click("#scale-times"))
    assert "Refused" in page.locator("#status").inner_text()
    assert page.locator("#conflict-banner").is_visible()
    assert page.locator('#constraints li.conflict[data-constraint="s1_hold"]').count() == 1
    assert page.locator(".halo").count() >= 1
    assert run.state()["cps"] == before["cps"] and not run.state()["can_undo"]
    # a gentle one is taken: the ratios inside the selection are kept
    page.fill("#scale-factor", "1.1")
    run.do(lambda: page.click("#scale-times"))
    after = run.state()
    t1, t2 = (Fraction(cp(before, c)["t_text"]) for c in ("s1_ly1", "s1_ly2"))
    assert Fraction(cp(after, "s1_ly2")["t_text"]) == t1 + Fraction(11, 10) * (t2 - t1)
    # about the playhead instead: the key there stays put
    anchor = cp(after, "s1_ly2")["t_text"]
    page.evaluate(f"window.fesincEditor.setPlayhead({float(Fraction(anchor))})")
    page.select_option("#scale-anchor", "playhead")
    page.fill("#scale-factor", "0.9")
    run.do(lambda: page.click("#scale-times"))
    again = run.state()
    assert cp(again, "s1_ly2")["t_text"] == anchor
    assert Fraction(cp(again, "s1_ly1")["t_text"]) == \
        Fraction(anchor) + Fraction(9, 10) * (t1 - Fraction(anchor))


def test_copy_and_paste_keys_at_the_playhead(smile: Running) -> None:
    run, page = smile, smile.page
    page.locator("#cp-ly1").click()
    page.locator("#cp-ly2").click(modifiers=["Shift"])
    page.keyboard.press("Control+c")
    page.evaluate("window.fesincEditor.setPlayhead(2.8)")
    before = {c["id"] for c in run.state()["cps"]}
    run.do(lambda: page.keyboard.press("Control+v"))
    st = run.state()
    new = sorted((c for c in st["cps"] if c["id"] not in before), key=lambda c: c["t"])
    assert [c["parameter"] for c in new] == ["mouth_l_y", "mouth_l_y"]
    ly1, ly2 = cp(st, "ly1"), cp(st, "ly2")
    assert Fraction(new[0]["t_text"]) == Fraction("2.8")
    assert Fraction(new[1]["t_text"]) - Fraction(new[0]["t_text"]) == \
        Fraction(ly2["t_text"]) - Fraction(ly1["t_text"])
    assert [new[0]["v_text"], new[1]["v_text"]] == [ly1["v_text"], ly2["v_text"]]
    assert sorted(page.evaluate("window.fesincEditor.selection()")) == sorted(c["id"] for c in new)
    assert run.server.editor.session.history[-1] == "add 2 points"


def test_a_block_that_collides_is_shifted_and_says_so(scene: Running) -> None:
    run, page = scene, scene.page
    page.evaluate("window.fesincEditor.setPlayhead(4.2)")
    page.select_option("#block", "smile")
    run.do(lambda: page.click("#insert-block"))
    text = page.locator("#status").inner_text()
    assert "inserted smile1 at 4.24 s" in text and "nearest start that fits" in text, text
    assert page.locator("#status").evaluate("e => e.scrollHeight <= e.clientHeight + 1"), \
        "the whole message is readable"
    inst = run.state()["instances"][-1]
    assert inst["block"] == "smile" and inst["at"] == pytest.approx(4.24)
    # duplicate it at the playhead, then select the copy's keys
    page.evaluate("window.fesincEditor.setPlayhead(7.5)")
    run.do(lambda: page.locator('[data-duplicate-instance="smile1"]').click())
    copy = run.state()["instances"][-1]
    assert copy["block"] == "smile" and copy["name"] != "smile1"
    assert abs(copy["at"] - 7.5) < 0.5
    page.locator(f'[data-select-instance="{copy["name"]}"]').click()
    assert page.evaluate("window.fesincEditor.selection()") == sorted(copy["cps"])


def test_solo_hide_and_lock_lanes(smile: Running) -> None:
    run, page = smile, smile.page
    lanes = len(run.state()["parameters"])
    assert page.locator("#score .lane-bg").count() == lanes
    page.locator('[data-solo="mouth_l_y"]').click()
    assert page.locator("#score .lane-bg").count() == 1
    assert page.locator("#cp-ly1").count() == 1 and page.locator("#cp-ry1").count() == 0
    page.locator('[data-solo="mouth_l_y"]').click()
    assert page.locator("#score .lane-bg").count() == lanes
    page.locator('[data-hide="mouth_r_y"]').click()
    assert page.locator("#cp-ry1").count() == 0
    assert "1 hidden" in page.locator("#lanes-hidden").inner_text()
    page.click("#lanes-hidden")
    assert page.locator("#cp-ry1").count() == 1
    # a locked lane's points cannot be dragged
    page.locator('[data-lock="mouth_l_y"]').click()
    x, y = run.cp_xy("ly1")
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 40, y - 40)
    page.mouse.up()
    assert cp(run.state(), "ly1")["t_text"] == "0.9"
    assert "locked" in page.locator("#status").inner_text()
    # the lane filter
    page.locator('[data-lock="mouth_l_y"]').click()
    page.fill("#lane-filter", "mouth_r")
    assert page.locator("#score .lane-bg").count() == 2


def test_why_here_names_the_constraints_that_stop_a_drag(smile: Running) -> None:
    run, page = smile, smile.page
    x, y = run.cp_xy("ly1")
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 12):
        page.mouse.move(x, y - 20 * k)
    run.do(page.mouse.up)
    page.wait_for_function("document.body.dataset.why !== undefined")
    box = page.locator("#why-box")
    assert box.is_visible()
    text = box.inner_text()
    assert "cannot go higher because" in text, text
    assert page.locator("#why-box li").count() >= 1
    origins = page.evaluate(
        "[...document.querySelectorAll('#why-box li')].map(l => l.dataset.origin)")
    model = run.server.editor.session.model
    assert tuple(origins) == fesinc.domains(model, "lp", certify=True).why("ly1.v", "hi")
    assert page.locator(".halo.why").count() >= 1
    page.click("#why-close")
    assert not box.is_visible()


def test_keymap_presets_and_the_help_overlay(scene: Running) -> None:
    run, page = scene, scene.page
    page.locator("#cp-s1_ly2").click()
    page.mouse.move(5, 5)
    # default: F freezes
    run.do(lambda: page.keyboard.press("f"))
    assert cp(run.state(), "s1_ly2")["frozen_t"]
    run.do(lambda: page.keyboard.press("Control+z"))
    # Maya: F frames the selection (the ruler's labels change), arrows step frames
    page.select_option("#keymap", "maya")
    labels = page.locator("#ruler .ruler-text").all_inner_texts()
    page.keyboard.press("f")
    assert page.locator("#ruler .ruler-text").all_inner_texts() != labels
    assert not cp(run.state(), "s1_ly2")["frozen_t"]
    page.evaluate("window.fesincEditor.setPlayhead(1)")
    page.keyboard.press("ArrowRight")
    assert page.evaluate("window.fesincEditor.playhead()") == pytest.approx(1 + 1 / 25)
    # K keys the selected key's lane at the playhead, on its curve (default keys);
    # Ctrl+D duplicates the selection at the playhead
    page.select_option("#keymap", "default")
    page.locator("#cp-s1_ly2").click()
    page.evaluate("window.fesincEditor.setPlayhead(2.2)")
    run.do(lambda: page.keyboard.press("k"))
    keyed = cp(run.state(), page.evaluate("window.fesincEditor.selection()")[0])
    assert keyed["parameter"] == "mouth_l_y" and keyed["t_text"] == "2.2"
    page.locator("#cp-s1_ly2").click()
    page.evaluate("window.fesincEditor.setPlayhead(8)")
    n = len(run.state()["cps"])
    run.do(lambda: page.keyboard.press("Control+d"))
    assert len(run.state()["cps"]) == n + 1
    page.select_option("#keymap", "maya")
    page.keyboard.press("?")
    overlay = page.locator("#help-overlay")
    assert overlay.is_visible() and "maya" in overlay.inner_text()
    assert "frame the selection" in overlay.inner_text()
    page.keyboard.press("Escape")
    assert not overlay.is_visible()


def test_the_ruler_stays_in_view_and_each_character_has_a_face(browser: Any,  # noqa: F811
                                                               tmp_path: Path) -> None:
    path = tmp_path / "big.json"
    save(generate_scene(1000, seed=3), path)
    run = Running(browser, path, width=1600, height=960)
    page = run.page
    try:
        ruler = run.box("#ruler")
        page.locator("#score-scroll").evaluate("e => { e.scrollTop = 1500; }")
        page.wait_for_timeout(50)
        assert run.box("#ruler") == ruler, "the ruler does not scroll with the lanes"
        run.page.mouse.click(ruler["x"] + ruler["width"] * 0.6, ruler["y"] + 10)
        t = page.evaluate("window.fesincEditor.playhead()")
        assert 0 < t < run.state()["duration"]
        line = run.box("#playhead")
        scroll = run.box("#score-scroll")
        assert line["y"] <= scroll["y"]
        assert line["y"] + line["height"] >= scroll["y"] + scroll["height"]
        # parameters c0_mouth_l_y ... are character c0's face
        options = page.locator("#character option").all_inner_texts()
        assert options[:3] == ["c0", "c1", "c2"] and page.locator("#character").is_visible()
        assert "c0_mouth_l_y" not in page.locator("#others").inner_text()
        shapes = "() => [...document.querySelectorAll('#face path')].map(p => p.getAttribute('d'))"
        seen = set()
        for k in range(8):
            page.evaluate(f"window.fesincEditor.setPlayhead({k * 2.5})")
            seen.add(tuple(page.evaluate(shapes)))
        assert len(seen) > 2, "the face moves with c0's curves"
        page.select_option("#character", "c1")
        assert "c1" in (page.locator("#face text").text_content() or "")
        assert run.errors == []
    finally:
        run.close()


@contextlib.contextmanager
def strict_page(browser: Any, editor: Editor) -> Iterator[tuple[Any, list[str]]]:  # noqa: F811
    """A page on ``editor`` under its own Content-Security-Policy (no Playwright bypass),
    with the script errors and console errors it logs."""
    server = LocalServer(editor).start()
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    errors: list[str] = []
    try:
        page = context.new_page()
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.goto(server.url)
        yield page, errors
    finally:
        context.close()
        server.stop()


def write_wav(path: Path, seconds: float, rate: int = 8000) -> None:
    """A mono 16-bit WAV: silence, then a 440 Hz tone from 1 s to 2 s."""
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        frames = bytearray()
        for i in range(int(seconds * rate)):
            t = i / rate
            v = int(12000 * math.sin(2 * math.pi * 440 * t)) if 1 <= t < 2 else 0
            frames += struct.pack("<h", v)
        w.writeframes(bytes(frames))


@pytest.mark.parametrize("source", ["--audio", "audio field"])
def test_audio_waveform_and_scrubbing_in_sync(browser: Any, tmp_path: Path,  # noqa: F811
                                              source: str) -> None:
    path = tmp_path / "smile.json"
    take = tmp_path / "sound" / "take.wav"
    take.parent.mkdir()
    write_wav(take, 4)
    if source == "--audio":
        shutil.copy(EXAMPLES / "smile.json", path)
        editor = Editor.open(path, audio=take)
    else:  # the file names its take (relative to itself) and no --audio is given
        doc = json.loads((EXAMPLES / "smile.json").read_text(encoding="utf-8"))
        path.write_text(json.dumps({**doc, "audio": "sound/take.wav"}), encoding="utf-8")
        editor = Editor.open(path)
    with strict_page(browser, editor) as (page, errors):
        page.wait_for_selector("#waveform")
        assert page.evaluate("document.body.dataset.audio") == "ready"
        assert "take.wav" in page.locator("#audio-name").inner_text()
        d = page.locator("#waveform").get_attribute("d") or ""
        assert d.count("M") > 100
        # silence draws flat strokes, the tone tall ones
        ruler = page.locator("#ruler").bounding_box()
        assert ruler is not None
        page.mouse.move(ruler["x"] + 300, ruler["y"] + 10)
        page.mouse.down()
        for k in range(1, 6):
            page.mouse.move(ruler["x"] + 300 + 40 * k, ruler["y"] + 10)
        page.mouse.up()
        t = page.evaluate("window.fesincEditor.playhead()")
        heard = page.evaluate("document.getElementById('audio').currentTime")
        assert t > 0 and abs(heard - t) < 1e-3, (t, heard)
        page.evaluate("window.fesincEditor.setPlayhead(1.5)")
        assert abs(page.evaluate("document.getElementById('audio').currentTime") - 1.5) < 1e-3
        # playback: the sound plays and the playhead follows it
        page.click("#play")
        page.wait_for_timeout(500)
        # read right after an animation frame (the page's own frame callback runs first)
        playing = page.evaluate("new Promise(r => requestAnimationFrame(() => r(["
                                "document.getElementById('audio').paused, "
                                "document.getElementById('audio').currentTime, "
                                "window.fesincEditor.playhead()])))")
        page.click("#play")
        assert playing[0] is False and playing[1] > 1.5, playing
        # the playhead follows the sound: it moved past where playing began and lags the
        # audio clock by no more than a few frames (frames come late on a loaded machine:
        # 0.18 s was seen in CI, so the bound is 0.5 s; it never runs ahead)
        assert playing[2] > 1.5 and -1e-3 <= playing[1] - playing[2] < 0.5, playing
        assert page.evaluate("document.getElementById('audio').paused")
        assert errors == []


def drag_timings(run: Running, point: str, moves: int = 12) -> tuple[float, float]:
    page = run.page
    page.evaluate("window.fesincEditor.timings().feedback.length = 0")
    page.evaluate("window.fesincEditor.timings().redraw.length = 0")
    x, y = run.cp_xy(point)
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, moves + 1):
        page.mouse.move(x + 3 * k, y - 2 * k)
    run.do(page.mouse.up)
    t = page.evaluate("window.fesincEditor.timings()")
    return statistics.median(t["feedback"]), t["redraw"][-1]


@pytest.mark.parametrize("which", ["example", "1000 points"])
def test_page_side_timings_of_a_drag(browser: Any, tmp_path: Path, which: str,  # noqa: F811
                                     capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "scene.json"
    if which == "example":
        shutil.copy(EXAMPLES / "scene.json", path)
    else:
        save(generate_scene(1000, seed=3), path)
    run = Running(browser, path, width=1600, height=960)
    try:
        point = "s1_ly2" if which == "example" else run.state()["cps"][5]["id"]
        feedback, redraw = drag_timings(run, point)
        render = run.page.evaluate("window.fesincEditor.lastRender()")
        with capsys.disabled():
            print(f"\n[editor timings] {which}: drag feedback median {feedback:.1f} ms, "
                  f"release -> redrawn {redraw:.0f} ms, one full redraw {render:.1f} ms")
        assert feedback < 1000 and redraw < 20000
        assert run.errors == []
    finally:
        run.close()


def test_a_rhubarb_track_imported_in_the_editor(smile: Running, tmp_path: Path) -> None:
    run, page = smile, smile.page
    track = tmp_path / "take.tsv"
    track.write_text("0.00\tX\n0.40\tD\n0.70\tF\n1.10\tA\n1.30\tX\n2.00\tX\n", encoding="utf-8")
    run.do(lambda: page.set_input_files("#lipsync-file", str(track)))
    assert "imported take.tsv: 5 mouth cues" in page.locator("#status").inner_text()
    st = run.state()
    assert [i["block"] for i in st["instances"]] == [f"viseme_{s}" for s in "XDFAX"]
    assert page.locator(".block-span").count() == 5
    assert page.locator('[data-lane="open_jaw"]').count() == 1
    # the jaw opens on D in the preview
    page.evaluate("window.fesincEditor.setPlayhead(0.5)")
    jaw = page.evaluate("document.querySelector('[data-value=\"open_jaw\"]').textContent")
    assert jaw == "= 0.75"
    # select an instance, then undo the whole import at once
    page.locator('[data-select-instance="D2"]').click()
    assert len(page.evaluate("window.fesincEditor.selection()")) == 10
    run.do(lambda: page.click("#undo"))
    assert run.state()["instances"] == []


def test_graph_editor_view_zoom_normalize_ticks_range_and_steps(smile: Running) -> None:
    run, page = smile, smile.page
    assert (page.locator("#ruler .frame-text").first.text_content() or "").startswith("f")
    assert page.locator("#score .value-tick").count() >= 2 * len(run.state()["parameters"])
    # Alt+wheel over a lane zooms its value axis only
    x, y = run.cp_xy("ly1")
    other = run.cp_xy("ry1")
    page.mouse.move(x + 30, y - 30)  # zoomed about the value under the pointer
    page.keyboard.down("Alt")
    page.mouse.wheel(0, -300)
    page.keyboard.up("Alt")
    page.wait_for_selector('[data-unzoom="mouth_l_y"]')
    assert run.cp_xy("ly1")[1] != pytest.approx(y, abs=0.5)
    assert run.cp_xy("ry1") == pytest.approx(other, abs=0.01)
    page.locator('[data-unzoom="mouth_l_y"]').click()
    assert run.cp_xy("ly1")[1] == pytest.approx(y, abs=0.01)
    # normalize: each lane fitted to its keys (the lowest and highest keys near the edges)
    page.check("#normalize")
    ys = [run.cp_xy(c)[1] for c in ("ly0", "ly1", "ly2", "ly3")]
    lane = run.box('#score [data-lane="mouth_l_y"]')
    assert max(ys) - min(ys) > 0.6 * lane["height"]
    page.uncheck("#normalize")
    # frame steps, a playback range, speed
    page.evaluate("window.fesincEditor.setPlayhead(1)")
    page.click("#next-frame")
    assert page.evaluate("window.fesincEditor.playhead()") == pytest.approx(1.04)
    page.click("#range-in")
    page.evaluate("window.fesincEditor.setPlayhead(1.5)")
    page.click("#range-out")
    assert page.locator("#play-range").count() == 1
    page.select_option("#speed", "2")
    page.evaluate("window.fesincEditor.setPlayhead(1.04)")
    page.click("#play")
    seen = []
    for _ in range(12):
        page.wait_for_timeout(60)
        seen.append(page.evaluate("window.fesincEditor.playhead()"))
    page.click("#play")
    assert all(1.04 - 1e-9 <= t <= 1.5 + 1e-9 for t in seen), seen
    assert len(set(seen)) > 3, "it plays"


def test_an_optional_3d_face_follows_the_curves(browser: Any, tmp_path: Path) -> None:  # noqa: F811
    """A GLB whose morph targets are named like the parameters (fesinc's own placeholder
    export), shown with the vendored three.js under the page's CSP."""
    from typer.testing import CliRunner

    from fesinc.cli import app

    path = tmp_path / "smile.json"
    shutil.copy(EXAMPLES / "smile.json", path)
    glb = tmp_path / "face.glb"
    result = CliRunner().invoke(app, ["export", str(path), "-o", str(glb)])
    assert result.exit_code == 0, result.output
    with strict_page(browser, Editor.open(path, face_model=glb)) as (page, errors):
        page.wait_for_selector("#view3d-row:not([hidden])")
        assert page.locator("#face3d").is_hidden() and page.locator("#face").is_visible()
        page.check("#view3d")
        page.wait_for_selector("body[data-face3d]", state="attached")
        assert page.evaluate("document.body.dataset.face3d") == "ready", \
            page.locator("#face3d-note").inner_text()
        assert "4 morph targets" in page.locator("#face3d-note").inner_text()
        assert page.locator("#face").is_hidden()
        shots = []
        for t in (0.0, 1.2):
            page.evaluate(f"window.fesincEditor.setPlayhead({t})")
            w = page.evaluate("window.fesincEditor.morphs()")
            st = page.evaluate("window.fesincEditor.state()")
            ly = next(p for p in st["parameters"] if p["name"] == "mouth_l_y")
            v = page.evaluate("document.querySelector('[data-value=\"mouth_l_y\"]').textContent")
            assert set(w) == {"mouth_l_x", "mouth_l_y", "mouth_r_x", "mouth_r_y"}
            assert w["mouth_l_y"] == pytest.approx(float(v.removeprefix("= ")) / ly["hi"],
                                                   abs=1e-3)
            shots.append(page.evaluate("document.getElementById('face3d').toDataURL()"))
        assert shots[0] != shots[1], "the mesh deforms with the curves"
        assert errors == []


def test_a_group_moved_in_value_stops_at_its_value_domain_end(scene: Running) -> None:
    run, page = scene, scene.page
    page.evaluate("window.fesincEditor.zoomTo(0, 3)")
    page.locator("#cp-s1_ly2").click()
    page.locator("#cp-s1_ry2").click(modifiers=["Control"])
    group = ["s1_ly2", "s1_ry2"]
    _, hi = run.server.editor.session.group_domain([f"{c}.v" for c in group])
    assert hi is not None
    before = run.state()
    x, y = run.cp_xy("s1_ly2")
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 12):
        page.mouse.move(x + 1, y - 25 * k)
        if k == 1:
            page.wait_for_function("window.fesincEditor.previewSettled()")
    assert "Δv" in (page.locator("#group-tip").text_content() or "")
    assert page.locator("#group-domain").count() == 1
    run.do(page.mouse.up)
    after = run.state()
    for c in group:
        assert Fraction(cp(after, c)["v_text"]) == Fraction(cp(before, c)["v_text"]) + hi, c
        assert cp(after, c)["t_text"] == cp(before, c)["t_text"], "a value move keeps times"
