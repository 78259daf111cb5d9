// The page's side of the delta protocol (fesinc/editor/static/delta.js) and of the live
// preview (live.js): node --test tests/js.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { applyDelta } from "../../fesinc/editor/static/delta.js";
import { deltaMismatches } from "../../fesinc/editor/static/state.js";
import { dragBody, bodyKey, draggedAt, previews } from "../../fesinc/editor/static/live.js";

// written by the server (python tests/test_editor_delta.py): the first state of
// examples/smile.json, the deltas a sequence of edits answered, and the last state
const seq = JSON.parse(readFileSync(new URL("./delta-smile.json", import.meta.url), "utf8"));

test("the server's deltas applied to its first state give exactly its last state", () => {
  let st = seq.first;
  for (const d of seq.deltas) st = applyDelta(st, d);
  assert.deepStrictEqual(st, seq.last);
  assert.ok(seq.deltas.length >= 8 && seq.ops.includes("move") && seq.ops.includes("undo"));
});

test("each step's delta is small next to the whole state", () => {
  const whole = JSON.stringify(seq.first).length;
  const moves = seq.deltas.filter((_, i) => seq.ops[i] === "move");
  for (const d of moves) assert.ok(JSON.stringify(d).length < whole / 5, JSON.stringify(d).length);
});

test("applying leaves the old state as it was and shares what did not change", () => {
  const first = structuredClone(seq.first);
  const next = applyDelta(seq.first, seq.deltas[0]);
  assert.deepStrictEqual(seq.first, first);
  assert.equal(next.parameters, seq.first.parameters);
  assert.equal(next.version, seq.deltas[0].version);
});

test("a delta from another version is refused", () => {
  assert.throws(() => applyDelta({ ...seq.first, version: 999 }, seq.deltas[0]), /version/);
  assert.throws(() => applyDelta(null, seq.deltas[0]), /version/);
});

test("keyed lists: removed, changed in place, new appended, reordered; tables; unset", () => {
  const st = { version: 1, cps: [{ id: "a", t: 0 }, { id: "b", t: 1 }, { id: "c", t: 2 }],
    domains: { bounds: { "a.t": 1, "b.t": 2 }, kind: "exact" }, gone: 1 };
  const d = { base: 1, version: 2, changes: { kind: "object", set: { version: 2 }, unset: ["gone"], sub: {
    cps: { kind: "list", key: "id", changed: [{ id: "d", t: 3 }, { id: "b", t: 5 }], removed: ["a"] },
    domains: { kind: "object", sub: { bounds: { kind: "map", changed: { "c.t": 4 }, removed: ["a.t"] } } } } } };
  assert.deepStrictEqual(applyDelta(st, d), { version: 2, cps: [{ id: "b", t: 5 }, { id: "c", t: 2 }, { id: "d", t: 3 }],
    domains: { bounds: { "b.t": 2, "c.t": 4 }, kind: "exact" } });
  d.changes.sub.cps.order = ["d", "c", "b"];
  assert.deepStrictEqual(applyDelta(st, d).cps.map((c) => c.id), ["d", "c", "b"]);
  assert.deepStrictEqual(applyDelta(st, { base: 1, version: 1, changes: null }), st);
});

test("a drag sends the coordinates it changed; the dragged point is drawn where the preview puts it", () => {
  const c = { id: "p", t: 1, v: 0.4, t_text: "1", v_text: "0.4" };
  const d = { id: "p", t: 1.5, v: 0.4, tText: "1.5", vText: "0.4", moved: true, preview: null, previewKey: null };
  assert.deepStrictEqual(dragBody(d, c), { cp: "p", t: "1.5" });
  assert.deepStrictEqual(draggedAt(d, c), { t: 1.5, v: 0.4 });  // no preview yet: the pointer
  d.preview = { p: [1.5, 0.39], q: [2, 0.1] }; d.previewKey = bodyKey(dragBody(d, c));
  assert.deepStrictEqual(draggedAt(d, c), { t: 1.5, v: 0.39 });  // the re-solved value shows
  d.t = 1.6; d.tText = "1.6";  // the pointer moved on: its time, the last preview's value
  assert.deepStrictEqual(draggedAt(d, c), { t: 1.6, v: 0.39 });
});

test("previews: one in flight, only the newest position sent, never switched off", async () => {
  const c = { id: "p", t: 1, v: 0.4, t_text: "1", v_text: "0.4" };
  const d = { id: "p", t: 1, v: 0.4, tText: "1", vText: "0.4", moved: true };
  const asked = [], answers = [];
  let clock = 0;
  const ask = (body) => new Promise((resolve) => { asked.push(body.t); answers.push(resolve); });
  const live = previews({ ask, drag: () => d, point: () => c, shown: () => {}, now: () => clock, times: [] });
  const to = (t) => { d.t = t; d.tText = String(t); live.request(); };
  to(1.1);
  for (const t of [1.2, 1.3, 1.4]) to(t);  // while the first is in flight: dropped but the last
  assert.deepStrictEqual(asked, ["1.1"]);
  assert.equal(live.settled(), false);
  clock = 5000;  // a very slow answer (5 s): previews go on all the same
  answers.shift()({ preview: { p: [1.1, 0.4] }, dragged: ["1.1", "0.4"] });
  await new Promise((r) => setImmediate(r));
  assert.deepStrictEqual(asked, ["1.1", "1.4"]);
  answers.shift()({ preview: { p: [1.4, 0.39] }, dragged: ["1.4", "0.39"] });
  await new Promise((r) => setImmediate(r));
  assert.equal(live.settled(), true);
  assert.deepStrictEqual(draggedAt(d, c), { t: 1.4, v: 0.39 });
  to(1.5);
  assert.deepStrictEqual(asked, ["1.1", "1.4", "1.5"], "still live after a 5 s answer");
});

test("the shape of what a delta brought is checked without the rest of the state", () => {
  for (const d of seq.deltas) assert.deepStrictEqual(deltaMismatches(d.changes), []);
  const d = structuredClone(seq.deltas[0]);
  d.changes.sub.cps.changed[0].t = "0.5";  // a wrong entry is found
  d.changes.set.bogus = 1;
  assert.deepStrictEqual(deltaMismatches(d.changes), ["state.bogus: not in the shape", "state.cps[0].t: string, not number"]);
  assert.deepStrictEqual(deltaMismatches({ kind: "object", unset: ["fps"] }), ["state.fps: missing"]);
  assert.deepStrictEqual(deltaMismatches(null), []);
});
