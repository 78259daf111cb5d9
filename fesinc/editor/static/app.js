/* fesinc editor page: draws the server's editing state and sends edits back.
 *
 * The server is the only source of truth: every answer carries the whole state
 * and the page redraws from it, so a refused or failed edit leaves the page
 * showing exactly what the session holds. Decided here without a round trip: the
 * clamp of a drag to the point's domain (the grey bars) and of a group drag to the
 * group's domain (asked once when the drag starts).
 *
 * Modules: state.js (the state's shape, indexes), api.js (the server), ui.js (the
 * page's own state), score.js (the ruler and lanes), panels.js, preview.js (face,
 * audio), keymap.js, timing.js and face.js (pure helpers, unit-tested with node).
 */
import { ui, takeState, selectOnly } from "./ui.js";
import { mismatches, deltaMismatches, bound } from "./state.js";
import { api, ask as askServer, poll, onAnswers, idle, busy, token, traffic } from "./api.js";
import { clampTo, clampShift, frameText, pastePoints, inBox } from "./timing.js";
import * as score from "./score.js";
import { render, redrawDrag, tx, xt, vy, yv, svgPoint, laneAt, param, fit, zoomAt, clampView, frameTimes, LABEL_W, PAD, isShown, vrange, updatePlayhead } from "./score.js";
import * as panels from "./panels.js";
import { status, act } from "./panels.js";
import { drawFace, loadAudio, syncAudio, audioTime } from "./preview.js";
import { load3d, draw3d, weights } from "./preview3d.js";
import { actionFor } from "./keymap.js";
import { previews, dragBody as liveBody } from "./live.js";
import { redrawPlan, mergePlans } from "./redraw.js";

const $ = (id) => document.getElementById(id);
const fps = () => ui.S.fps;
const snapFps = () => ($("snap").checked ? fps() : null);

// ---------------------------------------------------------------- answers
let noticeShown = null, editing = 0;  // edits in flight draw their answer once, themselves
onAnswers({
  state(st, delta) {
    const bad = delta ? deltaMismatches(delta.changes) : mismatches(st);  // a delta: what it brought
    if (bad.length) status(`the editor sent a state this page does not understand: ${bad.slice(0, 3).join("; ")}`, "error");
    const before = ui.cpById;
    takeState(st);
    ui.plan = mergePlans(ui.plan, delta && !bad.length ? redrawPlan(delta.changes, before, ui.cpById) : null);
    if (!ui.view.fitted) { fit(); ui.view.fitted = true; }
    document.body.dataset.version = String(st.version);
    document.title = `${st.dirty ? "● " : ""}${st.file} — fesinc editor`;
    if (!editing) { panels.panels(); render(); }
    if (st.recovery) panels.offerRecovery();
    if (st.notice && st.notice !== noticeShown) { noticeShown = st.notice; status(st.notice, "error"); }
    if (st.audio) loadAudio(render);
    $("view3d-row").hidden = !st.face_model;
  },
  lost() { status("lost the connection to the editor: is 'fesinc edit' still running?", "error"); },
  refused(msg) { status(msg, "error"); },
});

/** Run an edit; report success or the refusal (with the conflict drawn on the curves).
 *  `settle(r)` runs on the answer before the one redraw (a drag ends there). */
async function edit(op, body, done, settle) {
  editing++;
  let r;
  try { r = await api(op, body); } finally { editing--; }
  if (settle) settle(r);
  if (r.status === 200) {
    ui.conflict = null;
    if (done) status(typeof done === "function" ? done(r.data) : done, "ok");
    if (r.data.warnings) status(r.data.warnings.join(" · "), "warn");
  } else if (r.status === 409 && r.data.conflict) {
    ui.conflict = { ids: r.data.conflict, cps: r.data.conflict_cps || [], error: r.data.error,
      texts: r.data.texts || {}, attempt: body && body.constraint ? panels.attemptCps(body.constraint) : [] };
    ui.why = null;
    status(`Refused: ${r.data.error}`, "error");
  } else if (r.status !== 0 && r.status !== 403) {
    status(r.data.error || `failed (${r.status})`, "error");
  }
  render(); panels.panels(); panels.banner(); panels.whyBox();  // the score first: it reads sizes
  return r;
}

// ---------------------------------------------------------------- live re-solve of a drag
const live = previews({ ask: (body) => askServer("preview", body), drag: () => ui.drag,
  point: (id) => ui.cpById.get(id), shown: redrawDrag, enabled: () => $("live").checked, times: ui.timings.preview });
const dragBody = (d) => liveBody(d, ui.cpById.get(d.id));
const requestPreview = live.request;

