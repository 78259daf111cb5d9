/* The score: the ruler (seconds, frames, the waveform, the playhead's head) in its own
 * SVG that stays in view, and the lanes (curves, domain bars, points, links) below it,
 * which scroll. Drawing only: the pointer is handled in app.js. */

import { ui } from "./ui.js";
import { bound } from "./state.js";
import { valueAt, tickStep, valueTicks } from "./timing.js";
import { draggedAt } from "./live.js";
import { sameKey } from "./redraw.js";

const NS = "http://www.w3.org/2000/svg";
export const LABEL_W = 150, RULER_H = 34, WAVE_H = 34, PAD = 12, RIGHT = 16;
const COLORS = ["#ff8a65", "#ffb74d", "#4fc3f7", "#4dd0e1", "#ba68c8", "#9575cd",
  "#81c784", "#aed581", "#f06292", "#e57373", "#64b5f6", "#dce775"];
const $ = (id) => document.getElementById(id);
const hooks = { playhead: () => {} };
export function onPlayhead(fn) { hooks.playhead = fn; }

export function el(name, attrs, parent) {
  const e = document.createElementNS(NS, name);
  for (const k in attrs) e.setAttribute(k, attrs[k]);
  if (parent) parent.appendChild(e);
  return e;
}
export const fmt = (x, d = 3) => (x === null || x === undefined ? "∞" : (+x.toFixed(d)).toString());
export const param = (name) => ui.S.parameters[ui.paramIndex.get(name)];
export const colorOf = (name) => COLORS[ui.paramIndex.get(name) % COLORS.length];

// ---------------------------------------------------------------- lanes shown
let laneIdx = new Map(), shown = [];
/** The parameters drawn, in order: the filter, hidden and solo lanes applied. */
export function visibleParams() {
  const f = ui.filter.trim().toLowerCase();
  return ui.S.parameters.filter((p) => (!f || p.name.toLowerCase().includes(f)) && !ui.hidden.has(p.name) &&
    (!ui.solo.size || ui.solo.has(p.name)));
}
export const isShown = (pname) => laneIdx.has(pname);
export const rulerHeight = () => RULER_H + (ui.peaks ? WAVE_H : 0);

// ---------------------------------------------------------------- geometry
export const plotW = () => Math.max(50, ui.width - LABEL_W - RIGHT);
export const tx = (t) => LABEL_W + ((t - ui.view.t0) / (ui.view.t1 - ui.view.t0)) * plotW();
export const xt = (x) => ui.view.t0 + ((x - LABEL_W) / plotW()) * (ui.view.t1 - ui.view.t0);
export const laneTop = (i) => i * ui.laneH;
/** The value range a lane shows: zoomed, normalized to its keys, or the parameter's range. */
export function vrange(pname) {
  const z = ui.zoom.get(pname);
  if (z) return z;
  const p = param(pname);
  if (ui.normalize) {
    const vs = (ui.lanes.get(pname) || []).map((c) => c.v);
    if (vs.length) {
      let lo = Math.min(...vs), hi = Math.max(...vs);
      if (hi - lo < 1e-9 * (p.hi - p.lo || 1)) { lo -= 0.05 * (p.hi - p.lo || 1); hi += 0.05 * (p.hi - p.lo || 1); }
      const m = 0.08 * (hi - lo);
      return [lo - m, hi + m];
    }
  }
  return [p.lo, p.hi];
}
export function vy(pname, v) {
  const [lo, hi] = vrange(pname), i = laneIdx.get(pname) ?? 0;
  return laneTop(i) + PAD + ((hi - v) / (hi - lo || 1)) * (ui.laneH - 2 * PAD);
}
export function yv(pname, y) {
  const [lo, hi] = vrange(pname), i = laneIdx.get(pname) ?? 0;
  return hi - ((y - laneTop(i) - PAD) / (ui.laneH - 2 * PAD)) * (hi - lo);
}
export function laneAt(y) {
  const i = Math.floor(y / ui.laneH);
  return i >= 0 && i < shown.length ? shown[i].name : null;
}
/** Pointer position in the lanes' SVG (and in the ruler's). */
export function svgPoint(ev, id = "score") {
  const r = $(id).getBoundingClientRect();
  return { x: ev.clientX - r.left, y: ev.clientY - r.top };
}

