// The score's redraw plan (fesinc/editor/static/redraw.js): node --test tests/js.
// Judged against a plain comparison of the states before and after a delta: every lane
// whose points or domains differ is redrawn, and when anything else the score draws from
// differs the plan is a whole redraw.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { applyDelta } from "../../fesinc/editor/static/delta.js";
import { index } from "../../fesinc/editor/static/state.js";
import { redrawPlan, mergePlans, sameKey, SCORE_FIELDS } from "../../fesinc/editor/static/redraw.js";

const seq = JSON.parse(readFileSync(new URL("./delta-smile.json", import.meta.url), "utf8"));
const same = (a, b) => JSON.stringify(a) === JSON.stringify(b);

/** The lanes whose drawing differs between two states (points or their domains), and
 *  whether anything else the score draws from differs. */
function oracle(before, after) {
  const lanes = new Set();
  const ids = new Set([...before.cps, ...after.cps].map((c) => c.id));
  const b = index(before).cpById, a = index(after).cpById;
  for (const id of ids) {
    const x = b.get(id), y = a.get(id);
    const bounds = (st) => ["t", "v"].map((k) => st.domains.bounds[`${id}.${k}`]);
    if (!same(x, y) || !same(bounds(before), bounds(after))) {
      if (x) lanes.add(x.parameter);
      if (y) lanes.add(y.parameter);
    }
  }
  const order = (st) => st.cps.map((c) => c.id);
  const whole = SCORE_FIELDS.some((k) => !same(before[k], after[k])) || !same(order(before), order(after));
  return { lanes, whole };
}

function judge(before, delta) {
  const after = applyDelta(before, delta);
  const plan = redrawPlan(delta.changes, index(before).cpById, index(after).cpById);
  const want = oracle(before, after);
  if (want.whole) assert.equal(plan, null, "the score's other parts changed: a whole redraw");
  if (plan !== null) for (const lane of want.lanes) assert.ok(plan.has(lane), `lane ${lane} changed`);
  return { after, plan, want };
}

test("the server's deltas: every changed lane is redrawn, a move redraws lanes only", () => {
  let st = seq.first, moves = 0;
  seq.deltas.forEach((d, i) => {
    const { after, plan, want } = judge(st, d);
    if (seq.ops[i] === "move") {
      assert.ok(plan !== null && plan.size >= 1 && plan.size <= want.lanes.size, seq.ops[i]);
      moves++;
    }
    st = after;
  });
  assert.ok(moves >= 2);
});

// a seeded generator (no packages): mulberry32
function rng(seed) {
  return () => {
    seed |= 0; seed = (seed + 0x6d2b79f5) | 0;
    let t = Math.imul(seed ^ (seed >>> 15), 1 | seed);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

/** A random delta on `st`: some points moved (or moved to another lane), some domains
 *  changed or gone, sometimes a point removed or added, a constraint changed, the
 *  domains replaced whole, the panels' fields changed. */
function randomDelta(st, r) {
  const pick = (xs) => xs[Math.floor(r() * xs.length)];
  const changes = { kind: "object", set: {}, sub: {} };
  if (r() < 0.8) {
    const changed = [];
    for (let k = Math.floor(r() * 4); k >= 0; k--) {
      const c = pick(st.cps);
      changed.push({ ...c, v: c.v + 0.01, parameter: r() < 0.1 ? pick(st.parameters).name : c.parameter });
    }
    const ch = { kind: "list", key: "id", changed };
    if (r() < 0.1) ch.removed = [pick(st.cps).id];
    if (r() < 0.1) changed.push({ ...st.cps[0], id: "new-point" });
    changes.sub.cps = ch;
  }
  if (r() < 0.7) {
    const names = Object.keys(st.domains.bounds), changed = {};
    for (let k = Math.floor(r() * 5); k >= 0; k--) changed[pick(names)] = { lo: 0, hi: r(), lo_text: "0", hi_text: "1" };
    const b = { kind: "map", changed };
    if (r() < 0.2) b.removed = [pick(names)];
    if (r() < 0.1) changes.set.domains = { ...st.domains, bounds: {} };
    else changes.sub.domains = { kind: "object", sub: { bounds: b }, set: r() < 0.3 ? { feasible: true } : {} };
  }
  if (r() < 0.1) changes.sub.constraints = { kind: "list", key: "id", changed: [{ ...st.constraints[0], text: "changed" }] };
  if (r() < 0.3) Object.assign(changes.set, { dirty: true, undo_label: "move", can_undo: true });
  if (r() < 0.05) changes.set.duration = st.duration + 1;
  return { base: st.version, version: st.version + 1, changes };
}

test("random deltas: the plan redraws every lane that changed, or all of it", () => {
  const r = rng(12);
  let st = seq.first, partial = 0;
  for (let k = 0; k < 400; k++) {
    const d = randomDelta(st, r);
    const { after, plan } = judge(st, d);
    if (plan !== null) partial++;
    st = r() < 0.5 ? after : seq.first;
  }
  assert.ok(partial > 100, partial);  // most are drawn in place
});

test("no change redraws nothing; plans merge; keys compare by identity", () => {
  assert.equal(redrawPlan(null, new Map(), new Map()).size, 0);
  assert.equal(mergePlans(undefined, new Set(["a"])).size, 1);
  assert.equal(mergePlans(new Set(["a"]), null), null);
  assert.equal(mergePlans(null, undefined), null);
  assert.deepEqual([...mergePlans(new Set(["a"]), new Set(["b", "a"]))].sort(), ["a", "b"]);
  const o = {};
  assert.ok(sameKey([1, "x", o], [1, "x", o]));
  assert.ok(!sameKey([1, "x", o], [1, "x", {}]));
  assert.ok(!sameKey(null, []) && !sameKey([1], [1, 2]));
});

test("indexes reused across a delta equal those built from scratch", () => {
  const r = rng(5);
  const plain = (ix) => ({ cps: [...ix.cpById], cons: [...ix.conById].map(([k]) => k),
    params: [...ix.paramIndex], lanes: [...ix.lanes].map(([k, l]) => [k, l.map((c) => c.id)]) });
  let st = seq.first, ix = index(st), reused = 0;
  for (let k = 0; k < 300; k++) {
    const after = applyDelta(st, randomDelta(st, r));
    const next = index(after, { state: st, ...ix });
    assert.deepStrictEqual(plain(next), plain(index(after)));
    if (next.lanes.size && [...next.lanes].some(([name, l]) => l === ix.lanes.get(name))) reused++;
    [st, ix] = r() < 0.7 ? [after, next] : [seq.first, index(seq.first)];
  }
  assert.ok(reused > 50, reused);
});