// ---------------------------------------------------------------- selection
function selectIds(ids) {
  selectOnly(ids.filter((id) => ui.cpById.has(id)));
  const first = ids.length ? ui.cpById.get(ids[0]) : null;
  if (first && !isShown(first.parameter)) { ui.solo.clear(); ui.hidden.delete(first.parameter); }
  panels.panels(); render();
}
function pick(id) {
  ui.selected = id;
  ui.selection = new Set(id ? [id] : []);
  if ($("add-constraint").open && id) panels.fillSlot(id);
  panels.panels(); render();
}
function toggleInSelection(id) {
  if (ui.selection.has(id)) {
    ui.selection.delete(id);
    if (ui.selected === id) ui.selected = ui.selection.size ? [...ui.selection][0] : null;
  } else { ui.selection.add(id); ui.selected = id; }
  panels.panels(); render();
}
const selectable = (c) => isShown(c.parameter) && !ui.locked.has(c.parameter);
const selectedCps = () => [...ui.selection].map((id) => ui.cpById.get(id)).filter(Boolean);

// ---------------------------------------------------------------- the pointer on the lanes
function laneButton(target) {
  const g = target.closest && target.closest("[data-solo],[data-hide],[data-lock],[data-unzoom]");
  if (!g) return false;
  const toggle = (set, name) => (set.has(name) ? set.delete(name) : set.add(name));
  if (g.dataset.solo) toggle(ui.solo, g.dataset.solo);
  else if (g.dataset.hide) toggle(ui.hidden, g.dataset.hide);
  else if (g.dataset.lock) toggle(ui.locked, g.dataset.lock);
  else if (g.dataset.unzoom) ui.zoom.delete(g.dataset.unzoom);
  for (const id of [...ui.selection]) if (!selectable(ui.cpById.get(id))) ui.selection.delete(id);
  if (ui.selected && !ui.selection.has(ui.selected)) ui.selected = null;
  panels.panels(); render();
  return true;
}

let spaceHeld = false;
function onPointerDown(ev) {
  if (!ui.S) return;
  const p = svgPoint(ev);
  const capture = () => $("score").setPointerCapture(ev.pointerId);
  if (ev.button === 1 || (spaceHeld && ev.button === 0)) {  // pan
    ev.preventDefault();
    ui.pan = { x0: p.x, t0: ui.view.t0, t1: ui.view.t1, moved: true };
    capture(); return;
  }
  if (ev.button !== 0) return;
  if (laneButton(ev.target)) return;
  const cpId = ev.target.dataset ? ev.target.dataset.cp : undefined;
  const mod = ev.shiftKey || ev.ctrlKey || ev.metaKey;
  if (cpId) {
    ev.preventDefault();
    const c = ui.cpById.get(cpId);
    if (ui.locked.has(c.parameter)) { status(`lane ${c.parameter} is locked (L in its label)`, "warn"); return; }
    if (mod && !ev.altKey) { toggleInSelection(cpId); return; }
    if (ui.selection.size > 1 && ui.selection.has(cpId) && !ev.altKey) {
      startGroup(cpId, p); capture(); return;
    }
    ui.drag = { id: cpId, x0: p.x, y0: p.y, ox: tx(c.t) - p.x, oy: vy(c.parameter, c.v) - p.y,
      t: c.t, v: c.v, tText: c.t_text, vText: c.v_text, moved: false, alt: ev.altKey, limitT: null, limitV: null, was: ui.selected };
    if (!ev.altKey && ui.selected !== cpId) { ui.selected = cpId; ui.selection = new Set([cpId]); panels.inspector(); }
    capture(); return;
  }
  if (p.x <= LABEL_W) return;
  if (mod) { ui.box = { x0: p.x, y0: p.y, x1: p.x, y1: p.y, add: true }; capture(); return; }
  // a second press near the first, soon after it: a double-click (the redraw between the
  // two clicks replaces the element under the pointer, so the browser's dblclick is unreliable)
  const now = performance.now(), last = ui.lastDown;
  if (last && now - last.time < 450 && Math.hypot(p.x - last.x, p.y - last.y) < 6) {
    ui.lastDown = null;
    addPointAt(p);
    return;
  }
  ui.lastDown = { time: now, x: p.x, y: p.y };
  ui.pan = { x0: p.x, t0: ui.view.t0, t1: ui.view.t1, moved: false };
  capture();
}