export function fit() {
  const d = ui.S ? ui.S.duration : 10;
  ui.view.t0 = -0.01 * d; ui.view.t1 = d * 1.01;
}
export function clampView() {
  const d = ui.S.duration, span = ui.view.t1 - ui.view.t0, margin = 0.05 * d;
  if (ui.view.t0 < -margin) { ui.view.t0 = -margin; ui.view.t1 = ui.view.t0 + span; }
  if (ui.view.t1 > d + margin) { ui.view.t1 = d + margin; ui.view.t0 = ui.view.t1 - span; }
}
export function zoomAt(factor, tc) {
  let span = (ui.view.t1 - ui.view.t0) * factor;
  span = Math.min(Math.max(span, 0.2), ui.S.duration * 1.2);
  const k = (tc - ui.view.t0) / (ui.view.t1 - ui.view.t0);
  ui.view.t0 = tc - k * span; ui.view.t1 = ui.view.t0 + span;
  clampView();
}
/** Frame the times [a, b] with a margin (frame selected / frame all). */
export function frameTimes(a, b) {
  const span = Math.max(b - a, 0.2), m = 0.08 * span;
  ui.view.t0 = a - m; ui.view.t1 = b + m;
  clampView();
}

/** A lane's points; while dragging, the dragged point (or group) where it is dragged and
 *  the others where the live re-solve (the server's preview) would put them. */
export function lanePoints(pname) {
  const list = ui.lanes.get(pname) || [];
  const d = ui.drag, g = ui.group;
  if (g && g.moved) {
    return list.map((c) => (ui.selection.has(c.id)
      ? { ...c, t: c.t + (g.axis === "t" ? g.d : 0), v: c.v + (g.axis === "v" ? g.d : 0) } : c))
      .sort((a, b) => a.t - b.t);
  }
  if (!d && ui.controlPreview) {  // a control slider being dragged: the live re-solve
    const cv = ui.controlPreview;
    return list.map((c) => (cv[c.id] ? { ...c, t: cv[c.id][0], v: cv[c.id][1], previewed: true } : c))
      .sort((a, b) => a.t - b.t);
  }
  if (!d || !d.moved) return list;
  const pv = d.preview || {};
  let changed = false;
  const out = list.map((c) => {
    if (c.id === d.id) { changed = true; return { ...c, ...draggedAt(d, c) }; }
    const p = pv[c.id];
    if (p) { changed = true; return { ...c, t: p[0], v: p[1], previewed: true }; }
    return c;
  });
  return changed ? out.sort((a, b) => a.t - b.t) : list;
}
export const curveValue = (pname, t) => valueAt(lanePoints(pname), t, param(pname).neutral);

// ---------------------------------------------------------------- the ruler
function drawRuler() {
  const S = ui.S, svg = $("ruler"), h = rulerHeight(), width = ui.width;
  svg.setAttribute("height", h);
  svg.setAttribute("viewBox", `0 0 ${width} ${h}`);
  svg.textContent = "";
  const defs = el("defs", {}, svg);
  const clip = el("clipPath", { id: "ruler-clip" }, defs);
  el("rect", { x: LABEL_W, y: 0, width: plotW() + RIGHT, height: h }, clip);
  el("rect", { class: "label-bg", x: 0, y: 0, width: LABEL_W, height: h }, svg);
  el("text", { class: "ruler-text", x: 12, y: 14 }, svg).textContent = `${S.duration} s · ${S.fps} fps`;
  el("text", { class: "ruler-text", x: 12, y: 28 }, svg).textContent =
    `${visibleParams().length} of ${S.parameters.length} lanes`;
  const g = el("g", { "clip-path": "url(#ruler-clip)" }, svg);
  el("rect", { class: "ruler-bg", id: "ruler-bg", x: LABEL_W, y: 0, width: plotW() + RIGHT, height: h }, g);
  if (ui.range) {
    const [a, b] = ui.range;
    el("rect", { class: "range", id: "play-range", x: tx(a), y: 0, width: Math.max(1, tx(b) - tx(a)), height: RULER_H }, g);
  }
  const step = tickStep(plotW() / (ui.view.t1 - ui.view.t0), S.fps);
  for (let t = Math.ceil(ui.view.t0 / step) * step; t <= ui.view.t1 + 1e-9; t += step) {
    const x = tx(t);
    el("line", { class: "grid major", x1: x, x2: x, y1: RULER_H - 8, y2: RULER_H }, g);
    el("text", { class: "ruler-text", x: x + 3, y: 12 }, g).textContent = step < 1 ? `${+t.toFixed(2)}` : `${+t.toFixed(0)}s`;
    el("text", { class: "frame-text", x: x + 3, y: 25 }, g).textContent = `f${Math.round(t * S.fps)}`;
  }
  if (ui.peaks) {
    const { min, max, duration } = ui.peaks, n = min.length, y0 = RULER_H + WAVE_H / 2, a = WAVE_H / 2 - 2;
    let d = "";
    const x0 = Math.max(LABEL_W, tx(0)), x1 = Math.min(width, tx(duration));
    for (let x = Math.floor(x0); x <= x1; x += 1) {
      const k = Math.min(n - 1, Math.max(0, Math.floor((xt(x) / duration) * n)));
      d += `M${x},${y0 - max[k] * a}V${y0 - min[k] * a}`;
    }
    el("path", { class: "wave", id: "waveform", d }, g);
  }
  el("path", { class: "playhead-head", id: "playhead-head" }, svg);
}

