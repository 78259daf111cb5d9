"""The editor's server: token, Host and Origin checks, every API operation, recovery, save as."""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest
from starlette.testclient import TestClient

import fesinc
from fesinc.editor.server import MAX_BODY, Editor, create_app, recovery_path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PORT = 48123
TOKEN = "test-token-123"
BASE = f"http://127.0.0.1:{PORT}"


@pytest.fixture
def smile(tmp_path: Path) -> Path:
    target = tmp_path / "smile.json"
    shutil.copy(EXAMPLES / "smile.json", target)
    return target


def client_for(editor: Editor, base: str = BASE) -> TestClient:
    return TestClient(create_app(editor, token=TOKEN, port=PORT), base_url=base)


@pytest.fixture
def client(smile: Path) -> Iterator[TestClient]:
    with client_for(Editor.open(smile)) as c:
        yield c


def call(c: TestClient, op: str, **body: Any) -> tuple[int, dict[str, Any]]:
    r = c.post(f"/api/{op}", json=body, headers={"X-Fesinc-Token": TOKEN})
    return r.status_code, r.json()


def state(c: TestClient) -> dict[str, Any]:
    r = c.get("/api/state", headers={"X-Fesinc-Token": TOKEN})
    assert r.status_code == 200
    data: dict[str, Any] = r.json()
    return data