function onPointerMove(ev) {
  if (!ui.S) return;
  const p = svgPoint(ev);
  if (ui.group) { moveGroup(ev, p); return; }
  const d = ui.drag;
  if (d) {
    if (!d.moved && Math.hypot(p.x - d.x0, p.y - d.y0) < 3) return;
    d.moved = true;
    const c = ui.cpById.get(d.id);
    let px = p.x, py = p.y;
    if (ev.shiftKey) { if (Math.abs(p.x - d.x0) > Math.abs(p.y - d.y0)) py = d.y0; else px = d.x0; }
    const ct = clampTo(xt(px + d.ox), bound(ui.S, `${c.id}.t`), snapFps());
    const cv = clampTo(yv(c.parameter, py + d.oy), bound(ui.S, `${c.id}.v`), null);
    // a coordinate the pointer has not really moved along keeps its exact value
    const sameT = Math.abs(px - d.x0) < 3, sameV = Math.abs(py - d.y0) < 3;
    d.t = sameT ? c.t : ct.x; d.tText = sameT ? c.t_text : ct.text; d.limitT = sameT ? null : ct.limit;
    d.v = sameV ? c.v : cv.x; d.vText = sameV ? c.v_text : cv.text; d.limitV = sameV ? null : cv.limit;
    redrawDrag();
    ui.timings.feedback.push(performance.now() - ev.timeStamp);
    requestPreview();
    if (ui.selected === d.id && $("insp-t")) { $("insp-t").value = d.tText; $("insp-v").value = d.vText; }
    return;
  }
  if (ui.box) { ui.box.x1 = p.x; ui.box.y1 = p.y; render(); return; }
  if (ui.pan) {
    const dt = ((p.x - ui.pan.x0) / score.plotW()) * (ui.pan.t1 - ui.pan.t0);
    if (Math.abs(p.x - ui.pan.x0) > 3) ui.pan.moved = true;
    if (ui.pan.moved) { ui.view.t0 = ui.pan.t0 - dt; ui.view.t1 = ui.pan.t1 - dt; clampView(); render(); }
  }
}

async function onPointerUp(ev) {
  if (ui.group) { await releaseGroup(ev); return; }
  if (ui.box) {
    const b = ui.box; ui.box = null;
    const pts = [];
    for (const c of ui.S.cps) if (selectable(c)) pts.push({ id: c.id, x: tx(c.t), y: vy(c.parameter, c.v) });
    const ids = inBox(pts, { x: b.x0, y: b.y0 }, { x: b.x1, y: b.y1 });
    for (const id of ids) ui.selection.add(id);
    if (ids.length && !ui.selected) ui.selected = ids[0];
    status(`${ui.selection.size} key${ui.selection.size === 1 ? "" : "s"} selected`, "ok");
    panels.panels(); render(); return;
  }
  if (ui.pan) {
    const wasClick = !ui.pan.moved; ui.pan = null;
    if (wasClick && (ui.selected || ui.selection.size || ui.selectedConstraint)) {
      ui.selected = null; ui.selection.clear(); ui.selectedConstraint = null; panels.panels(); render();
    }
    return;
  }
  const d = ui.drag;
  if (!d) return;
  if (!d.moved) {
    ui.drag = null;
    if (d.alt || ev.altKey) { toggleFreeze(d.id, ""); return; }
    pick(d.id);
    return;
  }
  const body = dragBody(d);
  ui.selected = d.id;
  if (body.t === undefined && body.v === undefined) { ui.drag = null; render(); return; }
  const released = performance.now();
  const r = await edit("move", body, null, () => { ui.drag = null; });
  ui.timings.redraw.push(performance.now() - released);
  painted(released);
  if (r.status === 200 && r.data.move) {
    const n = r.data.move.changed.length;
    status(`moved ${d.id}; the strategy re-solved ${n} other variable${n === 1 ? "" : "s"}`, "ok");
    const limit = d.limitT ? [`${d.id}.t`, d.limitT] : d.limitV ? [`${d.id}.v`, d.limitV] : null;
    ui.why = null;
    if (limit) explain(limit[0], limit[1]);
  }
  panels.whyBox();
}

/** Note when the frame after a release's redraw has been drawn (style, layout and paint
 *  included: the task after the next animation frame's). */
function painted(released) {
  requestAnimationFrame(() => setTimeout(() => ui.timings.painted.push(performance.now() - released)));
}

/** "Why here?": ask which constraints stop `variable` (or a group's common shift,
 *  `group` = its variables) at its `end`, show them. */
async function explain(variable, end, group = null) {
  const w = { variable, end, items: null, group };
  ui.why = w; panels.whyBox();
  delete document.body.dataset.why;  // set again when the answer is shown
  const data = group ? await askServer("group_why", { variables: group, end })
    : await askServer("why", { variable, end });
  if (ui.why !== w) return;
  w.items = data ? data.why : [];
  if (!data) w.note = "the editor could not explain this end.";
  document.body.dataset.why = String(w.items.length);
  panels.whyBox(); render();
}