// ---------------------------------------------------------------- the lanes
/** Draw the score. With `ui.plan` (the lanes the states since the last drawing changed,
 *  redraw.js) and nothing else changed since the last whole drawing (its view key), only
 *  those lanes, the lanes a drag moved, the links and the blocks' spans are drawn again,
 *  in place; else all of it. */
export function render() {
  const S = ui.S;
  if (!S) return;
  const started = performance.now();
  const svg = $("score");
  // every size read before anything is drawn: a read after a change forces a layout
  const box = $("score-scroll"), scrolled = [box.scrollTop, box.clientHeight || 700];
  const plan = ui.plan;
  ui.plan = undefined;
  if (plan && $("plot") && sameKey(drawn, viewKey(svg.clientWidth || 900, scrolled))) {
    redrawLanes(new Set([...plan, ...touched]));
    ui.lastRender = performance.now() - started;
    return;
  }
  ui.width = svg.clientWidth || 900;
  shown = visibleParams();
  laneIdx = new Map(shown.map((p, i) => [p.name, i]));
  const rulerWas = +($("ruler").getAttribute("height") || rulerHeight());
  drawRuler();  // first: its height decides the lanes' room (less what it grew by)
  const room = scrolled[1] - 10 - (rulerHeight() - rulerWas);
  ui.laneH = Math.max(78, Math.min(150, Math.floor(room / Math.max(1, shown.length))));
  const width = ui.width, laneH = ui.laneH, height = shown.length * laneH + 8;
  const inView = lanesInView(S, laneH, scrolled);
  svg.setAttribute("height", height);
  svg.setAttribute("viewBox", `0 0 ${width} ${height}`);
  svg.textContent = "";
  const defs = el("defs", {}, svg);
  const clip = el("clipPath", { id: "plot-clip" }, defs);
  el("rect", { x: LABEL_W, y: 0, width: plotW() + RIGHT, height }, clip);

  shown.forEach((p, i) => {
    el("rect", { class: `lane-bg${i % 2 ? " alt" : ""}${ui.locked.has(p.name) ? " locked" : ""}`, x: 0, y: laneTop(i),
      width, height: laneH, "data-lane": p.name }, svg);
  });
  const plot = el("g", { "clip-path": "url(#plot-clip)", id: "plot" }, svg);
  const step = tickStep(plotW() / (ui.view.t1 - ui.view.t0), S.fps);
  for (let t = Math.ceil(ui.view.t0 / step) * step; t <= ui.view.t1 + 1e-9; t += step) {
    const x = tx(t), major = Math.abs(t / (step * 5) - Math.round(t / (step * 5))) < 1e-6;
    el("line", { class: `grid${major ? " major" : ""}`, x1: x, x2: x, y1: 0, y2: height }, plot);
  }
  if (ui.range) {  // outside the playback range: shaded
    const [a, b] = ui.range;
    el("rect", { class: "out-of-range", x: LABEL_W, y: 0, width: Math.max(0, tx(a) - LABEL_W), height }, plot);
    el("rect", { class: "out-of-range", x: tx(b), y: 0, width: Math.max(0, width - tx(b)), height }, plot);
  }
  el("rect", { x: tx(S.duration), y: 0, width: Math.max(0, tx(ui.view.t1) - tx(S.duration) + RIGHT), height, fill: "rgba(0,0,0,0.28)" }, plot);
  el("rect", { x: LABEL_W, y: 0, width: Math.max(0, tx(0) - LABEL_W), height, fill: "rgba(0,0,0,0.28)" }, plot);

  drawBlocks(el("g", { id: "blocks" }, plot));
  const look = looks();
  laneEls = new Map();
  for (const p of shown) if (inView(p.name)) laneEls.set(p.name, [plot.appendChild(drawLane(p, look)), null]);
  drawLinks(el("g", { id: "links" }, plot));
  if (ui.group && ui.group.moved && ui.group.domains[ui.group.axis]) drawGroupDomain(plot);
  for (const [name, els] of laneEls) els[1] = plot.appendChild(drawPoints(param(name), look));

  if (ui.drag && ui.drag.moved) drawDragTip(plot);
  if (ui.group && ui.group.moved) drawGroupTip(plot);
  if (ui.box) {
    const b = ui.box;
    el("rect", { class: "box-select", id: "box-select", x: Math.min(b.x0, b.x1), y: Math.min(b.y0, b.y1),
      width: Math.abs(b.x1 - b.x0), height: Math.abs(b.y1 - b.y0) }, svg);
  }

  // labels column (drawn last so that it covers panned content): name, value, ticks, S/H/L
  valueEls = new Map();
  el("rect", { class: "label-bg", x: 0, y: 0, width: LABEL_W, height }, svg);
  shown.forEach((p, i) => {
    if (!inView(p.name)) return;
    const y = laneTop(i);
    el("rect", { x: 0, y, width: 4, height: laneH, fill: colorOf(p.name) }, svg);
    el("text", { class: "lane-label", x: 12, y: y + 18 }, svg).textContent = p.name;
    valueEls.set(p.name, el("text", { class: "lane-value", x: 12, y: y + 34, "data-value": p.name }, svg));
    const [lo, hi] = vrange(p.name);
    for (const v of valueTicks(lo, hi, Math.max(2, Math.floor(laneH / 30)))) {
      const yy = vy(p.name, v);
      if (yy < y + 4 || yy > y + laneH - 2) continue;
      el("text", { class: "value-tick", x: LABEL_W - 4, y: yy + 3, "text-anchor": "end" }, svg).textContent = fmt(v, 2);
      el("line", { class: "value-tick-line", x1: LABEL_W - 2, x2: LABEL_W, y1: yy, y2: yy }, svg);
    }
    const buttons = [["S", "solo", ui.solo], ["H", "hide", ui.hidden], ["L", "lock", ui.locked]];
    buttons.forEach(([label, what, set], k) => {
      const bx = 12 + k * 22, by = y + laneH - 24;
      const g = el("g", { class: `lane-btn${set.has(p.name) ? " on" : ""}`, [`data-${what}`]: p.name }, svg);
      el("rect", { x: bx, y: by, width: 18, height: 15, rx: 3 }, g);
      el("text", { x: bx + 9, y: by + 11, "text-anchor": "middle" }, g).textContent = label;
      el("title", {}, g).textContent = `${what} ${p.name}`;
    });
    if (ui.zoom.has(p.name)) {
      const g = el("g", { class: "lane-btn on", "data-unzoom": p.name }, svg);
      el("rect", { x: 78, y: y + laneH - 24, width: 40, height: 15, rx: 3 }, g);
      el("text", { x: 98, y: y + laneH - 13, "text-anchor": "middle" }, g).textContent = "zoom ✕";
    }
    el("line", { x1: 0, x2: width, y1: y + laneH, y2: y + laneH, stroke: "#1a1c20" }, svg);
  });

  const ph = el("g", { id: "playhead-g" }, svg);
  el("line", { class: "playhead", id: "playhead", y1: 0, y2: height }, ph);
  updatePlayhead();
  drawn = viewKey(width, scrolled);
  touched.clear();
  const d = ui.drag;  // drawn where the drag has them: drawn again when it ends
  if (d && d.moved) for (const id of [d.id, ...Object.keys(d.preview || {})]) if (ui.cpById.has(id)) touched.add(ui.cpById.get(id).parameter);
  ui.lastRender = performance.now() - started;
}

