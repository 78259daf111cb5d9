"""The editor's updates are deltas (issue 12): an operation's answer carries what changed
since the version the page holds, in proportion to the change, and the deltas of a
sequence of operations applied to the first full state give exactly the server's state
(here, and in the page's own ``delta.js`` run by node); the live preview is the
release's own re-solve, the dragged point included.

``python tests/test_editor_delta.py`` rewrites ``tests/js/delta-smile.json`` (the node
tests' sequence of deltas on ``examples/smile.json``).
"""

from __future__ import annotations

import json
import random
import shutil
import subprocess
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

from fesinc.editor.delta import Keyed, Sent, Table, apply, changes, delta
from fesinc.editor.server import Editor
from fesinc.editor.snapshot import StateBuilder
from fesinc.model.numbers import fraction_text
from fesinc.session import Session
from fesinc.testing.scenes import generate_scene

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
FIXTURE = Path(__file__).resolve().parent / "js" / "delta-smile.json"
DELTA_JS = Path(__file__).resolve().parent.parent / "fesinc" / "editor" / "static" / "delta.js"


def js(x: Any) -> Any:
    """``x`` as the page receives it (through JSON)."""
    return json.loads(json.dumps(x))


def size(x: Any) -> int:
    return len(json.dumps(x).encode())