// ---------------------------------------------------------------- group moves
function startGroup(id, p) {
  const ids = [...ui.selection];
  const g = { id, x0: p.x, y0: p.y, moved: false, axis: null, d: 0, limit: null, domains: { t: null, v: null }, pending: 2 };
  ui.group = g;
  for (const axis of ["t", "v"]) {
    askServer("group_domain", { variables: ids.map((x) => `${x}.${axis}`) }).then((data) => {
      g.pending--;
      if (data) g.domains[axis] = data.group;
      if (ui.group === g && g.moved) render();
    });
  }
}
function moveGroup(ev, p) {
  const g = ui.group;
  if (!g.moved && Math.hypot(p.x - g.x0, p.y - g.y0) < 3) return;
  g.moved = true;
  const dx = p.x - g.x0, dy = p.y - g.y0;
  g.axis = Math.abs(dx) >= Math.abs(dy) ? "t" : "v";
  let d;
  if (g.axis === "t") {
    d = (dx / score.plotW()) * (ui.view.t1 - ui.view.t0);
    if (snapFps()) d = Math.round(d * fps()) / fps();
  } else {
    const c = ui.cpById.get(g.id), [lo, hi] = vrange(c.parameter);
    d = +((-dy / (ui.laneH - 2 * PAD)) * (hi - lo)).toFixed(4);
  }
  const dom = g.domains[g.axis];
  const r = dom ? clampShift(d, dom.lo, dom.hi) : { d, limit: null };
  g.d = r.d; g.limit = r.limit;
  render();
  ui.timings.feedback.push(performance.now() - ev.timeStamp);
}
async function releaseGroup(ev) {
  const g = ui.group;
  if (!g.moved) {
    ui.group = null;
    if (!(ev.shiftKey || ev.ctrlKey || ev.metaKey)) pick(g.id);
    return;
  }
  const dom = g.domains[g.axis];
  let text;
  if (g.limit && dom) text = g.limit === "lo" ? dom.lo_text : dom.hi_text;
  else if (g.axis === "t" && snapFps() && Number.isInteger(fps())) text = frameText(Math.round(g.d * fps()), fps());
  else text = String(+g.d.toFixed(6));
  if (g.d === 0) { ui.group = null; render(); return; }
  const released = performance.now();
  const vars = [...ui.selection].map((x) => `${x}.${g.axis}`);
  const r = await edit("shift_group", { variables: vars, delta: text }, null, () => { ui.group = null; });
  ui.timings.redraw.push(performance.now() - released);
  if (r.status === 200) {
    const n = r.data.move.changed.length;
    status(`moved ${vars.length} keys by ${text}${g.axis === "t" ? " s" : ""}${g.limit ? " (the group's domain end)" : ""}; ` +
      `the strategy re-solved ${n} other variable${n === 1 ? "" : "s"}`, "ok");
    ui.why = null;
    if (g.limit) explain(`${vars.length} keys.${g.axis}`, g.limit, vars);
  }
  panels.whyBox();
}

// ---------------------------------------------------------------- other pointer gestures
function addPointAt(p) {
  const lane = laneAt(p.y);
  if (!lane || p.x < LABEL_W) return;
  if (ui.locked.has(lane)) { status(`lane ${lane} is locked`, "warn"); return; }
  const t = clampTo(xt(p.x), { lo: 0, hi: ui.S.duration, lo_text: "0", hi_text: String(ui.S.duration) }, snapFps());
  const pr = param(lane);
  const v = clampTo(yv(lane, p.y), { lo: pr.lo, hi: pr.hi, lo_text: String(pr.lo), hi_text: String(pr.hi) }, null);
  edit("add_cp", { parameter: lane, t: t.text, v: v.text }, (d) => {
    if (d.selected) { ui.selected = d.selected; ui.selection = new Set([d.selected]); }
    return `added ${d.selected} on ${lane} at ${t.text} s`;
  }).then(panels.panels);
}

function onWheel(ev) {
  if (!ui.S) return;
  const p = svgPoint(ev);
  if (ev.altKey) {  // the lane's value axis
    const lane = laneAt(p.y);
    if (!lane) return;
    ev.preventDefault();
    const [lo, hi] = vrange(lane), vc = yv(lane, p.y), k = ev.deltaY > 0 ? 1.25 : 0.8;
    ui.zoom.set(lane, [vc - (vc - lo) * k, vc + (hi - vc) * k]);
    render();
  } else if (ev.ctrlKey || ev.metaKey) {
    ev.preventDefault();
    zoomAt(ev.deltaY > 0 ? 1.2 : 1 / 1.2, xt(Math.max(p.x, LABEL_W))); render();
  } else if (ev.shiftKey || Math.abs(ev.deltaX) > Math.abs(ev.deltaY)) {
    ev.preventDefault();
    const delta = (ev.shiftKey ? ev.deltaY : ev.deltaX) / score.plotW() * (ui.view.t1 - ui.view.t0);
    ui.view.t0 += delta; ui.view.t1 += delta; clampView(); render();
  }
}