/** What a whole drawing of the lanes draws from besides the points and their domains (the
 *  view, the lanes shown, the selection, what is highlighted, the state's other parts):
 *  numbers and strings, and objects compared by identity (a delta shares what it leaves). */
function viewKey(width, [top, seen]) {
  const S = ui.S, sel = ui.why;
  return [width, top, seen, ui.view.t0, ui.view.t1, visibleParams().map((p) => p.name).join("\n"),
    ui.selected, [...ui.selection].join("\n"), ui.selectedConstraint, ui.hoverConstraint,
    $("all-domains").checked, ui.normalize, JSON.stringify([...ui.zoom]), [...ui.locked].join("\n"),
    String(ui.range), ui.peaks, !!(ui.group && ui.group.moved), ui.box, ui.controlPreview,
    ui.conflict, sel, sel && sel.items, S.constraints, S.instances, S.parameters, S.duration, S.fps];
}

/** Redraw `lanes` in place (their curves, bars and points: the groups a whole drawing
 *  made, replaced), the links and the blocks' spans; the drag's tip goes. */
let drawn = null, laneEls = new Map(), valueEls = new Map();
const touched = new Set();  // lanes a drag redrew since the last drawing
function redrawLanes(lanes) {
  const look = looks();
  for (const name of lanes) {
    const els = laneEls.get(name);
    if (!els) continue;  // out of view
    const p = param(name), lane = drawLane(p, look), pts = drawPoints(p, look);
    els[0].replaceWith(lane); els[1].replaceWith(pts);
    laneEls.set(name, [lane, pts]);
  }
  touched.clear();
  const links = $("links"), blocks = $("blocks");
  links.textContent = ""; drawLinks(links);
  blocks.textContent = ""; drawBlocks(blocks);
  const tipG = $("drag-tip-g");
  if (tipG) tipG.remove();
  updatePlayhead(lanes);
}