def same(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Two states equal apart from the operation counter."""
    strip = {"version"}
    return {k: v for k, v in a.items() if k not in strip} == \
        {k: v for k, v in b.items() if k not in strip}


# --- security -----------------------------------------------------------------------------------

def test_api_needs_the_token(client: TestClient) -> None:
    assert client.get("/api/state").status_code == 403
    assert client.get("/api/state", headers={"X-Fesinc-Token": "wrong"}).status_code == 403
    assert client.post("/api/undo", json={}).status_code == 403
    assert client.get("/api/state", headers={"X-Fesinc-Token": TOKEN}).status_code == 200
    assert client.get(f"/api/state?token={TOKEN}").status_code == 200
    assert client.get("/").status_code == 403
    page = client.get(f"/?token={TOKEN}")
    assert page.status_code == 200 and "app.js" in page.text
    assert "frame-ancestors 'none'" in page.headers["content-security-policy"]


def test_a_refused_call_changes_nothing(client: TestClient) -> None:
    before = state(client)
    r = client.post("/api/move", json={"cp": "ly1", "v": "0.7"})
    assert r.status_code == 403
    assert same(state(client), before)


@pytest.mark.parametrize("host", ["evil.example", f"evil.example:{PORT}", "127.0.0.1",
                                  f"127.0.0.1:{PORT + 1}", f"localhost.evil:{PORT}",
                                  f"[::1]:{PORT}"])
def test_foreign_host_is_refused(client: TestClient, host: str) -> None:
    r = client.get(f"/api/state?token={TOKEN}", headers={"Host": host})
    assert r.status_code == 403
    assert "Host" in r.text


@pytest.mark.parametrize("host", [f"127.0.0.1:{PORT}", f"localhost:{PORT}"])
def test_own_host_is_accepted(client: TestClient, host: str) -> None:
    r = client.get(f"/api/state?token={TOKEN}", headers={"Host": host})
    assert r.status_code == 200


@pytest.mark.parametrize("origin", ["http://evil.example", f"http://127.0.0.1:{PORT + 1}",
                                    f"https://127.0.0.1:{PORT}", "null"])
def test_foreign_origin_is_refused(client: TestClient, origin: str) -> None:
    before = state(client)
    r = client.post("/api/move", json={"cp": "ly1", "v": "0.7"},
                    headers={"X-Fesinc-Token": TOKEN, "Origin": origin})
    assert r.status_code == 403 and "Origin" in r.text
    assert same(state(client), before)


def test_own_origin_is_accepted(client: TestClient) -> None:
    for origin in (f"http://127.0.0.1:{PORT}", f"http://localhost:{PORT}"):
        r = client.get("/api/state", headers={"X-Fesinc-Token": TOKEN, "Origin": origin})
        assert r.status_code == 200


def test_polling_is_cheap_until_the_state_changes(client: TestClient) -> None:
    v = state(client)["version"]
    r = client.get(f"/api/state?since={v}", headers={"X-Fesinc-Token": TOKEN})
    assert r.json() == {"version": v, "unchanged": True}
    call(client, "move", cp="ly1", v="0.5")
    r = client.get(f"/api/state?since={v}", headers={"X-Fesinc-Token": TOKEN})
    d = r.json()["delta"]  # what changed since the version the poller holds
    assert (d["base"], d["version"]) == (v, v + 1)
    assert [c["id"] for c in d["changes"]["sub"]["cps"]["changed"]] == ["ly1", "ry1"]
    r = client.get("/api/state?since=-1", headers={"X-Fesinc-Token": TOKEN})
    assert r.json()["version"] == v + 1 and "cps" in r.json()  # unknown version: all of it
    assert client.get(f"/api/state?since={v}").status_code == 403


def test_static_files_are_served(client: TestClient) -> None:
    for name in ("app.js", "style.css", "index.html"):
        assert client.get(f"/static/{name}").status_code == 200


# --- the state --------------------------------------------------------------------------------

def test_state_describes_the_session(client: TestClient, smile: Path) -> None:
    s = state(client)
    model = fesinc.load(smile)
    assert s["file"] == "smile.json" and not s["dirty"] and not s["can_undo"]
    assert [p["name"] for p in s["parameters"]] == [p.name for p in model.parameters]
    assert {c["id"] for c in s["cps"]} == set(model.cp)
    texts = {c["id"]: c["text"] for c in s["constraints"]}
    assert texts["hold"] == model.constraint["hold"].describe()
    assert set(s["domains"]["bounds"]) == set(model.variables)
    b = s["domains"]["bounds"]["ly1.v"]
    lo_text, hi_text = b["lo_text"], b["hi_text"]
    assert Fraction(lo_text) <= Fraction("0.6") <= Fraction(hi_text)
    assert s["orders"] and s["values"] and s["backends"]


# --- operations ---------------------------------------------------------------------------------

def test_move_is_clamped_to_the_domain_and_the_rest_re_solved(client: TestClient,
                                                               smile: Path) -> None:
    s = state(client)
    hi_text = s["domains"]["bounds"]["ly1.v"]["hi_text"]
    status, out = call(client, "move", cp="ly1", v="1")
    assert status == 200
    assert out["move"]["applied"]["ly1.v"] == float(Fraction(hi_text))
    ly1 = next(c for c in out["state"]["cps"] if c["id"] == "ly1")
    assert Fraction(ly1["v_text"]) == Fraction(hi_text)
    assert out["state"]["dirty"] and out["state"]["can_undo"]
    assert call(client, "save")[0] == 200
    report = fesinc.check(fesinc.load(smile))
    assert report.consistent and report.satisfied


def test_preview_changes_nothing_and_matches_the_move(client: TestClient, smile: Path) -> None:
    before = state(client)
    status, out = call(client, "preview", cp="ly1", v="0.8")
    assert status == 200 and "state" not in out
    preview = out["preview"]
    assert "ry1" in preview, "sym1 ties ry1 to ly1: the re-solve moves it"
    assert same(state(client), before) and not recovery_path(smile).exists()
    status, out = call(client, "move", cp="ly1", v="0.8")
    assert status == 200
    after = {c["id"]: [c["t"], c["v"]] for c in out["state"]["cps"]}
    assert {cp: after[cp] for cp in preview} == preview, "the release lands where shown"
    moved = {name.rpartition(".")[0] for name in out["move"]["changed"]}
    assert moved | {"ly1"} == set(preview), "the dragged point and those the re-solve moves"


def test_refused_constraint_leaves_the_state_unchanged(client: TestClient) -> None:
    before = state(client)
    status, out = call(client, "add_constraint", constraint={
        "type": "duration", "from": "ly0", "to": "ly3", "in": [5, None]})
    assert status == 409
    assert out["conflict"], "the refusal names the conflicting constraints"
    assert {"ly0", "ly3"} <= set(out["conflict_cps"])
    assert same(out["state"], before)
    assert same(state(client), before)


def test_add_modify_delete_constraint(client: TestClient) -> None:
    status, out = call(client, "add_constraint", constraint={
        "id": "late", "type": "time_range", "cp": "ly3", "in": [2, 3]})
    assert status == 200 and out["added"] == "late"
    texts = {c["id"]: c["text"] for c in out["state"]["constraints"]}
    assert texts["late"] == "ly3 happens at between 2 and 3 s"
    status, out = call(client, "modify_constraint", id="late", constraint={
        "type": "time_range", "cp": "ly3", "in": [2.2, 3]})
    assert status == 200
    con = next(c for c in out["state"]["constraints"] if c["id"] == "late")
    assert con["json"]["in"] == ["2.2", "3"], "exact numbers travel as text"
    lo = out["state"]["domains"]["bounds"]["ly3.t"]["lo"]
    assert lo >= 2.2
    status, out = call(client, "delete_constraint", id="late")
    assert status == 200 and "late" not in {c["id"] for c in out["state"]["constraints"]}


def test_refused_interval_edit_leaves_the_state_unchanged(client: TestClient) -> None:
    before = state(client)
    status, out = call(client, "modify_constraint", id="hold", constraint={
        "type": "duration", "from": "ly1", "to": "ly2", "in": [4, None]})
    assert status == 409 and out["conflict"]
    assert same(state(client), before)


def test_freeze_and_unfreeze(client: TestClient) -> None:
    status, out = call(client, "freeze", entry="ly2")
    assert status == 200
    ly2 = next(c for c in out["state"]["cps"] if c["id"] == "ly2")
    assert ly2["frozen_t"] and ly2["frozen_v"]
    b = out["state"]["domains"]["bounds"]["ly2.t"]
    lo, hi = b["lo"], b["hi"]
    assert lo == hi == ly2["t"]
    status, out = call(client, "unfreeze", entry="ly2")
    ly2 = next(c for c in out["state"]["cps"] if c["id"] == "ly2")
    assert status == 200 and not ly2["frozen_t"]
    status, out = call(client, "freeze", entry="ly2.v")
    ly2 = next(c for c in out["state"]["cps"] if c["id"] == "ly2")
    assert status == 200 and ly2["frozen_v"] and not ly2["frozen_t"]


def test_add_and_delete_cp(client: TestClient) -> None:
    status, out = call(client, "add_cp", parameter="mouth_l_y", t="3.5", v="0.1")
    assert status == 200
    new = out["selected"]
    cp = next(c for c in out["state"]["cps"] if c["id"] == new)
    assert cp["parameter"] == "mouth_l_y" and cp["t_text"] == "3.5"
    status, out = call(client, "delete_cp", cp=new)
    assert status == 200 and new not in {c["id"] for c in out["state"]["cps"]}


def test_delete_named_cp_needs_cascade(client: TestClient) -> None:
    before = state(client)
    status, out = call(client, "delete_cp", cp="ly3")
    assert status in (400, 409) and out["error"]
    assert same(state(client), before)
    status, out = call(client, "delete_cp", cp="ly3", cascade=True)
    assert status == 200
    assert "ly3" not in {c["id"] for c in out["state"]["cps"]}
    assert all("ly3" not in c["cps"] for c in out["state"]["constraints"])


def test_undo_redo(client: TestClient) -> None:
    before = state(client)
    assert call(client, "move", cp="ly1", v="0.5")[0] == 200
    after = state(client)
    status, out = call(client, "undo")
    assert status == 200 and out["done"]
    assert out["state"]["cps"] == before["cps"] and out["state"]["can_redo"]
    status, out = call(client, "redo")
    assert status == 200 and out["done"] and out["state"]["cps"] == after["cps"]
    assert call(client, "redo")[1]["done"] is False


def test_strategy_and_backend(client: TestClient) -> None:
    s = state(client)
    value = s["values"][-1]
    status, out = call(client, "strategy", value=value)
    assert status == 200 and out["state"]["strategy"]["value"] == value
    status, out = call(client, "strategy", order="no_such_order")
    assert status == 400 and "no_such_order" in out["error"]
    usable = [b["name"] for b in s["backends"] if b["usable"]]
    status, out = call(client, "backend", name=usable[-1])
    assert status == 200 and out["state"]["domains"]["backend"] == usable[-1]
    status, out = call(client, "backend", name="no_such_backend")
    assert status == 400 and "no_such_backend" in out["error"]


def test_insert_block_from_the_library(client: TestClient) -> None:
    s = state(client)
    assert "blink" in s["blocks"], "examples/blocks/blink.json is listed"
    status, out = call(client, "insert_block", block="blink", at="2.8")
    assert status == 200, out["error"] if status != 200 else ""
    name = out["instance"]
    inst = next(i for i in out["state"]["instances"] if i["name"] == name)
    assert inst["block"] == "blink" and inst["at"] == 2.8 and inst["cps"]
    # deleting one point of an instance is allowed, with a warning relayed to the page
    status, out = call(client, "delete_cp", cp=inst["cps"][0], cascade=True)
    assert status == 200 and name in " ".join(out["warnings"])
    status, out = call(client, "delete_instance", name=name, cascade=True)
    assert status == 200 and not out["state"]["instances"]
    status, out = call(client, "insert_block", block="../../etc/passwd", at="1")
    assert status == 400 and "unknown block" in out["error"]


def test_bad_requests_are_one_line_errors(client: TestClient) -> None:
    before = state(client)
    for op, body in [("move", {"cp": "nope", "v": 1}), ("move", {"cp": "ly1", "v": "abc"}),
                     ("add_constraint", {"constraint": {"type": "wobble"}}),
                     ("add_constraint", {"constraint": "x"}), ("freeze", {}),
                     ("delete_constraint", {"id": "nope"})]:
        status, out = call(client, op, **body)
        assert status == 400, (op, out)
        assert out["error"] and "\n" not in out["error"]
    assert client.post("/api/no_such_op", json={},
                       headers={"X-Fesinc-Token": TOKEN}).status_code == 404
    r = client.post("/api/move", content=b"{not json",
                    headers={"X-Fesinc-Token": TOKEN, "Content-Type": "application/json"})
    assert r.status_code == 400 and "malformed JSON" in r.json()["error"]
    assert same(state(client), before)


# --- limits: garbage is answered fast, the session is untouched, the next client is served ----

def raw_post(c: TestClient, op: str, content: bytes,
             kind: str | None = "application/json") -> tuple[int, dict[str, Any], float]:
    headers = {"X-Fesinc-Token": TOKEN}
    if kind is not None:
        headers["Content-Type"] = kind
    started = time.perf_counter()
    r = c.post(f"/api/{op}", content=content, headers=headers)
    return r.status_code, r.json(), time.perf_counter() - started


def test_a_body_over_the_limit_is_413(client: TestClient) -> None:
    before = state(client)
    big = json.dumps({"cp": "ly1", "t": "0.5", "pad": "x" * MAX_BODY}).encode()
    status, out, took = raw_post(client, "move", big)
    assert status == 413 and f"larger than {MAX_BODY} bytes" in out["error"], out
    assert took < 2.0
    assert same(state(client), before)
    # 50 MB, streamed without a length: refused once the limit is passed, not read whole
    chunks = iter([b'{"cp": "ly1", "pad": "' + b"x" * (1 << 20)] * 50)
    r = client.post("/api/move", content=chunks,
                    headers={"X-Fesinc-Token": TOKEN, "Content-Type": "application/json"})
    assert r.status_code == 413
    assert call(client, "move", cp="ly1", t="0.5")[0] == 200  # the next call is served


@pytest.mark.parametrize("kind", ["text/plain", "application/x-www-form-urlencoded",
                                  "multipart/form-data; boundary=x", None])
def test_only_application_json_is_accepted(client: TestClient, kind: str | None) -> None:
    before = state(client)
    status, out, _ = raw_post(client, "move", b'{"cp": "ly1", "t": "0.5"}', kind)
    assert status == 415 and "must be application/json" in out["error"], out
    assert same(state(client), before)
    status, out, _ = raw_post(client, "move", b'{"cp": "ly1", "t": "0.5"}',
                              "application/json; charset=utf-8")
    assert status == 200, out


@pytest.mark.parametrize("body, expected", [
    (b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
    (b'{"cp": "ly1", "t": ' + b"[" * 40 + b"]" * 40 + b"}", "nested more than 16 deep"),
    (b'{"cp": "ly1", "t": [' + b", ".join([b"0"] * 20_000) + b"]}", "more than 10000 values"),
    (b'[1, 2]', "must be a JSON object"),
    (b'{"cp": "ly1", "t": 1e40000000}', "t: 1e40000000 is too large"),
    (b'{"cp": "ly1", "t": "1e40000000"}', "t: 1e40000000 is too large"),
    (b'{"cp": "ly1", "t": "1e-300000"}', "t: 1e-300000 is too small"),
    (b'{"cp": "ly1", "t": ' + b"7" * 5000 + b"}", "t: 777777777777… (5000 characters) has 5000"),
    (b'{"cp": "\\ud800", "t": 1}', "$.cp: text that cannot be written as UTF-8"),
    (b'{"constraint": {"type": "time_range", "cp": "ly1", "in": [0, 1e99999]}}',
     "constraint.in[1]: 1e99999 is too large"),
    (b'{"order": "time_first", "value": "closest", "seed": 1e400}', "seed: 1e400 is too large"),
    (b"\xff\xfe", "not UTF-8"),
], ids=["deep", "nested", "many", "array", "exp-literal", "exp-string", "tiny", "digits",
        "surrogate", "constraint", "seed", "not-utf8"])
def test_bad_bodies_are_400_fast_and_change_nothing(client: TestClient, body: bytes,
                                                    expected: str) -> None:
    before = state(client)
    op = "strategy" if b"seed" in body else "add_constraint" if b"constraint" in body \
        else "move"
    status, out, took = raw_post(client, op, body)
    assert status == 400 and expected in out["error"], out["error"][:300]
    assert "\n" not in out["error"] and "Traceback" not in out["error"]
    assert took < 2.0
    assert same(state(client), before)


def test_a_huge_number_does_not_hold_the_lock(smile: Path) -> None:
    """The number is refused before the session lock is taken: a poll meanwhile is answered."""
    editor = Editor.open(smile)
    taken: list[bool] = []
    real = editor.run

    def spy(op: str, body: dict[str, Any], since: int | None = None
            ) -> tuple[int, dict[str, Any]]:
        taken.append(True)
        return real(op, body, since)

    editor.run = spy  # type: ignore[method-assign]
    with client_for(editor) as c:
        status, out, took = raw_post(c, "move", b'{"cp": "ly1", "t": 1e40000000}')
        assert status == 400 and took < 2.0
        assert taken == []  # a literal is refused before the session (and its lock)
        # a string reaches the handler, whose bounded parser refuses it at once
        status, out, took = raw_post(c, "move", b'{"cp": "ly1", "t": "1e40000000"}')
        assert status == 400 and "t: 1e40000000 is too large" in out["error"] and took < 2.0
        assert editor.lock.acquire(blocking=False)
        editor.lock.release()
        assert state(c)["version"] == 0


def test_integers_stay_integers_and_decimals_are_exact(client: TestClient) -> None:
    status, out = call(client, "strategy", order="time_first", value="random", seed=7)
    assert status == 200 and out["state"]["strategy"]["seed"] == 7
    status, out = call(client, "move", cp="ly1", t=0.5)
    assert status == 200
    assert next(c for c in out["state"]["cps"] if c["id"] == "ly1")["t_text"] == "0.5"


# --- saving -------------------------------------------------------------------------------------

def test_save_is_the_session_model(client: TestClient, smile: Path) -> None:
    call(client, "move", cp="ly2", t="1.8")
    status, out = call(client, "save")
    assert status == 200 and not out["state"]["dirty"]
    assert fesinc.load(smile).cp["ly2"].t == Fraction("1.8")


def test_save_as_rules(client: TestClient, smile: Path, tmp_path: Path) -> None:
    call(client, "move", cp="ly2", t="1.8")
    status, out = call(client, "save_as", path="copy.json")
    assert status == 200 and (tmp_path / "copy.json").is_file()
    assert out["state"]["file"] == "copy.json"
    (tmp_path / "sub").mkdir()
    assert call(client, "save_as", path="sub/deeper.json")[0] == 200
    for bad in ("../escape.json", "notes.txt", "missing/x.json", "  "):
        status, out = call(client, "save_as", path=bad)
        assert status == 400, bad
    assert not (tmp_path.parent / "escape.json").exists()
    status, out = call(client, "save_as", path="copy.json")
    assert status == 409 and out["exists"]
    assert call(client, "save_as", path="copy.json", overwrite=True)[0] == 200
    elsewhere = tmp_path.parent / f"{tmp_path.name}-other"
    elsewhere.mkdir()
    target = elsewhere / "out.json"
    status, out = call(client, "save_as", path=str(target))
    assert status == 400 and "confirm" in out["error"] and not target.exists()
    status, out = call(client, "save_as", path=str(target), outside_ok=True)
    assert status == 200 and target.is_file()
    assert fesinc.load(target).cp["ly2"].t == Fraction("1.8")


# --- recovery -----------------------------------------------------------------------------------

def test_recovery_file_follows_unsaved_changes(smile: Path) -> None:
    rec = recovery_path(smile)
    assert rec.name == ".smile.json.fesinc-recovery.json"
    assert not rec.exists()
    editor = Editor.open(smile)
    with client_for(editor) as client:
        call(client, "move", cp="ly1", v="0.5")
        assert editor.recovery.flush()  # written in the background, a moment after
        assert rec.is_file()
        assert fesinc.load(rec).cp["ly1"].v == Fraction("0.5")
        assert fesinc.load(smile).cp["ly1"].v == Fraction("0.6"), "the original is untouched"
        call(client, "save")
        assert editor.recovery.flush()
        assert not rec.exists()


def test_the_recovery_file_is_written_once_for_quick_edits(smile: Path) -> None:
    editor = Editor.open(smile)
    editor.recovery.delay = 60.0  # a long quiet time: nothing is written until flushed
    for v in ("0.5", "0.45", "0.4"):
        assert editor.run("move", {"cp": "ly1", "v": v})[0] == 200
    assert not recovery_path(smile).exists()
    assert editor.recovery.flush()
    assert fesinc.load(recovery_path(smile)).cp["ly1"].v == Fraction("0.4")


def test_recovery_is_offered_after_a_crash(smile: Path) -> None:
    editor = Editor.open(smile)
    with client_for(editor) as c:
        call(c, "move", cp="ly1", v="0.5")
    assert editor.recovery.flush()
    # the server died without saving: the next run finds the changes
    reopened = Editor.open(smile)
    with client_for(reopened) as c:
        s = state(c)
        assert s["recovery"] is not None and not s["dirty"]
        status, out = call(c, "move", cp="ly1", v="0.4")
        assert status == 423, "nothing may overwrite the recovered changes before a decision"
        assert recovery_path(smile).is_file()
        status, out = call(c, "restore", accept=True)
        assert status == 200 and out["state"]["recovery"] is None and out["state"]["dirty"]
        ly1 = next(x for x in out["state"]["cps"] if x["id"] == "ly1")
        assert ly1["v_text"] == "0.5"
        assert call(c, "save")[0] == 200
    assert reopened.recovery.flush()
    assert not recovery_path(smile).exists()
    assert fesinc.load(smile).cp["ly1"].v == Fraction("0.5")


def test_recovery_can_be_discarded(smile: Path) -> None:
    editor = Editor.open(smile)
    with client_for(editor) as c:
        call(c, "move", cp="ly1", v="0.5")
    assert editor.recovery.flush()
    reopened = Editor.open(smile)
    with client_for(reopened) as c:
        status, out = call(c, "restore", accept=False)
        assert status == 200 and not out["state"]["dirty"]
        ly1 = next(x for x in out["state"]["cps"] if x["id"] == "ly1")
        assert ly1["v_text"] == "0.6"
    assert reopened.recovery.flush()
    assert not recovery_path(smile).exists()
    with client_for(Editor.open(smile)) as c:
        assert state(c)["recovery"] is None


def test_unreadable_recovery_is_reported_not_fatal(smile: Path) -> None:
    recovery_path(smile).write_text("{ broken", encoding="utf-8")
    with client_for(Editor.open(smile)) as c:
        s = state(c)
        assert s["recovery"] is None and "cannot be read" in s["notice"]
        assert call(c, "move", cp="ly1", v="0.5")[0] == 200


def test_json_numbers_from_the_page_are_exact(client: TestClient) -> None:
    status, out = call(client, "move", cp="ly1", v=0.55)
    assert status == 200
    ly1 = next(x for x in out["state"]["cps"] if x["id"] == "ly1")
    assert ly1["v_text"] == "0.55"
    assert json.loads(json.dumps(out))  # the answer is plain JSON