// the ruler: click or drag to move the playhead (it stays in view while the lanes scroll)
function onRulerDown(ev) {
  const p = svgPoint(ev, "ruler");
  if (p.x <= LABEL_W || ev.button !== 0) return;
  ui.scrubbing = true; setPlayhead(xt(p.x));
  $("ruler").setPointerCapture(ev.pointerId);
}
function onRulerMove(ev) { if (ui.scrubbing) setPlayhead(xt(svgPoint(ev, "ruler").x)); }
function onRulerUp() { ui.scrubbing = false; }

function setPlayhead(t) {
  ui.playhead = Math.min(Math.max(0, t), ui.S.duration);
  updatePlayhead();
  if (!ui.playing) syncAudio(false);
  $("insert-block").textContent = `Insert at ${ui.playhead.toFixed(2)} s`;
}
score.onPlayhead(() => { drawFace(); draw3d(); });

// ---------------------------------------------------------------- edits
function toggleFreeze(id, coord) {
  const c = ui.cpById.get(id);
  const entry = coord ? `${id}.${coord}` : id;
  const frozen = coord === "t" ? c.frozen_t : coord === "v" ? c.frozen_v : c.frozen_t && c.frozen_v;
  ui.selected = id;
  return edit(frozen ? "unfreeze" : "freeze", { entry }, `${frozen ? "unfroze" : "froze"} ${entry}`).then(panels.panels);
}

async function deleteSelection() {
  const ids = ui.selection.size ? [...ui.selection] : ui.selected ? [ui.selected] : [];
  if (!ids.length) return;
  const cons = ui.S.constraints.filter((c) => c.cps.some((x) => ids.includes(x)));
  let cascade = false;
  if (cons.length) {
    const what = ids.length === 1 ? ids[0] : `${ids.length} keys`;
    const ok = await panels.ask(`${what} ${ids.length === 1 ? "is" : "are"} named by ${cons.length} constraint${cons.length > 1 ? "s" : ""}` +
      ` (${cons.slice(0, 8).map((c) => c.id).join(", ")}${cons.length > 8 ? ", …" : ""}). Delete them too?`, ["Delete all", "Cancel"]);
    if (ok !== "Delete all") return;
    cascade = true;
  }
  for (const id of ids) {
    if (!ui.cpById.has(id)) continue;
    const r = await edit("delete_cp", { cp: id, cascade }, `deleted ${ids.length === 1 ? id : `${ids.length} keys`}`);
    if (r.status !== 200) break;
  }
  panels.panels();
}

async function typedMove(id) {
  const t = $("insp-t").value.trim(), v = $("insp-v").value.trim();
  const c = ui.cpById.get(id), body = { cp: id };
  if (t && t !== c.t_text) body.t = t;
  if (v && v !== c.v_text) body.v = v;
  if (body.t === undefined && body.v === undefined) return;
  const r = await edit("move", body);
  if (r.status === 200) {
    const a = r.data.move.applied, req = r.data.move.requested;
    const clamped = Object.keys(req).filter((k) => Math.abs(req[k] - a[k]) > 1e-12);
    status(clamped.length ? `moved ${id}; ${clamped.join(", ")} clamped to the domain` : `moved ${id}`, "ok");
  }
  panels.panels();
}

function nudge(dt, dv) {
  const sel = selectedCps();
  if (!sel.length) return;
  if (sel.length > 1) {
    const axis = dt ? "t" : "v", p = param(sel[0].parameter);
    const delta = dt ? frameText(dt, fps()) : String(+((dv * (p.hi - p.lo)) / 100).toFixed(6));
    edit("shift_group", { variables: sel.map((c) => `${c.id}.${axis}`), delta }, `moved ${sel.length} keys by ${delta}`).then(panels.panels);
    return;
  }
  const c = sel[0], p = param(c.parameter), body = { cp: c.id };
  if (dt) body.t = clampTo(c.t + dt / fps(), bound(ui.S, `${c.id}.t`), snapFps()).text;
  if (dv) body.v = clampTo(c.v + dv * (p.hi - p.lo) / 100, bound(ui.S, `${c.id}.v`), null).text;
  edit("move", body).then(panels.panels);
}