/** What every lane's drawing looks up once per redraw: the points linked to the selection,
 *  the conflict's and the "why here?" answer's, and whether all domains are drawn. */
function looks() {
  return {
    related: relatedCps(), allDomains: $("all-domains").checked, grouped: !!(ui.group && ui.group.moved),
    conflictCps: new Set(ui.conflict ? [...ui.conflict.cps, ...ui.conflict.attempt] : []),
    whyCps: new Set(ui.why && ui.why.items ? ui.why.items.flatMap((w) => w.cps) : []),
  };
}

/** A lane's curve and domain bars (the paper's Figure 4: the time domain across, the
 *  value domain up and down), in a group of their own. */
function drawLane(p, look) {
  const S = ui.S, color = colorOf(p.name), width = ui.width;
  const g = el("g", { "data-param": p.name });
  el("line", { class: "neutral", x1: LABEL_W, x2: width, y1: vy(p.name, p.neutral), y2: vy(p.name, p.neutral) }, g);
  const pts = lanePoints(p.name);
  if (pts.length) {
    const y0 = vy(p.name, pts[0].v), yl = vy(p.name, pts[pts.length - 1].v);
    el("path", { class: "curve-ext", stroke: color,
      d: `M${tx(0)},${y0}H${tx(pts[0].t)}M${tx(pts[pts.length - 1].t)},${yl}H${tx(S.duration)}` }, g);
    el("polyline", { class: "curve", stroke: color, "data-curve": p.name,
      points: pts.map((c) => `${tx(c.t)},${vy(p.name, c.v)}`).join(" ") }, g);
  }
  for (const c of [...pts].sort((a, b) => (a.id === ui.selected) - (b.id === ui.selected))) {
    const isSel = c.id === ui.selected && !look.grouped;
    if ((!look.allDomains || look.grouped) && !isSel) continue;
    const bt = bound(S, `${c.id}.t`), bv = bound(S, `${c.id}.v`);
    const x = tx(c.t), y = vy(p.name, c.v), cls = `dom${isSel ? " sel" : ""}`;
    const w = isSel ? 7 : 5;
    if (bt.lo !== null && bt.hi !== null) {
      el("rect", { class: cls, "data-dom": `${c.id}.t`, x: tx(bt.lo), y: y - w / 2,
        width: Math.max(1.5, tx(bt.hi) - tx(bt.lo)), height: w, rx: w / 2 }, g);
      if (isSel) for (const e of [bt.lo, bt.hi]) el("line", { class: "dom-cap", x1: tx(e), x2: tx(e), y1: y - 8, y2: y + 8 }, g);
    }
    if (bv.lo !== null && bv.hi !== null) {
      el("rect", { class: cls, "data-dom": `${c.id}.v`, x: x - w / 2, y: vy(p.name, bv.hi),
        width: w, height: Math.max(1.5, vy(p.name, bv.lo) - vy(p.name, bv.hi)), ry: w / 2 }, g);
      if (isSel) for (const e of [bv.lo, bv.hi]) el("line", { class: "dom-cap", x1: x - 8, x2: x + 8, y1: vy(p.name, e), y2: vy(p.name, e) }, g);
    }
  }
  return g;
}

/** A lane's points (with their halos and freeze marks), in a group of their own above
 *  every lane's curves and the links. */