def edits(session: Session) -> list[tuple[str, dict[str, Any]]]:
    """A sequence of operations on any model: moves, a constraint added, refused, deleted,
    a freeze, undo and redo, a point added and deleted, a block inserted, the strategy."""
    model, bounds = session.model, session.domains.bounds

    def room(c: Any, coord: str) -> Fraction | None:  # the middle of a domain wider than 0
        lo, hi = bounds[f"{c.id}.{coord}"]
        return None if lo is None or hi is None or lo == hi else (lo + hi) / 2

    free = [c for c in model.control_points if room(c, "t") is not None
            and room(c, "v") is not None and room(c, "t") != c.t and room(c, "v") != c.v]
    lanes: dict[str, list[Any]] = {}
    for c in model.control_points:
        lanes.setdefault(c.parameter, []).append(c)
    a, b = sorted(lanes[free[0].parameter], key=lambda c: c.t)[:2]
    p = model.parameters[0]
    last = max(c.t for c in lanes.get(p.name, [model.control_points[0]]))
    at = fraction_text(min(model.duration, last + (model.duration - last) / 2))
    mid = fraction_text((p.lo + p.hi) / 2)
    x, y, z = free[0], free[len(free) // 2], free[-1]

    def to(c: Any, coord: str) -> str:
        return fraction_text(room(c, coord) or Fraction(0))

    return [
        ("move", {"cp": x.id, "t": to(x, "t"), "v": to(x, "v")}),
        ("move", {"cp": y.id, "v": to(y, "v")}),
        ("add_constraint", {"constraint": {"id": "fresh", "type": "duration", "from": a.id,
                                           "to": b.id, "in": [0, None]}}),
        ("add_constraint", {"constraint": {"type": "duration", "from": a.id, "to": b.id,
                                           "in": [10_000, None]}}),  # refused
        ("freeze", {"entry": y.id}),
        ("undo", {}),
        ("redo", {}),
        ("unfreeze", {"entry": y.id}),
        ("add_cp", {"parameter": p.name, "t": at, "v": mid}),
        ("delete_cp", {"cp": f"{p.name}_1"}),
        ("undo", {}),
        ("insert_block", {"block": "blink", "at": fraction_text(model.duration / 2)}),
        ("undo", {}),
        ("delete_constraint", {"id": "fresh"}),
        ("strategy", {"value": "max"}),
        ("undo", {}),
        ("move", {"cp": z.id, "t": to(z, "t")}),
    ]


def replay(editor: Editor, ops: list[tuple[str, dict[str, Any]]]
           ) -> tuple[dict[str, Any], list[dict[str, Any]], list[int], dict[str, Any]]:
    """Run ``ops`` as the page does (each with the version it holds); check after each that
    the delta applied gives the server's state. Returns the first state, the deltas, the
    statuses and the last state."""
    first = js(editor.update(None)["state"])
    held, deltas, statuses = first, [], []
    for op, body in ops:
        status, out = editor.run(op, dict(body), since=held["version"])
        assert "state" not in out, f"{op} answered the whole state"
        d = js(out["delta"])
        held = apply(held, d)
        assert held == js(editor.state()), f"{op}: the delta does not give the state"
        fresh = js(StateBuilder().model_state(editor.session))  # nothing reused
        assert {k: held[k] for k in fresh} == fresh, f"{op}: a reused entry is stale"
        deltas.append(d)
        statuses.append(status)
    return first, deltas, statuses, held


@pytest.fixture(scope="module")
def big() -> Editor:
    return Editor(Session(generate_scene(1000, seed=3)))


def test_deltas_of_a_sequence_give_exactly_the_state_at_1000_points(
        big: Editor, capsys: pytest.CaptureFixture[str]) -> None:
    ops = edits(big.session)
    first, deltas, statuses, last = replay(big, ops)
    assert statuses.count(409) == 1 and set(statuses) == {200, 409}, statuses
    assert all(d["changes"] is not None for d, s in zip(deltas, statuses, strict=True)
               if s == 200), "each accepted step changes the state"
    full = size(first)
    moves = [size(d) for d, (op, _) in zip(deltas, ops, strict=True)
             if op == "move"]
    # a move changes a handful of points and no domain: its delta is a sliver of the state
    assert max(moves) < full / 100, (moves, full)
    refused = deltas[statuses.index(409)]
    assert refused["changes"] is None and refused["base"] == refused["version"]
    with capsys.disabled():
        print(f"\n[editor payload] 1000 points: full state {full} B; move deltas {moves} B; "
              f"every step {[size(d) for d in deltas]} B")
    if shutil.which("node") is None:
        pytest.skip("node is not installed: the page's delta.js is not cross-checked here")
    script = ("import { applyDelta } from " + json.dumps(DELTA_JS.as_uri()) + ";\n"
              "import assert from 'node:assert/strict';\n"
              "import { readFileSync } from 'node:fs';\n"
              "const s = JSON.parse(readFileSync(0, 'utf8'));\n"
              "let st = s.first; for (const d of s.deltas) st = applyDelta(st, d);\n"
              "assert.deepStrictEqual(st, s.last); console.log('same');\n")
    run = subprocess.run(["node", "--input-type=module", "-e", script],
                         input=json.dumps({"first": first, "deltas": deltas, "last": last}),
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and run.stdout.strip() == "same", run.stderr[-2000:]


def test_a_client_gets_a_full_state_when_its_version_is_not_kept(big: Editor) -> None:
    v = big.version
    status, out = big.run("move", {"cp": big.session.model.control_points[3].id,
                                   "v": "0.01"}, since=v)
    assert status == 200 and "delta" in out
    assert "state" in big.run("undo", {}, since=v - 100)[1]
    assert "state" in big.run("redo", {})[1]  # no version given: the whole state


def test_a_state_changed_without_a_new_version_gets_one(smile: Path) -> None:
    editor = Editor.open(smile)
    v = editor.update(None)["state"]["version"]
    editor.session.move("ly1", v=Fraction(1, 2))  # behind the editor's back (a failed op)
    d = editor.update(v)["delta"]
    assert d["version"] == v + 1 and d["changes"] is not None


@pytest.fixture
def smile(tmp_path: Path) -> Path:
    target = tmp_path / "smile.json"
    shutil.copy(EXAMPLES / "smile.json", target)
    return target


def test_the_diff_of_keyed_lists_tables_and_objects() -> None:
    old = {"version": 1, "cps": [{"id": "a", "t": 0}, {"id": "b", "t": 1}, {"id": "c", "t": 2}],
           "domains": {"kind": "exact", "bounds": {"a.t": [0, 1], "b.t": [1, 2]}}, "gone": 1}
    new = {"version": 2, "cps": [{"id": "c", "t": 2}, {"id": "b", "t": 5}, {"id": "d", "t": 3}],
           "domains": {"kind": "exact", "bounds": {"b.t": [1, 2], "c.t": [2, 3]}}}
    d = delta(old, new)
    ch = d["changes"]
    assert ch["set"] == {"version": 2} and ch["unset"] == ["gone"]
    assert ch["sub"]["cps"] == {"kind": "list", "key": "id", "changed": [
        {"id": "b", "t": 5}, {"id": "d", "t": 3}], "removed": ["a"], "order": ["c", "b", "d"]}
    assert ch["sub"]["domains"] == {"kind": "object", "sub": {"bounds": {
        "kind": "map", "changed": {"c.t": [2, 3]}, "removed": ["a.t"]}}}
    assert apply(old, d) == new and old["gone"] == 1
    assert changes([{"id": "a"}], [{"id": "a"}], Keyed("id")) is None
    assert changes({"x": 1}, {"x": 1}, Table()) is None
    with pytest.raises(TypeError):
        changes([{"id": "a"}, {"id": "a"}], [], Keyed("id"))
    # a part that is not what it should be is sent whole
    odd = delta({"version": 1, "cps": None}, {"version": 1, "cps": [{"id": "a"}]})
    assert odd["changes"] == {"kind": "object", "set": {"cps": [{"id": "a"}]}}
    assert delta(new, new)["changes"] is None
    with pytest.raises(ValueError, match="version"):
        apply(old, delta(new, new))


def test_sent_keeps_the_last_versions_only() -> None:
    sent = Sent(keep=2)
    for v in range(4):
        sent.record({"version": v, "x": v})
    assert sent.answer({"version": 3, "x": 3}, 1) == {"state": {"version": 3, "x": 3}}
    assert sent.answer({"version": 3, "x": 3}, 2)["delta"]["changes"]["set"] == {
        "version": 3, "x": 3}
    assert sent.latest() == {"version": 3, "x": 3}


# --- preview and release agree -------------------------------------------------------------------

@pytest.mark.parametrize("which", ["smile", "scene of 100 points"])
def test_the_preview_of_random_drags_is_where_the_release_puts_them(which: str, smile: Path
                                                                    ) -> None:
    editor = Editor.open(smile) if which == "smile" else \
        Editor(Session(generate_scene(100, seed=5)))
    rng = random.Random(12)
    for _ in range(25):
        model = editor.session.model
        c = rng.choice(model.control_points)
        span = model.parameter[c.parameter].hi - model.parameter[c.parameter].lo
        body: dict[str, Any] = {"cp": c.id}
        axes = rng.choice(["t", "v", "tv"])  # horizontal, vertical, both; often past the ends
        if "t" in axes:
            body["t"] = f"{float(c.t) + rng.uniform(-0.6, 0.6):.3f}"
        if "v" in axes:
            body["v"] = f"{float(c.v) + rng.uniform(-0.6, 0.6) * float(span):.3f}"
        status, seen = editor.run("preview", dict(body))
        assert status == 200, seen
        before = {p["id"]: p for p in editor.state()["cps"]}
        status, out = editor.run("move", dict(body))
        assert status == 200, out
        after = {p["id"]: p for p in out["state"]["cps"]}
        assert seen["dragged"] == [after[c.id]["t_text"], after[c.id]["v_text"]], body
        assert seen["preview"][c.id] == [after[c.id]["t"], after[c.id]["v"]], body
        moved = {k for k in after if (after[k]["t"], after[k]["v"]) !=
                 (before[k]["t"], before[k]["v"])}
        assert moved <= set(seen["preview"]), body
        assert {k: [after[k]["t"], after[k]["v"]] for k in seen["preview"]} == seen["preview"]


def write_fixture() -> None:
    """Rewrite tests/js/delta-smile.json: the sequence of :func:`edits` on smile.json."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "smile.json"
        shutil.copy(EXAMPLES / "smile.json", path)
        editor = Editor.open(path)
        ops = edits(editor.session)
        first, deltas, _, last = replay(editor, ops)
    for st in (first, last):
        st.update({"path": None, "folder": "examples", "file": "smile.json"})
    FIXTURE.write_text(json.dumps({"ops": [op for op, _ in ops], "first": first,
                                   "deltas": deltas, "last": last}, indent=1) + "\n",
                       encoding="utf-8")


def test_the_node_fixture_is_a_sequence_of_the_server_s_deltas() -> None:
    doc = json.loads(FIXTURE.read_text(encoding="utf-8"))
    st = doc["first"]
    for d in doc["deltas"]:
        st = apply(st, d)
    assert st == doc["last"]
    assert doc["ops"] == [op for op, _ in edits(Editor.open(EXAMPLES / "smile.json").session)]


if __name__ == "__main__":
    write_fixture()


def test_why_here_reads_the_sessions_certificates_after_edits(monkeypatch: pytest.MonkeyPatch,
                                                              tmp_path: Path) -> None:
    """"Why here?" answers from the session's own certified domains, carried over its
    edits (no from-scratch computation under the lock, which took seconds at 1000 points):
    after moves, every finite end is explained by rows of the model, each end's proof the
    one its certificate holds."""
    path = tmp_path / "smile.json"
    shutil.copy(EXAMPLES / "smile.json", path)
    editor = Editor.open(path)
    moves = [(op, body) for op, body in edits(editor.session) if op == "move"][:3]
    assert moves
    for op, body in moves:
        assert editor.run(op, body)[0] == 200
    import fesinc.editor.server as server

    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("domains computed again for a why")

    monkeypatch.setattr(server, "fesinc_domains", refuse)
    model, own = editor.session.model, editor.session.domains
    origins = {r.origin for r in model.system.rows}
    asked = 0
    for var, (lo, hi) in own.bounds.items():
        for end, at in (("lo", lo), ("hi", hi)):
            status, out = editor.run("why", {"variable": var, "end": end})
            assert status == 200, out
            got = [w["origin"] for w in out["why"]]
            assert got == list(own.why(var, "lo" if end == "lo" else "hi"))
            assert set(got) <= origins and (at is None or got), (var, end, got)
            asked += 1
    assert asked >= 20