async function scaleSelection() {
  const sel = selectedCps();
  if (sel.length < 2) return;
  const factor = $("scale-factor").value.trim();
  const first = sel.reduce((a, c) => (c.t < a.t ? c : a), sel[0]);
  const anchor = $("scale-anchor").value === "playhead" ? String(+ui.playhead.toFixed(6)) : first.t_text;
  await edit("scale_times", { cps: sel.map((c) => c.id), anchor, factor },
    `scaled the times of ${sel.length} keys by ${factor} about ${anchor} s`);
  panels.panels();
}
function copyKeys() {
  ui.clipboard = selectedCps().map((c) => ({ parameter: c.parameter, t: c.t, v: c.v, v_text: c.v_text }));
  status(`copied ${ui.clipboard.length} key${ui.clipboard.length === 1 ? "" : "s"}`, "ok");
  panels.selectionPanel();
}
async function pasteKeys() {
  if (!ui.clipboard.length) return;
  const at = snapFps() ? Math.round(ui.playhead * fps()) / fps() : ui.playhead;
  const r = await edit("add_cps", { points: pastePoints(ui.clipboard, at) },
    (d) => `pasted ${d.selected.length} key${d.selected.length === 1 ? "" : "s"} at ${at.toFixed(2)} s`);
  if (r.status === 200) selectIds(r.data.selected);
}
function keyAtPlayhead() {
  const c = ui.selected && ui.cpById.get(ui.selected);
  if (!c) { status("select a key on the lane to key first", "warn"); return; }
  const t = clampTo(ui.playhead, { lo: 0, hi: ui.S.duration, lo_text: "0", hi_text: String(ui.S.duration) }, snapFps());
  const v = String(+score.curveValue(c.parameter, t.x).toFixed(6));
  edit("add_cp", { parameter: c.parameter, t: t.text, v }, (d) => {
    if (d.selected) { ui.selected = d.selected; ui.selection = new Set([d.selected]); }
    return `keyed ${c.parameter} at ${t.text} s`;
  }).then(panels.panels);
}
async function insertBlock(_, name) {
  const block = name || $("block").value, at = String(+ui.playhead.toFixed(3));
  await edit("insert_block", { block, at }, (d) => (d.shifted
    ? `inserted ${d.instance} at ${d.at_text} s: at ${at} s its keys would collide with existing ones, so it moved to the nearest start that fits`
    : `inserted ${d.instance} at ${at} s`));
  panels.panels();
}

async function importLipSync(ev) {
  const file = ev.target.files && ev.target.files[0];
  if (!file) return;
  const text = await file.text();
  ev.target.value = "";
  await edit("import_rhubarb", { text, name: file.name },
    (d) => `imported ${file.name}: ${d.cues} mouth cues as viseme blocks`);
  panels.panels();
}

function undo() {
  const label = ui.S && ui.S.undo_label;
  edit("undo", {}, (d) => (d.done ? `undid ${label}` : "nothing to undo")).then(panels.panels);
}
function redo() {
  const label = ui.S && ui.S.redo_label;
  edit("redo", {}, (d) => (d.done ? `redid ${label}` : "nothing to redo")).then(panels.panels);
}
function save() { edit("save", {}, (d) => `saved ${d.saved}`); }

async function saveAs() {
  const typed = window.prompt(`Save as: a file name in ${ui.S.folder}, or an absolute path`, ui.S.file);
  if (!typed) return;
  const body = { path: typed };
  for (;;) {
    const r = await api("save_as", body);
    if (r.status === 200) { status(`saved ${r.data.saved}`, "ok"); ui.conflict = null; return; }
    if (r.status === 409 && r.data.exists && !body.overwrite) {
      if ((await panels.ask(`${r.data.exists} exists. Replace it?`, ["Replace", "Cancel"])) !== "Replace") return;
      body.overwrite = true; continue;
    }
    if (r.status === 400 && /confirm/.test(r.data.error || "") && !body.outside_ok) {
      if ((await panels.ask(`${r.data.error.replace(/; confirm.*/, "")}. Save there anyway?`, ["Save there", "Cancel"])) !== "Save there") return;
      body.outside_ok = true; continue;
    }
    status(r.data.error || `save as failed (${r.status})`, "error");
    return;
  }
}

// ---------------------------------------------------------------- playback
let lastFrame = 0;
function span() { return ui.range || [0, ui.S.duration]; }
function frame(now) {
  if (!ui.playing) return;
  const dt = ((now - lastFrame) / 1000) * ui.speed;
  lastFrame = now;
  const [a, b] = span();
  const heard = audioTime();
  let t = heard !== null && !ui.range ? heard : ui.playhead + dt;
  if (t > b || t < a) { t = a; if (heard !== null) syncAudio(true); }
  ui.playhead = t; updatePlayhead();
  requestAnimationFrame(frame);
}
function togglePlay() {
  ui.playing = !ui.playing;
  $("play").textContent = ui.playing ? "❚❚" : "▶";
  if (ui.playing) {
    const [a, b] = span();
    if (ui.playhead < a || ui.playhead >= b) ui.playhead = a;
    lastFrame = performance.now(); requestAnimationFrame(frame);
  }
  syncAudio(ui.playing);
}
function stepFrame(k) {
  const f = Math.round(ui.playhead * fps()) + k;
  setPlayhead(f / fps());
}