function drawPoints(p, look) {
  const color = colorOf(p.name), locked = ui.locked.has(p.name);
  const g = el("g", { "data-points": p.name });
  for (const c of lanePoints(p.name)) {
    const x = tx(c.t), y = vy(p.name, c.v);
    if (look.conflictCps.has(c.id)) el("circle", { class: "halo", cx: x, cy: y, r: 11 }, g);
    if (look.whyCps.has(c.id)) el("circle", { class: "halo why", cx: x, cy: y, r: 11, "data-why": c.id }, g);
    let cls = "cp";
    if (c.frozen_t && c.frozen_v) cls += " frozen";
    if (c.id === ui.selected) cls += " selected";
    else if (ui.selection.has(c.id)) cls += " in-selection";
    else if (look.conflictCps.has(c.id)) cls += " conflict";
    else if (look.related.has(c.id)) cls += " related";
    if (locked) cls += " locked";
    if (ui.drag && ui.drag.id === c.id) cls += " dragging";
    if (c.previewed) cls += " previewed";
    const attrs = { class: cls, "data-cp": c.id, id: `cp-${c.id}`, stroke: color, fill: "#15171a" };
    let shape;
    if (c.frozen_t && c.frozen_v) {
      shape = el("rect", { ...attrs, x: x - 6, y: y - 6, width: 12, height: 12, rx: 2 }, g);
    } else {
      shape = el("circle", { ...attrs, cx: x, cy: y, r: 6 }, g);
      if (c.frozen_t) el("line", { class: "lock", x1: x, x2: x, y1: y - 10, y2: y + 10 }, g);
      if (c.frozen_v) el("line", { class: "lock", x1: x - 10, x2: x + 10, y1: y, y2: y }, g);
    }
    el("title", {}, shape).textContent = `${c.id}  t=${c.t_text} s  v=${c.v_text}` +
      (c.frozen_t || c.frozen_v ? `  (frozen ${c.frozen_t && c.frozen_v ? "point" : c.frozen_t ? "time" : "value"})` : "");
  }
  return g;
}

/** The block instances' spans (from their points' times). */
function drawBlocks(g) {
  const height = shown.length * ui.laneH + 8;
  for (const inst of ui.S.instances) {
    const ts = inst.cps.map((id) => ui.cpById.get(id)).filter(Boolean).map((c) => c.t);
    if (!ts.length) continue;
    const x0 = tx(Math.min(...ts)), x1 = tx(Math.max(...ts));
    el("rect", { class: "block-span", x: x0 - 4, y: 0, width: x1 - x0 + 8, height: height - 8, rx: 4, "data-instance": inst.name }, g);
    el("text", { class: "block-name", x: x0 - 2, y: 11 }, g).textContent = `${inst.name} (${inst.block})`;
  }
}

/** Redraw a point's drag: on a big scene (more than CULL points) only what the drag
 *  moves — the lanes of the dragged point and of the previewed ones (their curves and
 *  points, only the attributes that change), the dragged point's bars and its tip (a
 *  whole drawing first only when what is drawn is not current); the links and bar ends
 *  of the selection are hidden until the release redraws the lanes the drag touched. */
let dragDrawn = null, dragLanes = new Set();
export function redrawDrag() {
  const d = ui.drag, S = ui.S;
  if (!S || S.cps.length <= CULL || !d || !d.moved || !$("plot")) { render(); return; }
  if (dragDrawn !== d) {  // the drag's first move: drawn whole unless what is drawn is current
    const box = $("score-scroll");
    if (!sameKey(drawn, viewKey($("score").clientWidth || 900, [box.scrollTop, box.clientHeight || 700]))) render();
    dragDrawn = d; dragLanes = new Set();
    for (const e of $("plot").querySelectorAll(".dom-cap, path.link, #drag-tip-g")) e.remove();
  }
  const c0 = ui.cpById.get(d.id), lanes = new Set([c0.parameter, ...dragLanes]);
  for (const id of Object.keys(d.preview || {})) if (ui.cpById.has(id)) lanes.add(ui.cpById.get(id).parameter);
  for (const name of lanes) touched.add(name);
  const sel = ui.selected && ui.cpById.get(ui.selected);
  if (sel) touched.add(sel.parameter);  // its bar ends go
  for (const name of lanes) {
    const els = laneEls.get(name), pts = lanePoints(name);
    if (!els || !pts.length) continue;  // a lane out of view
    const first = pts[0], last = pts[pts.length - 1];
    set(els[0].querySelector("polyline.curve"), "points", pts.map((c) => `${tx(c.t)},${vy(name, c.v)}`).join(" "));
    set(els[0].querySelector("path.curve-ext"), "d",
      `M${tx(0)},${vy(name, first.v)}H${tx(first.t)}M${tx(last.t)},${vy(name, last.v)}H${tx(S.duration)}`);
    for (const c of pts) {
      const e = document.getElementById(`cp-${c.id}`);
      if (!e) continue;
      const x = tx(c.t), y = vy(name, c.v), rect = e.tagName === "rect";
      set(e, rect ? "x" : "cx", rect ? x - 6 : x); set(e, rect ? "y" : "cy", rect ? y - 6 : y);
      e.classList.toggle("previewed", !!c.previewed);
      e.classList.toggle("dragging", c.id === d.id);
    }
  }
  const at = draggedAt(d, c0), x = tx(at.t), y = vy(c0.parameter, at.v);
  const bt = document.querySelector(`[data-dom="${CSS.escape(d.id)}.t"]`), bv = document.querySelector(`[data-dom="${CSS.escape(d.id)}.v"]`);
  if (bt) set(bt, "y", y - +bt.getAttribute("height") / 2);
  if (bv) set(bv, "x", x - +bv.getAttribute("width") / 2);
  const tipG = $("drag-tip-g");  // (by id: a whole redraw meanwhile drew its own)
  if (tipG) tipG.remove();
  drawDragTip($("plot"));
  dragLanes = new Set([...lanes].filter((name) => name === c0.parameter ||
    Object.keys(d.preview || {}).some((id) => ui.cpById.has(id) && ui.cpById.get(id).parameter === name)));
  updatePlayhead(lanes);
}