// ---------------------------------------------------------------- keyboard
function isTyping(e) {
  const t = e.target;
  return t && (t.tagName === "INPUT" || t.tagName === "SELECT" || t.tagName === "TEXTAREA");
}
const ACTIONS = {
  play: togglePlay, undo, redo, save, delete: deleteSelection,
  freeze: () => ui.selected && toggleFreeze(ui.selected, ""),
  selectAll: () => { selectIds(ui.S.cps.filter(selectable).map((c) => c.id)); status(`${ui.selection.size} keys selected`, "ok"); },
  deselect: () => { ui.conflict = null; ui.why = null; ui.selected = null; ui.selection.clear(); ui.selectedConstraint = null; panels.panels(); render(); },
  copy: copyKeys, paste: pasteKeys, key: keyAtPlayhead,
  duplicate: () => { if (ui.selection.size) { copyKeys(); pasteKeys(); } },
  frameAll: () => { fit(); render(); },
  frameSelected: () => {
    const ts = selectedCps().map((c) => c.t);
    if (ts.length) { frameTimes(Math.min(...ts), Math.max(...ts)); render(); } else { fit(); render(); }
  },
  nextFrame: () => stepFrame(1), prevFrame: () => stepFrame(-1),
  nudgeUp: (e) => nudge(0, e.shiftKey ? 10 : 1), nudgeDown: (e) => nudge(0, e.shiftKey ? -10 : -1),
  nudgeLeft: (e) => nudge(e.shiftKey ? -10 : -1, 0), nudgeRight: (e) => nudge(e.shiftKey ? 10 : 1, 0),
  help: () => panels.showHelp($("help-overlay").hidden),
};
function onKey(e) {
  if (e.key === " " && !isTyping(e)) spaceHeld = true;
  if (e.key === "Escape" && (ui.drag || ui.group || ui.box)) { ui.drag = null; ui.group = null; ui.box = null; render(); return; }
  if (e.key === "Escape" && !$("help-overlay").hidden) { panels.showHelp(false); return; }
  const mod = e.ctrlKey || e.metaKey;
  if (isTyping(e) && !(mod && e.key.toLowerCase() === "s") && e.key !== "Escape") return;
  // Shift with a key bound without it: the same action, ten times (nudges)
  const name = actionFor(ui.keymap, e) || (e.shiftKey ? actionFor(ui.keymap,
    { key: e.key, code: e.code, ctrlKey: e.ctrlKey, metaKey: e.metaKey, altKey: e.altKey, shiftKey: false }) : null);
  if (!name) return;
  if (name === "key" && !ui.selected) return;
  e.preventDefault();
  ACTIONS[name](e);
}

// ---------------------------------------------------------------- wiring
function wire() {
  const svg = $("score");
  svg.addEventListener("pointerdown", onPointerDown);
  svg.addEventListener("pointermove", onPointerMove);
  svg.addEventListener("pointerup", onPointerUp);
  svg.addEventListener("pointercancel", () => { ui.drag = null; ui.group = null; ui.pan = null; ui.box = null; render(); });
  svg.addEventListener("wheel", onWheel, { passive: false });
  svg.addEventListener("auxclick", (e) => e.preventDefault());
  const ruler = $("ruler");
  ruler.addEventListener("pointerdown", onRulerDown);
  ruler.addEventListener("pointermove", onRulerMove);
  ruler.addEventListener("pointerup", onRulerUp);
  $("undo").onclick = undo; $("redo").onclick = redo;
  $("save").onclick = save; $("save-as").onclick = saveAs;
  $("play").onclick = togglePlay;
  $("prev-frame").onclick = () => stepFrame(-1);
  $("next-frame").onclick = () => stepFrame(1);
  $("speed").onchange = (e) => { ui.speed = +e.target.value; syncAudio(ui.playing); };
  $("range-in").onclick = () => { const b = ui.range ? ui.range[1] : ui.S.duration; ui.range = [Math.min(ui.playhead, b - 1 / fps()), b]; render(); };
  $("range-out").onclick = () => { const a = ui.range ? ui.range[0] : 0; ui.range = [a, Math.max(ui.playhead, a + 1 / fps())]; render(); };
  $("range-clear").onclick = () => { ui.range = null; render(); };
  const pivot = () => (ui.playhead >= ui.view.t0 && ui.playhead <= ui.view.t1 ? ui.playhead : (ui.view.t0 + ui.view.t1) / 2);
  $("zoom-in").onclick = () => { zoomAt(1 / 1.5, pivot()); render(); };
  $("zoom-out").onclick = () => { zoomAt(1.5, pivot()); render(); };
  $("zoom-fit").onclick = ACTIONS.frameAll;
  $("frame-selected").onclick = ACTIONS.frameSelected;
  $("normalize").onchange = (e) => { ui.normalize = e.target.checked; ui.zoom.clear(); render(); };
  $("lane-filter").oninput = (e) => { ui.filter = e.target.value; render(); panels.toolbar(); };
  $("lanes-hidden").onclick = () => { ui.hidden.clear(); render(); panels.toolbar(); };
  $("all-domains").onchange = render;
  $("only-selected").onchange = panels.constraintList;
  $("scrub").oninput = (e) => setPlayhead((+e.target.value / 1000) * ui.S.duration);
  $("backend").onchange = (e) => edit("backend", { name: e.target.value }, `backend: ${e.target.value}`);
  $("order").onchange = (e) => edit("strategy", { order: e.target.value }, `order: ${e.target.value}`);
  $("value").onchange = (e) => edit("strategy", { value: e.target.value }, `value choice: ${e.target.value}`);
  $("insert-block").onclick = insertBlock;
  $("lipsync-file").onchange = importLipSync;
  $("scale-times").onclick = scaleSelection;
  $("copy-keys").onclick = copyKeys;
  $("paste-keys").onclick = pasteKeys;
  $("character").onchange = (e) => { ui.character = e.target.value; drawFace(); draw3d(); };
  $("view3d").onchange = async (e) => {
    $("face3d").hidden = !e.target.checked;
    $("face").style.display = e.target.checked ? "none" : "";  // an SVG element has no .hidden
    if (e.target.checked) await load3d();
    draw3d();
  };
  $("keymap").onchange = (e) => { ui.keymap = e.target.value; localStorage.setItem("fesinc-keymap", ui.keymap); panels.showHelp(!$("help-overlay").hidden); };
  $("help-button").onclick = () => panels.showHelp($("help-overlay").hidden);
  $("help-close").onclick = () => panels.showHelp(false);
  $("add-type").onchange = () => panels.slots(true);
  $("conflict-close").onclick = () => { ui.conflict = null; status("", ""); panels.banner(); render(); panels.constraintList(); panels.requirementList(); };
  $("why-close").onclick = () => { ui.why = null; panels.whyBox(); render(); };
  $("add-form").addEventListener("submit", panels.submitConstraint);
  $("req-form").addEventListener("submit", panels.submitRequirement);
  $("req-type").onchange = panels.requirementFields;
  panels.requirementFields();
  $("add-constraint").addEventListener("toggle", () => panels.slots(true));
  window.addEventListener("resize", render);
  document.addEventListener("keydown", onKey);
  document.addEventListener("keyup", (e) => { if (e.key === " ") spaceHeld = false; });
  window.addEventListener("beforeunload", (e) => { if (ui.S && ui.S.dirty) { e.preventDefault(); e.returnValue = ""; } });
  const saved = localStorage.getItem("fesinc-keymap");
  if (saved && panels.presets().includes(saved)) ui.keymap = saved;
  $("keymap").value = ui.keymap;
}

Object.assign(act, { edit, render, toggleFreeze, deleteSelection, typedMove, selectIds,
  duplicateInstance: (inst) => insertBlock(null, inst.block) });

// Another tab on the same editor may have changed the state: poll cheaply when idle.
setInterval(async () => {
  if (!ui.S || busy() || ui.drag || ui.group || document.hidden) return;
  await poll(() => !ui.drag && !ui.group);
}, 2000);

window.fesincEditor = {
  state: () => ui.S, idle, select: pick, selection: () => [...ui.selection].sort(), setPlayhead,
  playhead: () => ui.playhead,
  // true when the live re-solve shows the dragged point's current position, and a group
  // drag knows its domains
  previewSettled: () => live.settled() && (!ui.group || ui.group.pending === 0),
  traffic: () => traffic,
  zoomTo: (t0, t1) => { ui.view.t0 = t0; ui.view.t1 = t1; clampView(); render(); },
  timings: () => ui.timings, lastRender: () => ui.lastRender, morphs: () => weights.now,
  debug: () => JSON.stringify({ drag: ui.drag, group: ui.group, laneH: ui.laneH, width: ui.width, pan: ui.pan }),
};
wire();
if (!token()) status("no token in the address: open the URL that 'fesinc edit' printed", "error");
api("state");