/** Set an attribute unless it already has that value (a write restyles and relayouts the
 *  element even when nothing changes). */
function set(e, name, value) {
  const text = String(value);
  if (e.getAttribute(name) !== text) e.setAttribute(name, text);
}

/** Which lanes to draw: on a big scene (more than CULL points) only those in the scrolled
 *  view and one lane either side (scrolling redraws); on a small one, all of them. */
const CULL = 400;
let scrollWired = false, scrollFrame = 0;
function lanesInView(S, laneH, [top, seen]) {
  const box = $("score-scroll");
  if (!scrollWired && box) {
    scrollWired = true;
    box.addEventListener("scroll", () => {
      if (ui.S && ui.S.cps.length > CULL && !scrollFrame) scrollFrame = requestAnimationFrame(() => { scrollFrame = 0; render(); });
    }, { passive: true });
  }
  if (!box || S.cps.length <= CULL) return () => true;
  const first = Math.floor(top / laneH) - 1, last = Math.ceil((top + seen) / laneH) + 1;
  return (name) => { const i = laneIdx.get(name); return i >= first && i <= last; };
}

function tip(g, x, y, text, id) {
  const w = text.length * 6.2 + 12;
  const bx = Math.min(x + 12, ui.width - w - 4), by = Math.max(y - 30, 2);
  el("rect", { class: "drag-tip", x: bx, y: by, width: w, height: 19, rx: 4 }, g);
  el("text", { class: "drag-tip-text", x: bx + 6, y: by + 13, id }, g).textContent = text;
}

function drawDragTip(plot) {
  const g = el("g", { id: "drag-tip-g" }, plot);
  const d = ui.drag, c = ui.cpById.get(d.id), at = draggedAt(d, c);
  const x = tx(at.t), y = vy(c.parameter, at.v);
  tip(g, x, y, `t ${fmt(at.t)}  v ${fmt(at.v)}${d.limitT || d.limitV ? "  ⟂ domain end" : ""}`, "drag-tip");
  if (d.limitT) el("line", { x1: x, x2: x, y1: y - 14, y2: y + 14, stroke: "#ff5f5f", "stroke-width": 2 }, g);
  if (d.limitV) el("line", { x1: x - 14, x2: x + 14, y1: y, y2: y, stroke: "#ff5f5f", "stroke-width": 2 }, g);
}

/** The group's domain as a bar through the grabbed key (where it was, plus every
 *  shift the group can take). */
function drawGroupDomain(g) {
  const gr = ui.group, c = ui.cpById.get(gr.id), dom = gr.domains[gr.axis];
  const w = 7;
  if (gr.axis === "t") {
    if (dom.lo === null || dom.hi === null) return;
    const y = vy(c.parameter, c.v), x0 = tx(c.t + dom.lo), x1 = tx(c.t + dom.hi);
    el("rect", { class: "dom sel group", id: "group-domain", x: x0, y: y - w / 2, width: Math.max(1.5, x1 - x0), height: w, rx: w / 2 }, g);
    for (const x of [x0, x1]) el("line", { class: "dom-cap", x1: x, x2: x, y1: y - 8, y2: y + 8 }, g);
  } else {
    if (dom.lo === null || dom.hi === null) return;
    const x = tx(c.t), y0 = vy(c.parameter, c.v + dom.hi), y1 = vy(c.parameter, c.v + dom.lo);
    el("rect", { class: "dom sel group", id: "group-domain", x: x - w / 2, y: y0, width: w, height: Math.max(1.5, y1 - y0), ry: w / 2 }, g);
    for (const y of [y0, y1]) el("line", { class: "dom-cap", x1: x - 8, x2: x + 8, y1: y, y2: y }, g);
  }
}

function drawGroupTip(g) {
  const gr = ui.group, c = ui.cpById.get(gr.id);
  const x = tx(c.t + (gr.axis === "t" ? gr.d : 0)), y = vy(c.parameter, c.v + (gr.axis === "v" ? gr.d : 0));
  const dom = gr.domains[gr.axis];
  const span = dom ? `  in [${fmt(dom.lo)}, ${fmt(dom.hi)}]` : "  (domain…)";
  tip(g, x, y, `${ui.selection.size} keys Δ${gr.axis} ${fmt(gr.d)}${span}${gr.limit ? "  ⟂ group domain end" : ""}`, "group-tip");
}

/** Points linked to the selection: through the selected constraint or the selected point's constraints. */
function relatedCps() {
  const out = new Set();
  const cid = ui.hoverConstraint || ui.selectedConstraint;
  if (cid && ui.conById.has(cid)) ui.conById.get(cid).cps.forEach((x) => out.add(x));
  if (ui.selected) for (const c of ui.S.constraints) if (c.cps.includes(ui.selected)) c.cps.forEach((x) => out.add(x));
  return out;
}

function drawLinks(g) {
  const pairs = [];
  const where = new Map();
  for (const p of shown) for (const c of lanePoints(p.name)) where.set(c.id, c);
  const add = (cps, cls) => {
    const pts = cps.map((id) => where.get(id)).filter(Boolean);
    for (let k = 1; k < pts.length; k++) pairs.push([pts[k - 1], pts[k], cls]);
  };
  if (ui.conflict) {
    for (const id of ui.conflict.ids) if (ui.conById.has(id)) add(ui.conById.get(id).cps, "link conflict");
    add(ui.conflict.attempt, "link conflict");
  }
  if (ui.why && ui.why.items) for (const w of ui.why.items) add(w.cps, "link why");
  const cid = ui.hoverConstraint || ui.selectedConstraint;
  if (cid && ui.conById.has(cid)) add(ui.conById.get(cid).cps, "link");
  else if (ui.selected) for (const c of ui.S.constraints) if (c.cps.includes(ui.selected)) add(c.cps, "link");
  for (const [a, b, cls] of pairs) {
    const x1 = tx(a.t), y1 = vy(a.parameter, a.v), x2 = tx(b.t), y2 = vy(b.parameter, b.v);
    const bend = a.parameter === b.parameter ? -Math.min(30, Math.abs(x2 - x1) / 4) : 0;
    el("path", { class: cls, d: `M${x1},${y1}Q${(x1 + x2) / 2},${(y1 + y2) / 2 + bend} ${x2},${y2}` }, g);
  }
}

/** Draw the playhead where it is and the lanes' values there (with `lanes`, a Set of
 *  names: only those lanes' values, the playhead being where it was drawn). */
export function updatePlayhead(lanes = null) {
  if (!ui.S) return;
  if (lanes) {
    for (const name of lanes) if (valueEls.has(name)) valueEls.get(name).textContent = `= ${fmt(curveValue(name, ui.playhead))}`;
    hooks.playhead();
    return;
  }
  const x = tx(ui.playhead);
  const line = $("playhead"), head = $("playhead-head");
  const visible = x >= LABEL_W && x <= ui.width;
  if (line) {
    line.setAttribute("x1", x); line.setAttribute("x2", x);
    line.style.display = visible ? "" : "none";
  }
  if (head) {
    head.setAttribute("d", `M${x - 6},0H${x + 6}V8L${x},15L${x - 6},8Z M${x - 0.75},15H${x + 0.75}V${rulerHeight()}H${x - 0.75}Z`);
    head.style.display = visible ? "" : "none";
  }
  $("time-readout").textContent = `${ui.playhead.toFixed(2)} s · f${Math.round(ui.playhead * ui.S.fps)}`;
  $("scrub").value = String(Math.round((ui.playhead / ui.S.duration) * 1000));
  for (const [name, node] of valueEls) node.textContent = `= ${fmt(curveValue(name, ui.playhead))}`;
  hooks.playhead();
}
