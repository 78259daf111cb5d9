/* fesinc editor page: draws the server's editing state and sends edits back.
 *
 * The server is the only source of truth: every answer carries the whole state
 * and the page redraws from it, so a refused or failed edit leaves the page
 * showing exactly what the session holds. The only thing decided here without a
 * round trip is the clamp of a drag to the point's domain (the grey bars).
 */
"use strict";
(() => {
  const TOKEN = new URLSearchParams(location.search).get("token") || "";
  const NS = "http://www.w3.org/2000/svg";
  const $ = (id) => document.getElementById(id);

  // layout of the score
  const LABEL_W = 150, RULER_H = 28, PAD = 12, RIGHT = 16;
  let LANE_H = 96;  // fitted to the window in render()
  const COLORS = ["#ff8a65", "#ffb74d", "#4fc3f7", "#4dd0e1", "#ba68c8", "#9575cd",
    "#81c784", "#aed581", "#f06292", "#e57373", "#64b5f6", "#dce775"];

  let S = null;                      // the last state the server sent
  let cpById = new Map(), lanes = new Map(), paramIndex = new Map(), conById = new Map();
  const view = { t0: 0, t1: 10, fitted: false };
  let playhead = 0, playing = false, lastFrame = 0;
  let selected = null, selectedConstraint = null, hoverConstraint = null;
  let conflict = null;               // {ids, cps, attempt} after a refusal
  let drag = null, pan = null, scrubbing = false;
  let editing = null;                // constraint id whose interval is being edited
  let width = 900;

  // ---------------------------------------------------------------- talking to the server
  let queue = Promise.resolve(), pending = 0, calls = 0;

  function api(op, body) {
    const run = async () => {
      pending++; document.body.dataset.busy = "1";
      try {
        const get = op === "state";
        const res = await fetch(get ? "/api/state" : `/api/${op}`, {
          method: get ? "GET" : "POST",
          headers: { "Content-Type": "application/json", "X-Fesinc-Token": TOKEN },
          body: get ? undefined : JSON.stringify(body || {}),
        });
        let data;
        try { data = await res.json(); } catch (e) { data = { error: `the editor answered ${res.status}` }; }
        const st = get ? data : data.state;
        if (st && st.version !== undefined) applyState(st);
        if (res.status === 403) status(data.error || "refused by the editor", "error");
        return { status: res.status, data };
      } catch (e) {
        status("lost the connection to the editor: is 'fesinc edit' still running?", "error");
        return { status: 0, data: { error: String(e) } };
      } finally {
        pending--; if (!pending) document.body.dataset.busy = "0";
        calls++; document.body.dataset.calls = String(calls);  // answered calls (tests wait on it)
      }
    };
    const p = queue.then(run);
    queue = p.catch(() => {});
    return p;
  }

  /** Run an edit; report success or the refusal (with the conflict drawn on the curves). */
  async function edit(op, body, done) {
    const r = await api(op, body);
    if (r.status === 200) {
      conflict = null;
      if (done) status(typeof done === "function" ? done(r.data) : done, "ok");
      if (r.data.warnings) status(r.data.warnings.join(" · "), "warn");
    } else if (r.status === 409 && r.data.conflict) {
      conflict = { ids: r.data.conflict, cps: r.data.conflict_cps || [], error: r.data.error,
        texts: r.data.texts || {},
        attempt: body && body.constraint ? attemptCps(body.constraint) : [] };
      selected = null; selectedConstraint = null;
      status(`Refused: ${r.data.error}`, "error");
    } else if (r.status !== 0 && r.status !== 403) {
      status(r.data.error || `failed (${r.status})`, "error");
    }
    banner(); render();
    return r;
  }

  function status(text, kind) {
    const el = $("status");
    el.textContent = text || "";
    el.className = kind || "";
    el.title = text || "";
  }

  // ---------------------------------------------------------------- state
  function applyState(st) {
    S = st;
    cpById = new Map(S.cps.map((c) => [c.id, c]));
    conById = new Map(S.constraints.map((c) => [c.id, c]));
    paramIndex = new Map(S.parameters.map((p, i) => [p.name, i]));
    lanes = new Map(S.parameters.map((p) => [p.name, []]));
    for (const c of S.cps) lanes.get(c.parameter).push(c);
    for (const list of lanes.values()) list.sort((a, b) => a.t - b.t);
    if (selected && !cpById.has(selected)) selected = null;
    if (selectedConstraint && !conById.has(selectedConstraint)) selectedConstraint = null;
    if (editing && !conById.has(editing)) editing = null;
    if (!view.fitted) { fit(); view.fitted = true; }
    playhead = Math.min(playhead, S.duration);
    document.body.dataset.version = String(S.version);
    document.title = `${S.dirty ? "● " : ""}${S.file} — fesinc editor`;
    toolbar(); panels(); render();
    if (S.recovery) offerRecovery();
    if (S.notice && S.notice !== noticeShown) { noticeShown = S.notice; status(S.notice, "error"); }
  }
  let noticeShown = null;

  const bounds = (v) => (S.domains.bounds[v] || [null, null, null, null]);
  const param = (name) => S.parameters[paramIndex.get(name)];
  const colorOf = (name) => COLORS[paramIndex.get(name) % COLORS.length];
  const fmt = (x, d = 3) => (x === null || x === undefined ? "∞" : (+x.toFixed(d)).toString());

  // ---------------------------------------------------------------- geometry
  const plotW = () => Math.max(50, width - LABEL_W - RIGHT);
  const tx = (t) => LABEL_W + ((t - view.t0) / (view.t1 - view.t0)) * plotW();
  const xt = (x) => view.t0 + ((x - LABEL_W) / plotW()) * (view.t1 - view.t0);
  const laneTop = (i) => RULER_H + i * LANE_H;
  function vy(pname, v) {
    const p = param(pname), i = paramIndex.get(pname);
    const span = p.hi - p.lo || 1;
    return laneTop(i) + PAD + ((p.hi - v) / span) * (LANE_H - 2 * PAD);
  }
  function yv(pname, y) {
    const p = param(pname), i = paramIndex.get(pname);
    return p.hi - ((y - laneTop(i) - PAD) / (LANE_H - 2 * PAD)) * (p.hi - p.lo);
  }

  function fit() {
    const d = S ? S.duration : 10;
    view.t0 = -0.01 * d; view.t1 = d * 1.01;
  }
  function zoomAt(factor, tc) {
    const d = S.duration;
    let span = (view.t1 - view.t0) * factor;
    span = Math.min(Math.max(span, 0.2), d * 1.2);
    const k = (tc - view.t0) / (view.t1 - view.t0);
    view.t0 = tc - k * span; view.t1 = view.t0 + span;
    clampView();
    render();
  }
  function clampView() {
    const d = S.duration, span = view.t1 - view.t0, margin = 0.05 * d;
    if (view.t0 < -margin) { view.t0 = -margin; view.t1 = view.t0 + span; }
    if (view.t1 > d + margin) { view.t1 = d + margin; view.t0 = view.t1 - span; }
  }

  /** The value of a parameter's curve at t (held flat before the first and after the last point). */
  function valueAt(pname, t) {
    const list = lanePoints(pname);
    if (!list.length) return param(pname).neutral;
    if (t <= list[0].t) return list[0].v;
    for (let k = 1; k < list.length; k++) {
      const a = list[k - 1], b = list[k];
      if (t <= b.t) return a.v + ((b.v - a.v) * (t - a.t)) / (b.t - a.t || 1);
    }
    return list[list.length - 1].v;
  }
  /** A lane's points; while dragging, the dragged point where it is dragged and the
   *  others where the live re-solve (the server's preview) would put them. */
  function lanePoints(pname) {
    const list = lanes.get(pname) || [];
    if (!drag || !drag.moved) return list;
    const pv = drag.preview || {};
    let changed = false;
    const out = list.map((c) => {
      if (c.id === drag.id) { changed = true; return { ...c, t: drag.t, v: drag.v }; }
      const p = pv[c.id];
      if (p) { changed = true; return { ...c, t: p[0], v: p[1], previewed: true }; }
      return c;
    });
    return changed ? out.sort((a, b) => a.t - b.t) : list;
  }

  // Live re-solve while dragging: one preview in flight at a time, always for the latest
  // position; given up for the rest of a drag when the server answers slowly.
  let previewBusy = false;
  function dragKey(d) {
    const c = cpById.get(d.id);
    return `${d.tText !== c.t_text ? d.tText : ""}|${d.vText !== c.v_text ? d.vText : ""}`;
  }
  function requestPreview() {
    const d = drag;
    if (!d || !d.moved || d.slow || previewBusy || !$("live").checked) return;
    const c = cpById.get(d.id), body = { cp: d.id };
    if (d.tText !== c.t_text) body.t = d.tText;
    if (d.vText !== c.v_text) body.v = d.vText;
    const key = dragKey(d);
    if (key === d.previewKey) return;
    if (body.t === undefined && body.v === undefined) { d.preview = null; d.previewKey = key; render(); return; }
    previewBusy = true;
    const started = performance.now();
    fetch("/api/preview", { method: "POST", body: JSON.stringify(body),
      headers: { "Content-Type": "application/json", "X-Fesinc-Token": TOKEN } })
      .then((r) => (r.ok ? r.json() : null))
      .then((data) => {
        previewBusy = false;
        if (drag !== d) return;  // released meanwhile: the real answer will come
        if (performance.now() - started > api.livePatience) {
          // too slow to follow the pointer: show the others at rest rather than lagging
          d.slow = true; d.preview = null; render(); return;
        }
        if (data) { d.preview = data.preview; d.previewKey = key; render(); }
        requestPreview();
      })
      .catch(() => { previewBusy = false; });
  }

  // ---------------------------------------------------------------- drawing the score
  function el(name, attrs, parent) {
    const e = document.createElementNS(NS, name);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }

  function tickStep() {
    const pps = plotW() / (view.t1 - view.t0);
    for (const s of [1 / (S.fps || 25), 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 30, 60, 120, 300]) {
      if (s * pps >= 70) return s;
    }
    return 600;
  }

  function render() {
    if (!S) return;
    const svg = $("score");
    width = svg.clientWidth || 900;
    const room = ($("score-scroll").clientHeight || 700) - RULER_H - 10;
    LANE_H = Math.max(78, Math.min(150, Math.floor(room / Math.max(1, S.parameters.length))));
    const height = RULER_H + S.parameters.length * LANE_H + 8;
    svg.setAttribute("height", height);
    svg.setAttribute("viewBox", `0 0 ${width} ${height}`);
    svg.textContent = "";
    const defs = el("defs", {}, svg);
    const clip = el("clipPath", { id: "plot-clip" }, defs);
    el("rect", { x: LABEL_W, y: 0, width: plotW() + RIGHT, height }, clip);

    // lanes
    S.parameters.forEach((p, i) => {
      el("rect", { class: `lane-bg${i % 2 ? " alt" : ""}`, x: 0, y: laneTop(i), width, height: LANE_H,
        "data-lane": p.name }, svg);
    });
    const plot = el("g", { "clip-path": "url(#plot-clip)" }, svg);

    // grid and ruler
    const step = tickStep();
    const first = Math.ceil(view.t0 / step) * step;
    el("rect", { class: "ruler-bg", id: "ruler", x: LABEL_W, y: 0, width: plotW() + RIGHT, height: RULER_H }, plot);
    for (let t = first; t <= view.t1 + 1e-9; t += step) {
      const x = tx(t), major = Math.abs(t / (step * 5) - Math.round(t / (step * 5))) < 1e-6;
      el("line", { class: `grid${major ? " major" : ""}`, x1: x, x2: x, y1: RULER_H - 6, y2: height }, plot);
      const label = el("text", { class: "ruler-text", x: x + 3, y: 12 }, plot);
      label.textContent = step < 1 ? `${+t.toFixed(2)}` : `${+t.toFixed(0)}s`;
    }
    // the animation's end
    el("rect", { x: tx(S.duration), y: RULER_H, width: Math.max(0, tx(view.t1) - tx(S.duration) + RIGHT),
      height, fill: "rgba(0,0,0,0.28)" }, plot);
    el("rect", { x: LABEL_W, y: RULER_H, width: Math.max(0, tx(0) - LABEL_W), height, fill: "rgba(0,0,0,0.28)" }, plot);

    // block instances as faint spans
    for (const inst of S.instances) {
      const ts = inst.cps.map((id) => cpById.get(id)).filter(Boolean).map((c) => c.t);
      if (!ts.length) continue;
      const x0 = tx(Math.min(...ts)), x1 = tx(Math.max(...ts));
      el("rect", { class: "block-span", x: x0 - 4, y: RULER_H, width: x1 - x0 + 8, height: height - RULER_H - 8, rx: 4 }, plot);
      el("text", { class: "block-name", x: x0 - 2, y: RULER_H + 11 }, plot).textContent = `${inst.name} (${inst.block})`;
    }

    const related = relatedCps();
    const allDomains = $("all-domains").checked;
    const light = drag && drag.moved && S.cps.length > 200;  // big models: keep drags fluid
    const conflictCps = new Set(conflict ? [...conflict.cps, ...conflict.attempt] : []);

    S.parameters.forEach((p) => {
      const color = colorOf(p.name);
      const g = el("g", { "data-param": p.name }, plot);
      el("line", { class: "neutral", x1: LABEL_W, x2: width, y1: vy(p.name, p.neutral), y2: vy(p.name, p.neutral) }, g);
      const pts = lanePoints(p.name);
      if (pts.length) {
        const y0 = vy(p.name, pts[0].v), yl = vy(p.name, pts[pts.length - 1].v);
        el("path", { class: "curve-ext", stroke: color,
          d: `M${tx(0)},${y0}H${tx(pts[0].t)}M${tx(pts[pts.length - 1].t)},${yl}H${tx(S.duration)}` }, g);
        el("polyline", { class: "curve", stroke: color, "data-curve": p.name,
          points: pts.map((c) => `${tx(c.t)},${vy(p.name, c.v)}`).join(" ") }, g);
      }
      // domain bars (the paper's Figure 4): time domain across, value domain up and down
      for (const c of [...pts].sort((a, b) => (a.id === selected) - (b.id === selected))) {
        const isSel = c.id === selected;
        if ((!allDomains || light) && !isSel) continue;
        const [tlo, thi] = bounds(`${c.id}.t`), [vlo, vhi] = bounds(`${c.id}.v`);
        const x = tx(c.t), y = vy(p.name, c.v), cls = `dom${isSel ? " sel" : ""}`;
        const w = isSel ? 7 : 5;
        if (tlo !== null && thi !== null) {
          el("rect", { class: cls, "data-dom": `${c.id}.t`, x: tx(tlo), y: y - w / 2,
            width: Math.max(1.5, tx(thi) - tx(tlo)), height: w, rx: w / 2 }, g);
          if (isSel) for (const e of [tlo, thi]) el("line", { class: "dom-cap", x1: tx(e), x2: tx(e), y1: y - 8, y2: y + 8 }, g);
        }
        if (vlo !== null && vhi !== null) {
          el("rect", { class: cls, "data-dom": `${c.id}.v`, x: x - w / 2, y: vy(p.name, vhi),
            width: w, height: Math.max(1.5, vy(p.name, vlo) - vy(p.name, vhi)), ry: w / 2 }, g);
          if (isSel) for (const e of [vlo, vhi]) el("line", { class: "dom-cap", x1: x - 8, x2: x + 8, y1: vy(p.name, e), y2: vy(p.name, e) }, g);
        }
      }
    });

    drawLinks(plot);

    // the points on top of everything
    S.parameters.forEach((p) => {
      const color = colorOf(p.name);
      for (const c of lanePoints(p.name)) {
        const x = tx(c.t), y = vy(p.name, c.v);
        if (conflictCps.has(c.id)) el("circle", { class: "halo", cx: x, cy: y, r: 11 }, plot);
        let cls = "cp";
        if (c.frozen_t && c.frozen_v) cls += " frozen";
        if (c.id === selected) cls += " selected";
        else if (conflictCps.has(c.id)) cls += " conflict";
        else if (related.has(c.id)) cls += " related";
        if (drag && drag.id === c.id) cls += " dragging";
        if (c.previewed) cls += " previewed";
        const attrs = { class: cls, "data-cp": c.id, id: `cp-${c.id}`, stroke: color, fill: "#15171a" };
        let shape;
        if (c.frozen_t && c.frozen_v) {
          shape = el("rect", { ...attrs, x: x - 6, y: y - 6, width: 12, height: 12, rx: 2 }, plot);
        } else {
          shape = el("circle", { ...attrs, cx: x, cy: y, r: 6 }, plot);
          if (c.frozen_t) el("line", { class: "lock", x1: x, x2: x, y1: y - 10, y2: y + 10 }, plot);
          if (c.frozen_v) el("line", { class: "lock", x1: x - 10, x2: x + 10, y1: y, y2: y }, plot);
        }
        const title = el("title", {}, shape);
        title.textContent = `${c.id}  t=${c.t_text} s  v=${c.v_text}` +
          (c.frozen_t || c.frozen_v ? `  (frozen ${c.frozen_t && c.frozen_v ? "point" : c.frozen_t ? "time" : "value"})` : "");
      }
    });

    if (drag && drag.moved) drawDragTip(plot);

    // labels column (drawn last so that it covers panned content)
    el("rect", { class: "label-bg", x: 0, y: 0, width: LABEL_W, height }, svg);
    S.parameters.forEach((p, i) => {
      const y = laneTop(i);
      el("rect", { x: 0, y, width: 4, height: LANE_H, fill: colorOf(p.name) }, svg);
      el("text", { class: "lane-label", x: 12, y: y + 22 }, svg).textContent = p.name;
      el("text", { class: "lane-value", x: 12, y: y + 40, "data-value": p.name }, svg);
      el("text", { class: "lane-range", x: 12, y: y + LANE_H - 10 }, svg).textContent =
        `range ${fmt(p.lo)} … ${fmt(p.hi)}`;
      el("line", { x1: 0, x2: width, y1: y + LANE_H, y2: y + LANE_H, stroke: "#1a1c20" }, svg);
    });
    el("text", { class: "ruler-text", x: 12, y: 17 }, svg).textContent = `${S.duration} s · ${S.fps} fps`;

    // playhead
    const ph = el("g", { id: "playhead-g" }, svg);
    el("line", { class: "playhead", id: "playhead", y1: 0, y2: height }, ph);
    el("path", { class: "playhead-head", id: "playhead-head" }, ph);
    updatePlayhead();
  }

  function drawDragTip(g) {
    const c = cpById.get(drag.id);
    const x = tx(drag.t), y = vy(c.parameter, drag.v);
    const text = `t ${fmt(drag.t)}  v ${fmt(drag.v)}${drag.limitT || drag.limitV ? "  ⟂ domain end" : ""}`;
    const w = text.length * 6.2 + 12;
    const bx = Math.min(x + 12, width - w - 4), by = Math.max(y - 30, RULER_H + 2);
    el("rect", { class: "drag-tip", x: bx, y: by, width: w, height: 19, rx: 4 }, g);
    el("text", { class: `drag-tip-text`, x: bx + 6, y: by + 13, id: "drag-tip" }, g).textContent = text;
    if (drag.limitT) el("line", { x1: x, x2: x, y1: y - 14, y2: y + 14, stroke: "#ff5f5f", "stroke-width": 2 }, g);
    if (drag.limitV) el("line", { x1: x - 14, x2: x + 14, y1: y, y2: y, stroke: "#ff5f5f", "stroke-width": 2 }, g);
  }

  /** Points linked to the selection: through the selected constraint or the selected point's constraints. */
  function relatedCps() {
    const out = new Set();
    const cid = hoverConstraint || selectedConstraint;
    if (cid && conById.has(cid)) conById.get(cid).cps.forEach((x) => out.add(x));
    if (selected) for (const c of S.constraints) if (c.cps.includes(selected)) c.cps.forEach((x) => out.add(x));
    return out;
  }

  function drawLinks(g) {
    const pairs = [];
    const shown = new Map();  // where each point is drawn now (dragged, previewed or at rest)
    for (const p of S.parameters) for (const c of lanePoints(p.name)) shown.set(c.id, c);
    const add = (cps, cls) => {
      const pts = cps.map((id) => shown.get(id)).filter(Boolean);
      for (let k = 1; k < pts.length; k++) pairs.push([pts[k - 1], pts[k], cls]);
    };
    if (conflict) {
      for (const id of conflict.ids) if (conById.has(id)) add(conById.get(id).cps, "link conflict");
      add(conflict.attempt, "link conflict");
    }
    const cid = hoverConstraint || selectedConstraint;
    if (cid && conById.has(cid)) add(conById.get(cid).cps, "link");
    else if (selected) for (const c of S.constraints) if (c.cps.includes(selected)) add(c.cps, "link");
    for (const [a, b, cls] of pairs) {
      const x1 = tx(a.t), y1 = vy(a.parameter, a.v), x2 = tx(b.t), y2 = vy(b.parameter, b.v);
      const bend = a.parameter === b.parameter ? -Math.min(30, Math.abs(x2 - x1) / 4) : 0;
      el("path", { class: cls, d: `M${x1},${y1}Q${(x1 + x2) / 2},${(y1 + y2) / 2 + bend} ${x2},${y2}` }, g);
    }
  }

  function updatePlayhead() {
    if (!S) return;
    const x = tx(playhead);
    const line = $("playhead"), head = $("playhead-head");
    const visible = x >= LABEL_W && x <= width;
    if (line) {
      line.setAttribute("x1", x); line.setAttribute("x2", x);
      line.style.display = visible ? "" : "none";
      head.setAttribute("d", `M${x - 6},0H${x + 6}V8L${x},15L${x - 6},8Z`);
      head.style.display = visible ? "" : "none";
    }
    $("time-readout").textContent = `${playhead.toFixed(2)} s · f${Math.round(playhead * S.fps)}`;
    $("scrub").value = String(Math.round((playhead / S.duration) * 1000));
    for (const p of S.parameters) {
      const node = document.querySelector(`[data-value="${p.name}"]`);
      if (node) node.textContent = `= ${fmt(valueAt(p.name, playhead))}`;
    }
    drawFace();
  }

  // ---------------------------------------------------------------- mouse on the score
  function svgPoint(ev) {
    const r = $("score").getBoundingClientRect();
    return { x: ev.clientX - r.left, y: ev.clientY - r.top };
  }
  function laneAt(y) {
    const i = Math.floor((y - RULER_H) / LANE_H);
    return i >= 0 && i < S.parameters.length ? S.parameters[i].name : null;
  }

  /** Frame k at fps as exact text: a decimal when k/fps terminates (25 fps), else "k/fps". */
  function frameText(k, fps) {
    const gcd = (a, b) => (b ? gcd(b, a % b) : Math.abs(a));
    let d = fps / gcd(k, fps);
    while (d % 2 === 0) d /= 2;
    while (d % 5 === 0) d /= 5;
    return d === 1 ? String(+(k / fps).toFixed(10)) : `${k}/${fps}`;
  }

  /** Snap a dragged coordinate and clamp it to the domain [lo, hi] (exact text kept at the ends). */
  function clampTo(raw, b, grid) {
    let x, text;
    if (grid) {
      const k = Math.round(raw * S.fps);
      x = k / S.fps;
      text = Number.isInteger(S.fps) ? frameText(k, S.fps) : String(+x.toFixed(6));
    } else {
      x = +raw.toFixed(3); text = String(x);
    }
    let limit = null;
    if (b[0] !== null && x <= b[0]) { x = b[0]; text = b[2]; limit = "lo"; }
    if (b[1] !== null && x >= b[1]) { x = b[1]; text = b[3]; limit = "hi"; }
    return { x, text, limit };
  }

  function onPointerDown(ev) {
    if (!S || ev.button > 1) return;
    const target = ev.target;
    const p = svgPoint(ev);
    const cpId = target.dataset ? target.dataset.cp : undefined;
    if (cpId) {
      ev.preventDefault();
      const c = cpById.get(cpId);
      drag = { id: cpId, x0: p.x, y0: p.y, ox: tx(c.t) - p.x, oy: vy(c.parameter, c.v) - p.y,
        t: c.t, v: c.v, tText: c.t_text, vText: c.v_text,
        moved: false, alt: ev.altKey, limitT: null, limitV: null, was: selected };
      if (!ev.altKey && selected !== cpId) { selected = cpId; inspector(); }  // its bars light up
      $("score").setPointerCapture(ev.pointerId);
      return;
    }
    if (p.y < RULER_H && p.x > LABEL_W) {
      scrubbing = true; setPlayhead(xt(p.x));
      $("score").setPointerCapture(ev.pointerId);
      return;
    }
    if (p.x > LABEL_W) {
      pan = { x0: p.x, t0: view.t0, t1: view.t1, moved: false };
      $("score").setPointerCapture(ev.pointerId);
    }
  }

  function onPointerMove(ev) {
    if (!S) return;
    const p = svgPoint(ev);
    if (drag) {
      if (!drag.moved && Math.hypot(p.x - drag.x0, p.y - drag.y0) < 3) return;
      drag.moved = true;
      const c = cpById.get(drag.id);
      let px = p.x, py = p.y;
      if (ev.shiftKey) { // one axis only
        if (Math.abs(p.x - drag.x0) > Math.abs(p.y - drag.y0)) py = drag.y0;
        else px = drag.x0;
      }
      const x = px + drag.ox, y = py + drag.oy;
      const ct = clampTo(xt(x), bounds(`${c.id}.t`), $("snap").checked);
      const cv = clampTo(yv(c.parameter, y), bounds(`${c.id}.v`), false);
      // a coordinate the pointer has not really moved along keeps its exact value
      const sameT = Math.abs(px - drag.x0) < 3, sameV = Math.abs(py - drag.y0) < 3;
      drag.t = sameT ? c.t : ct.x; drag.tText = sameT ? c.t_text : ct.text; drag.limitT = sameT ? null : ct.limit;
      drag.v = sameV ? c.v : cv.x; drag.vText = sameV ? c.v_text : cv.text; drag.limitV = sameV ? null : cv.limit;
      render();
      requestPreview();
      if (selected === drag.id && $("insp-t")) { $("insp-t").value = drag.tText; $("insp-v").value = drag.vText; }
      return;
    }
    if (scrubbing) { setPlayhead(xt(p.x)); return; }
    if (pan) {
      const dt = ((p.x - pan.x0) / plotW()) * (pan.t1 - pan.t0);
      if (Math.abs(p.x - pan.x0) > 3) pan.moved = true;
      view.t0 = pan.t0 - dt; view.t1 = pan.t1 - dt; clampView(); render();
    }
  }

  async function onPointerUp(ev) {
    if (scrubbing) { scrubbing = false; return; }
    if (pan) {
      const wasClick = !pan.moved; pan = null;
      if (wasClick) { selected = null; selectedConstraint = null; panels(); render(); }
      return;
    }
    if (!drag) return;
    const d = drag;
    if (!d.moved) {
      drag = null;
      if (d.alt || ev.altKey) { toggleFreeze(d.id, ""); return; }
      selected = d.was;  // pick() decides (it also fills the add-constraint form)
      pick(d.id);
      return;
    }
    const c = cpById.get(d.id);
    const body = { cp: d.id };
    if (d.tText !== c.t_text) body.t = d.tText;
    if (d.vText !== c.v_text) body.v = d.vText;
    selected = d.id;
    if (body.t === undefined && body.v === undefined) { drag = null; render(); return; }
    const r = await edit("move", body);
    drag = null;
    if (r.status === 200 && r.data.move) {
      const n = r.data.move.changed.length;
      status(`moved ${d.id}; the strategy re-solved ${n} other variable${n === 1 ? "" : "s"}`, "ok");
    }
    render(); panels();
  }

  function onDoubleClick(ev) {
    const p = svgPoint(ev);
    if (ev.target.dataset && ev.target.dataset.cp) return;
    const lane = laneAt(p.y);
    if (!lane || p.x < LABEL_W) return;
    const t = clampTo(xt(p.x), [0, S.duration, "0", String(S.duration)], $("snap").checked);
    const pr = param(lane);
    const v = clampTo(yv(lane, p.y), [pr.lo, pr.hi, String(pr.lo), String(pr.hi)], false);
    edit("add_cp", { parameter: lane, t: t.text, v: v.text }, (d) => {
      if (d.selected) selected = d.selected;
      return `added ${d.selected} on ${lane}`;
    }).then(panels);
  }

  function onWheel(ev) {
    if (!S) return;
    const p = svgPoint(ev);
    if (ev.ctrlKey || ev.metaKey || ev.altKey) {
      ev.preventDefault();
      zoomAt(ev.deltaY > 0 ? 1.2 : 1 / 1.2, xt(Math.max(p.x, LABEL_W)));
    } else if (ev.shiftKey || Math.abs(ev.deltaX) > Math.abs(ev.deltaY)) {
      ev.preventDefault();
      const delta = (ev.shiftKey ? ev.deltaY : ev.deltaX) / plotW() * (view.t1 - view.t0);
      view.t0 += delta; view.t1 += delta; clampView(); render();
    }
  }

  function setPlayhead(t) {
    playhead = Math.min(Math.max(0, t), S.duration);
    updatePlayhead();
    $("insert-block").textContent = `Insert at ${playhead.toFixed(2)} s`;
  }

  function pick(id) {
    selected = id;
    const form = $("add-constraint");
    if (form.open) fillSlot(id);
    panels(); render();
  }

  // ---------------------------------------------------------------- edits
  /** Freeze or unfreeze a point ("" = both coordinates) or one coordinate; one undo step. */
  function toggleFreeze(id, coord) {
    const c = cpById.get(id);
    const entry = coord ? `${id}.${coord}` : id;
    const frozen = coord === "t" ? c.frozen_t : coord === "v" ? c.frozen_v : c.frozen_t && c.frozen_v;
    selected = id;
    const op = frozen ? "unfreeze" : "freeze";
    return edit(op, { entry }, `${frozen ? "unfroze" : "froze"} ${entry}`).then(panels);
  }

  async function deleteCp(id) {
    const cons = S.constraints.filter((c) => c.cps.includes(id));
    let cascade = false;
    if (cons.length) {
      const ok = await ask(`${id} is named by ${cons.length} constraint${cons.length > 1 ? "s" : ""}` +
        ` (${cons.map((c) => c.id).join(", ")}). Delete them too?`, ["Delete all", "Cancel"]);
      if (ok !== "Delete all") return;
      cascade = true;
    }
    await edit("delete_cp", { cp: id, cascade }, `deleted ${id}`);
    panels();
  }

  async function typedMove(id) {
    const t = $("insp-t").value.trim(), v = $("insp-v").value.trim();
    const c = cpById.get(id), body = { cp: id };
    if (t && t !== c.t_text) body.t = t;
    if (v && v !== c.v_text) body.v = v;
    if (body.t === undefined && body.v === undefined) return;
    const r = await edit("move", body);
    if (r.status === 200) {
      const a = r.data.move.applied, req = r.data.move.requested;
      const clamped = Object.keys(req).filter((k) => Math.abs(req[k] - a[k]) > 1e-12);
      status(clamped.length ? `moved ${id}; ${clamped.join(", ")} clamped to the domain` : `moved ${id}`, "ok");
    }
    panels();
  }

  function nudge(dt, dv) {
    if (!selected) return;
    const c = cpById.get(selected), p = param(c.parameter), body = { cp: c.id };
    if (dt) { const r = clampTo(c.t + dt / S.fps, bounds(`${c.id}.t`), $("snap").checked); body.t = r.text; }
    if (dv) { const r = clampTo(c.v + dv * (p.hi - p.lo) / 100, bounds(`${c.id}.v`), false); body.v = r.text; }
    edit("move", body).then(panels);
  }

  function undo() {
    const label = S && S.undo_label;
    edit("undo", {}, (d) => (d.done ? `undid ${label}` : "nothing to undo")).then(panels);
  }
  function redo() {
    const label = S && S.redo_label;
    edit("redo", {}, (d) => (d.done ? `redid ${label}` : "nothing to redo")).then(panels);
  }
  function save() { edit("save", {}, (d) => `saved ${d.saved}`); }

  async function saveAs() {
    const typed = window.prompt(`Save as: a file name in ${S.folder}, or an absolute path`, S.file);
    if (!typed) return;
    const body = { path: typed };
    for (;;) {
      const r = await api("save_as", body);
      if (r.status === 200) { status(`saved ${r.data.saved}`, "ok"); conflict = null; return; }
      if (r.status === 409 && r.data.exists && !body.overwrite) {
        if ((await ask(`${r.data.exists} exists. Replace it?`, ["Replace", "Cancel"])) !== "Replace") return;
        body.overwrite = true; continue;
      }
      if (r.status === 400 && /confirm/.test(r.data.error || "") && !body.outside_ok) {
        if ((await ask(`${r.data.error.replace(/; confirm.*/, "")}. Save there anyway?`, ["Save there", "Cancel"])) !== "Save there") return;
        body.outside_ok = true; continue;
      }
      status(r.data.error || `save as failed (${r.status})`, "error");
      return;
    }
  }

  function ask(text, buttons) {
    return new Promise((resolve) => {
      $("modal-text").textContent = text;
      const box = $("modal-buttons");
      box.textContent = "";
      buttons.forEach((b, i) => {
        const btn = document.createElement("button");
        btn.textContent = b;
        if (i === 0) btn.className = "primary";
        btn.onclick = () => { $("modal").hidden = true; resolve(b); };
        box.appendChild(btn);
      });
      $("modal").hidden = false;
      box.firstChild.focus();
    });
  }

  let offering = false;
  async function offerRecovery() {
    if (offering) return;
    offering = true;
    const r = S.recovery;
    const choice = await ask(`Unsaved changes to ${S.file} were kept from an earlier session (${r.time}, ` +
      `${r.cps} control points). ${r.file_newer ? "Careful: the file itself has changed since. " : ""}` +
      "Restore them?", ["Restore", "Discard"]);
    offering = false;
    await edit("restore", { accept: choice === "Restore" },
      choice === "Restore" ? "restored the unsaved changes (not saved yet)" : "discarded the recovered changes");
  }

  // ---------------------------------------------------------------- toolbar and panels
  function fillSelect(sel, options, current) {
    sel.textContent = "";
    for (const o of options) {
      const opt = document.createElement("option");
      opt.value = o.value; opt.textContent = o.label;
      if (o.disabled) { opt.disabled = true; opt.title = o.title || ""; }
      sel.appendChild(opt);
    }
    sel.value = current;
  }

  function toolbar() {
    $("file-name").textContent = S.file;
    $("file-name").title = S.path || "";
    $("dirty").hidden = !S.dirty;
    $("undo").disabled = !S.can_undo;
    $("redo").disabled = !S.can_redo;
    $("undo").title = S.undo_label ? `Undo ${S.undo_label} (Ctrl+Z)` : "Nothing to undo";
    $("redo").title = S.redo_label ? `Redo ${S.redo_label} (Ctrl+Shift+Z)` : "Nothing to redo";
    fillSelect($("backend"), S.backends.map((b) => ({ value: b.name, label: `${b.name} (${b.kind})`,
      disabled: !b.usable, title: b.why })), S.domains.backend);
    const kind = $("domain-kind");
    kind.textContent = S.domains.feasible ? `${S.domains.kind} domains` : "inconsistent!";
    kind.className = `badge ${S.domains.kind}`;
    kind.title = S.domains.kind === "outer" ? "outer domains: a superset; not every value inside is reachable"
      : "every value inside a grey bar can be completed into a valid animation";
    const order = typeof S.strategy.order === "string" ? S.strategy.order : "(custom list)";
    const orders = S.orders.map((o) => ({ value: o, label: o.replaceAll("_", " ") }));
    if (!S.orders.includes(order)) orders.push({ value: order, label: order, disabled: true });
    fillSelect($("order"), orders, order);
    fillSelect($("value"), S.values.map((v) => ({ value: v, label: v.replaceAll("_", " ") })), S.strategy.value);
    fillSelect($("block"), S.blocks.map((b) => ({ value: b, label: b })), $("block").value || S.blocks[0]);
    $("insert-block").disabled = !S.blocks.length;
  }

  function panels() {
    if (!S) return;
    inspector(); constraintList(); instances(); slots(false); banner();
  }

  /** The refusal, in words, above the score (the curves show it in red). */
  function banner() {
    const box = $("conflict-banner");
    box.hidden = !conflict;
    if (!conflict) return;
    const text = $("conflict-text");
    text.textContent = "";
    const head = document.createElement("div");
    const strong = document.createElement("strong"); strong.textContent = "Refused. ";
    head.append(strong, document.createTextNode(conflict.error.replace(/ \(conflicting:.*$/, "") +
      (conflict.ids.length ? ". It conflicts with:" : ".")));
    text.appendChild(head);
    const ul = document.createElement("ul");
    for (const id of conflict.ids) {
      const li = document.createElement("li");
      const con = conById.get(id), own = conflict.texts[id];
      li.appendChild(own ? sentence(own) : con ? sentence(con.text) : document.createTextNode(implicitText(id)));
      const small = document.createElement("span"); small.className = "muted small"; small.textContent = `  (${id})`;
      li.appendChild(small); ul.appendChild(li);
    }
    if (conflict.ids.length) text.appendChild(ul);
  }

  /** Words for an implicit row's origin (time:ID, value:ID, order:A<B, frozen:ID.t ...). */
  function implicitText(origin) {
    const [kind, rest] = origin.split(/:(.*)/s);
    if (kind === "time") return `${rest} lies within the animation (0 to ${S.duration} s)`;
    if (kind === "value") return `${rest} stays within its parameter's range`;
    if (kind === "order") { const [a, b] = rest.split("<"); return `${a} comes before ${b} (at least ${fmt(S.gap)} s apart)`; }
    if (kind === "frozen") return `${rest} is frozen`;
    if (kind === "fixed") return `${rest} is held where it is`;
    return origin;
  }

  function inspector() {
    const box = $("inspector-body");
    box.textContent = "";
    if (!selected) { box.className = "muted"; box.textContent = "Click a control point to inspect it; drag it to move it."; return; }
    box.className = "";
    const c = cpById.get(selected);
    const [tlo, thi, tlt, tht] = bounds(`${c.id}.t`), [vlo, vhi, vlt, vht] = bounds(`${c.id}.v`);
    const inst = c.instance ? ` · block ${c.instance}` : "";
    box.innerHTML = `
      <div><span class="cp-id">${c.id}</span> <span class="muted">on ${c.parameter}${inst}</span></div>
      <table>
        <tr><td>time</td><td><input id="insp-t" value="${c.t_text}"> s</td><td class="muted small">in [${tlt}, ${tht}]</td></tr>
        <tr><td>value</td><td><input id="insp-v" value="${c.v_text}"></td><td class="muted small">in [${vlt}, ${vht}]</td></tr>
      </table>
      <div class="buttons">
        <button id="insp-freeze" class="${c.frozen_t && c.frozen_v ? "on" : ""}" title="Alt-click the point">❄ point</button>
        <button id="insp-freeze-t" class="${c.frozen_t ? "on" : ""}">❄ time</button>
        <button id="insp-freeze-v" class="${c.frozen_v ? "on" : ""}">❄ value</button>
        <button id="insp-delete" class="danger">Delete</button>
      </div>`;
    void tlo; void thi; void vlo; void vhi;
    // "change" fires on Enter and when the field loses focus
    $("insp-t").addEventListener("change", () => typedMove(c.id));
    $("insp-v").addEventListener("change", () => typedMove(c.id));
    $("insp-freeze").onclick = () => toggleFreeze(c.id, "");
    $("insp-freeze-t").onclick = () => toggleFreeze(c.id, "t");
    $("insp-freeze-v").onclick = () => toggleFreeze(c.id, "v");
    $("insp-delete").onclick = () => deleteCp(c.id);
  }

  let idPattern = null, idPatternFor = null;
  function sentence(text) {
    // the CP ids in a describe() sentence, highlighted (one pattern per state)
    const frag = document.createDocumentFragment();
    if (idPatternFor !== S) {
      const ids = [...cpById.keys()].sort((a, b) => b.length - a.length);
      idPattern = ids.length ? new RegExp(`(?<![\\w-])(${ids.map((x) => x.replace(/-/g, "\\-")).join("|")})(?![\\w-])`, "g") : null;
      idPatternFor = S;
    }
    const re = idPattern;
    let last = 0;
    if (re) for (const m of text.matchAll(re)) {
      frag.appendChild(document.createTextNode(text.slice(last, m.index)));
      const span = document.createElement("span"); span.className = "cp-id"; span.textContent = m[0];
      frag.appendChild(span); last = m.index + m[0].length;
    }
    frag.appendChild(document.createTextNode(text.slice(last)));
    return frag;
  }

  function constraintList() {
    const ul = $("constraints");
    ul.textContent = "";
    const only = $("only-selected").checked && selected;
    const conflictIds = new Set(conflict ? conflict.ids : []);
    const list = S.constraints.filter((c) => !only || c.cps.includes(selected));
    $("constraint-count").textContent = `(${list.length}${only ? ` of ${S.constraints.length}` : ""})`;
    // conflicting ones first, then the selected point's, then the rest
    const rank = (c) => (conflictIds.has(c.id) ? 0 : selected && c.cps.includes(selected) ? 1 : 2);
    list.sort((a, b) => rank(a) - rank(b));
    const LIMIT = 150;  // beyond this the list is a haystack: filter by a point instead
    for (const c of list.slice(0, LIMIT)) {
      const li = document.createElement("li");
      li.dataset.constraint = c.id;
      if (conflictIds.has(c.id)) li.classList.add("conflict");
      if (c.id === selectedConstraint) li.classList.add("selected");
      const text = document.createElement("div"); text.className = "text";
      text.appendChild(sentence(c.text));
      const kind = document.createElement("span"); kind.className = "ctype";
      kind.textContent = `${c.id} · ${c.type.replaceAll("_", " ")}${c.instance ? ` · block ${c.instance}` : ""}`;
      text.appendChild(kind);
      if (editing === c.id) {
        const row = document.createElement("div"); row.className = "edit";
        const [lo, hi] = c.json.in;
        row.innerHTML = `<input class="lo" placeholder="−∞" value="${lo === null ? "" : lo}">` +
          `<input class="hi" placeholder="+∞" value="${hi === null ? "" : hi}"><button class="ok">OK</button><button class="cancel">✕</button>`;
        row.querySelector(".ok").onclick = (e) => { e.stopPropagation(); saveInterval(c, row); };
        row.querySelector(".cancel").onclick = (e) => { e.stopPropagation(); editing = null; constraintList(); };
        row.addEventListener("keydown", (e) => { if (e.key === "Enter") saveInterval(c, row); });
        row.onclick = (e) => e.stopPropagation();
        text.appendChild(row);
      }
      li.appendChild(text);
      const ed = document.createElement("button"); ed.textContent = "✎"; ed.title = "edit the interval";
      ed.className = "edit-btn";
      ed.onclick = (e) => { e.stopPropagation(); editing = editing === c.id ? null : c.id; constraintList(); };
      const del = document.createElement("button"); del.textContent = "✕"; del.title = "delete"; del.className = "danger del-btn";
      del.onclick = (e) => { e.stopPropagation(); edit("delete_constraint", { id: c.id }, `deleted ${c.id}`).then(panels); };
      li.append(ed, del);
      li.onclick = () => { selectedConstraint = selectedConstraint === c.id ? null : c.id; constraintList(); render(); };
      li.onmouseenter = () => { hoverConstraint = c.id; render(); };
      li.onmouseleave = () => { hoverConstraint = null; render(); };
      ul.appendChild(li);
    }
    if (list.length > LIMIT) {
      const li = document.createElement("li");
      li.className = "muted small";
      li.textContent = `… and ${list.length - LIMIT} more: select a point and tick "only those on the selected point"`;
      ul.appendChild(li);
    }
  }

  function saveInterval(c, row) {
    const lo = row.querySelector(".lo").value.trim(), hi = row.querySelector(".hi").value.trim();
    const obj = { ...c.json, in: [lo === "" ? null : lo, hi === "" ? null : hi] };
    editing = null;
    edit("modify_constraint", { id: c.id, constraint: obj }, `changed ${c.id}`).then(panels);
  }

  function instances() {
    const ul = $("instances");
    ul.textContent = "";
    for (const i of S.instances) {
      const li = document.createElement("li");
      li.textContent = `${i.name} · ${i.block} at ${fmt(i.at, 2)} s`;
      const b = document.createElement("button"); b.textContent = "remove"; b.className = "danger";
      b.onclick = () => removeInstance(i.name);
      li.appendChild(b); ul.appendChild(li);
    }
  }

  async function removeInstance(name) {
    const r = await edit("delete_instance", { name }, `removed ${name}`);
    if (r.status === 400) {  // other constraints name its points: offer to delete them too
      const choice = await ask(`${r.data.error}. Remove ${name} and those constraints?`, ["Remove all", "Cancel"]);
      if (choice === "Remove all") await edit("delete_instance", { name, cascade: true }, `removed ${name}`);
    }
    panels();
  }

  // ---------------------------------------------------------------- adding a constraint
  const SLOTS = {
    time_range: ["cp"], value_range: ["cp"], duration: ["from", "to"], value_change: ["from", "to"],
    speed: ["from", "to"], relative_duration: ["A", "B", "C", "D"], relative_value: ["cp", "relative_to"],
    linear: [],
  };
  let slotType = null;

  function slots(force) {
    const type = $("add-type").value;
    if (!force && slotType === type) { markNextSlot(); return; }
    slotType = type;
    const box = $("add-slots");
    box.textContent = "";
    for (const name of SLOTS[type]) {
      const lab = document.createElement("label"); lab.className = "slot";
      lab.textContent = `${name} `;
      const inp = document.createElement("input"); inp.dataset.slot = name; inp.setAttribute("list", "cp-ids");
      inp.placeholder = "click a point"; inp.oninput = markNextSlot;
      lab.appendChild(inp); box.appendChild(lab);
    }
    if (type === "relative_value") {
      box.insertAdjacentHTML("beforeend", `<div class="interval"><label>p <input data-extra="p" size="5" placeholder="neutral"></label>` +
        `<label>q <input data-extra="q" size="5" placeholder="neutral"></label><label>sign <select data-extra="sign"><option>+</option><option>-</option></select></label></div>`);
    }
    if (type === "linear") {
      box.insertAdjacentHTML("beforeend", `<label>terms <input data-extra="terms" size="28" placeholder="ly1.t - ly0.t + 0.5*ly2.v"></label>`);
    }
    let list = $("cp-ids");
    if (!list) { list = document.createElement("datalist"); list.id = "cp-ids"; document.body.appendChild(list); }
    list.textContent = "";
    for (const id of cpById.keys()) { const o = document.createElement("option"); o.value = id; list.appendChild(o); }
    markNextSlot();
  }
  function markNextSlot() {
    const inputs = [...document.querySelectorAll("#add-slots input[data-slot]")];
    inputs.forEach((i) => i.parentElement.classList.remove("next"));
    const next = inputs.find((i) => !i.value);
    if (next) next.parentElement.classList.add("next");
  }
  function fillSlot(id) {
    const inputs = [...document.querySelectorAll("#add-slots input[data-slot]")];
    const focused = inputs.find((i) => i === document.activeElement);
    const target = focused || inputs.find((i) => !i.value);
    if (target) { target.value = id; markNextSlot(); }
  }

  function constraintFromForm() {
    const type = $("add-type").value;
    const get = (k) => { const i = document.querySelector(`#add-slots [data-slot="${k}"]`); return i ? i.value.trim() : ""; };
    const extra = (k) => { const i = document.querySelector(`#add-slots [data-extra="${k}"]`); return i ? i.value.trim() : ""; };
    const lo = $("add-lo").value.trim(), hi = $("add-hi").value.trim();
    const obj = { type, in: [lo === "" ? null : lo, hi === "" ? null : hi] };
    for (const k of SLOTS[type]) if (!get(k)) throw new Error(`pick a control point for '${k}'`);
    if (type === "time_range" || type === "value_range") obj.cp = get("cp");
    else if (["duration", "value_change", "speed"].includes(type)) { obj.from = get("from"); obj.to = get("to"); }
    else if (type === "relative_duration") { obj.span = [get("A"), get("B")]; obj.relative_to = [get("C"), get("D")]; }
    else if (type === "relative_value") {
      obj.cp = get("cp"); obj.relative_to = get("relative_to");
      if (extra("p")) obj.p = extra("p");
      if (extra("q")) obj.q = extra("q");
      obj.sign = extra("sign") || "+";
    } else if (type === "linear") {
      const terms = {};
      const src = extra("terms").replace(/\s+/g, "");
      if (!src) throw new Error("type the terms, e.g. ly1.t - ly0.t");
      for (const m of src.matchAll(/([+-]?)([0-9./]*)\*?([A-Za-z_][A-Za-z0-9_-]*\.[tv])/g)) {
        const coef = (m[2] || "1");
        terms[m[3]] = m[1] === "-" ? `-${coef}` : coef;
      }
      if (!Object.keys(terms).length) throw new Error("could not read the terms: write e.g. 2*ly1.t - ly0.v");
      obj.terms = terms;
    }
    return obj;
  }
  function attemptCps(obj) {
    const out = [];
    for (const k of ["cp", "from", "to", "relative_to"]) if (typeof obj[k] === "string") out.push(obj[k]);
    for (const k of ["span", "relative_to"]) if (Array.isArray(obj[k])) out.push(...obj[k]);
    if (obj.terms) for (const v of Object.keys(obj.terms)) out.push(v.replace(/\.[tv]$/, ""));
    return out.filter((x) => cpById.has(x));
  }

  async function submitConstraint(ev) {
    ev.preventDefault();
    let obj;
    try { obj = constraintFromForm(); } catch (e) { status(e.message, "error"); return; }
    const r = await edit("add_constraint", { constraint: obj }, (d) => `added ${d.added}`);
    if (r.status === 200) {
      selectedConstraint = r.data.added;
      document.querySelectorAll("#add-slots input").forEach((i) => { i.value = ""; });
    }
    panels(); render();
  }

  // ---------------------------------------------------------------- the preview face
  // feature <- parameter names (the examples' and MPEG-4 FAP names) or FAP numbers
  const FEATURES = {
    mouth_l_x: "lx", mouth_l_y: "ly", mouth_r_x: "rx", mouth_r_y: "ry",
    stretch_l_cornerlip: "lx", stretch_r_cornerlip: "rx", raise_l_cornerlip: "ly", raise_r_cornerlip: "ry",
    eyelid_l_close: "eyeL", eyelid_r_close: "eyeR", close_t_l_eyelid: "eyeL", close_t_r_eyelid: "eyeR",
    blink_l: "eyeL", blink_r: "eyeR",
    brow_l_raise: "browL", brow_r_raise: "browR", raise_l_m_eyebrow: "browL", raise_r_m_eyebrow: "browR",
    raise_l_i_eyebrow: "browLi", raise_r_i_eyebrow: "browRi", raise_l_o_eyebrow: "browLo", raise_r_o_eyebrow: "browRo",
    open_jaw: "jaw", jaw_open: "jaw", jaw: "jaw",
    lower_t_midlip: "upperLipDown", raise_b_midlip: "lowerLipUp", upper_lip_raise: "upperLipUp", lower_lip_lower: "lowerLipDown",
  };
  const FAPS = { 3: "jaw", 4: "upperLipDown", 5: "lowerLipUp", 6: "lx", 7: "rx", 12: "ly", 13: "ry",
    19: "eyeL", 20: "eyeR", 31: "browLi", 32: "browRi", 33: "browL", 34: "browR", 35: "browLo", 36: "browRo" };

  function featureOf(p) { return FEATURES[p.name] || (p.fap ? FAPS[p.fap] : undefined); }

  function drawFace() {
    const svg = $("face");
    if (!S || !svg) return;
    const f = { lx: 0, ly: 0, rx: 0, ry: 0, eyeL: 0, eyeR: 0, browL: 0, browR: 0, browLi: 0, browRi: 0,
      browLo: 0, browRo: 0, jaw: 0, upperLipDown: 0, lowerLipUp: 0, upperLipUp: 0, lowerLipDown: 0 };
    const others = [];
    for (const p of S.parameters) {
      const v = valueAt(p.name, playhead);
      const key = featureOf(p);
      if (!key) { others.push(`${p.name} = ${fmt(v)}`); continue; }
      const scale = Math.max(Math.abs(p.lo), Math.abs(p.hi)) || 1;
      f[key] = Math.max(-1.5, Math.min(1.5, v / scale));
    }
    $("others").textContent = others.length ? `not on the face: ${others.join(" · ")}` : "";
    const jaw = Math.max(0, f.jaw);
    svg.textContent = "";
    const cx = 120;
    // head with the chin following the jaw
    el("ellipse", { cx: cx - 91, cy: 128, rx: 9, ry: 16, fill: "#efc29d", stroke: "#c89b77", "stroke-width": 1.5 }, svg);
    el("ellipse", { cx: cx + 91, cy: 128, rx: 9, ry: 16, fill: "#efc29d", stroke: "#c89b77", "stroke-width": 1.5 }, svg);
    const chin = 222 + jaw * 16;
    el("path", { d: `M${cx},26 C${cx + 66},26 ${cx + 92},70 ${cx + 90},120 C${cx + 88},170 ${cx + 60},${chin} ${cx},${chin} ` +
      `C${cx - 60},${chin} ${cx - 88},170 ${cx - 90},120 C${cx - 92},70 ${cx - 66},26 ${cx},26Z`,
      fill: "#f1c9a5", stroke: "#c89b77", "stroke-width": 2 }, svg);
    el("path", { d: `M${cx - 91},118 C${cx - 98},52 ${cx - 50},18 ${cx},20 C${cx + 50},18 ${cx + 98},52 ${cx + 91},118 ` +
      `C${cx + 84},86 ${cx + 70},66 ${cx + 40},60 C${cx + 10},70 ${cx - 30},58 ${cx - 52},62 C${cx - 72},70 ${cx - 86},90 ${cx - 91},118Z`,
      fill: "#5b3b28" }, svg); // hair
    // eyes (the character's left is on the viewer's right)
    const eye = (x, close, mirror) => {
      const y = 112, rx = 15, ry = 10;
      const id = `eye-clip-${mirror}`;
      const clip = el("clipPath", { id }, svg);
      el("ellipse", { cx: x, cy: y, rx, ry }, clip);
      el("ellipse", { cx: x, cy: y, rx, ry, fill: "#fbfbfb", stroke: "#8c6b57", "stroke-width": 1 }, svg);
      el("circle", { cx: x + mirror * 1.5, cy: y + 1, r: 6.5, fill: "#4d7fa8", "clip-path": `url(#${id})` }, svg);
      el("circle", { cx: x + mirror * 1.5, cy: y + 1, r: 3, fill: "#161616", "clip-path": `url(#${id})` }, svg);
      const c = Math.max(0, Math.min(1, close));
      const lid = y - ry - 1 + c * (2 * ry + 2);
      el("rect", { x: x - rx - 1, y: y - ry - 2, width: 2 * rx + 2, height: lid - (y - ry - 2),
        fill: "#e3b48f", "clip-path": `url(#${id})` }, svg);
      el("path", { d: `M${x - rx},${Math.min(lid, y + ry - 1)} Q${x},${Math.min(lid, y + ry) + 2 * c} ${x + rx},${Math.min(lid, y + ry - 1)}`,
        stroke: "#5a3d2e", "stroke-width": 2, fill: "none", "stroke-linecap": "round" }, svg);
    };
    eye(cx + 34, f.eyeL, 1); eye(cx - 34, f.eyeR, -1);
    // brows: middle raise lifts all, inner/outer lift their ends
    const brow = (x, mid, inner, outer, side) => {
      const y = 88 - mid * 11;
      const yi = y + 2 - inner * 9, yo = y + 3 - outer * 9;
      const xi = x - side * 16, xo = x + side * 18;
      el("path", { d: `M${xi},${yi} Q${x},${y - 7} ${xo},${yo}`, stroke: "#4a3326", "stroke-width": 5,
        fill: "none", "stroke-linecap": "round" }, svg);
    };
    brow(cx + 34, f.browL, f.browLi + f.browL * 0.3, f.browLo, 1);
    brow(cx - 34, f.browR, f.browRi + f.browR * 0.3, f.browRo, -1);
    // nose
    el("path", { d: `M${cx - 2},120 Q${cx - 8},146 ${cx - 10},150 Q${cx},156 ${cx + 10},150`, stroke: "#c08f6c",
      "stroke-width": 2, fill: "none", "stroke-linecap": "round" }, svg);
    // cheeks lift with a smile
    const smile = Math.max(0, (f.ly + f.ry) / 2);
    el("ellipse", { cx: cx + 52, cy: 152 - smile * 5, rx: 13, ry: 8, fill: "#f19a8e", opacity: 0.25 + smile * 0.4 }, svg);
    el("ellipse", { cx: cx - 52, cy: 152 - smile * 5, rx: 13, ry: 8, fill: "#f19a8e", opacity: 0.25 + smile * 0.4 }, svg);
    // mouth: corners follow mouth_*_x/y; lips follow the jaw and the midlip FAPs
    const my = 178;
    const L = { x: cx + 28 + f.lx * 16, y: my - f.ly * 20 };
    const R = { x: cx - 28 - f.rx * 16, y: my - f.ry * 20 };
    const upIn = my - 1 - f.upperLipUp * 6 + f.upperLipDown * 5;
    const loIn = my + 1 + jaw * 26 - f.lowerLipUp * 5 + f.lowerLipDown * 6 + Math.max(0, f.jaw) * 0;
    const upOut = upIn - 6, loOut = Math.max(loIn + 7, upOut + 12);
    const cUp = (y) => `${cx},${y}`;
    el("path", { d: `M${R.x},${R.y} C${R.x + 12},${upOut - 3} ${cx - 10},${upOut - 2} ${cUp(upOut)} ` +
      `C${cx + 10},${upOut - 2} ${L.x - 12},${upOut - 3} ${L.x},${L.y} ` +
      `C${L.x - 10},${loOut + 4} ${cx + 14},${loOut + 6} ${cx},${loOut + 6} ` +
      `C${cx - 14},${loOut + 6} ${R.x + 10},${loOut + 4} ${R.x},${R.y}Z`, fill: "#c8625c", stroke: "#a44c47", "stroke-width": 1.2 }, svg);
    el("path", { d: `M${R.x + 2},${R.y} Q${cx},${2 * upIn - (R.y + L.y) / 2} ${L.x - 2},${L.y} ` +
      `Q${cx},${2 * loIn - (R.y + L.y) / 2} ${R.x + 2},${R.y}Z`, fill: "#4a1b1d" }, svg);
    if (loIn - upIn > 8) {
      el("rect", { x: cx - 14, y: upIn + 1, width: 28, height: 4, rx: 1.5, fill: "#f6f2ea" }, svg);
    }
    const t = el("text", { x: 8, y: 244, fill: "#9097a3", "font-size": 10 }, svg);
    t.textContent = `t = ${playhead.toFixed(2)} s`;
  }

  // ---------------------------------------------------------------- playback
  function frame(now) {
    if (!playing) return;
    const dt = (now - lastFrame) / 1000;
    lastFrame = now;
    let t = playhead + dt;
    if (t > S.duration) t = 0;
    setPlayhead(t);
    requestAnimationFrame(frame);
  }
  function togglePlay() {
    playing = !playing;
    $("play").textContent = playing ? "❚❚" : "▶";
    if (playing) { lastFrame = performance.now(); requestAnimationFrame(frame); }
  }

  // ---------------------------------------------------------------- wiring
  function isTyping(e) {
    const t = e.target;
    return t && (t.tagName === "INPUT" || t.tagName === "SELECT" || t.tagName === "TEXTAREA");
  }

  function wire() {
    const svg = $("score");
    svg.addEventListener("pointerdown", onPointerDown);
    svg.addEventListener("pointermove", onPointerMove);
    svg.addEventListener("pointerup", onPointerUp);
    svg.addEventListener("pointercancel", () => { drag = null; pan = null; scrubbing = false; render(); });
    svg.addEventListener("dblclick", onDoubleClick);
    svg.addEventListener("wheel", onWheel, { passive: false });
    $("undo").onclick = undo; $("redo").onclick = redo;
    $("save").onclick = save; $("save-as").onclick = saveAs;
    $("play").onclick = togglePlay;
    // the buttons zoom around the playhead (when it is in view), like an animation editor
    const pivot = () => (playhead >= view.t0 && playhead <= view.t1 ? playhead : (view.t0 + view.t1) / 2);
    $("zoom-in").onclick = () => zoomAt(1 / 1.5, pivot());
    $("zoom-out").onclick = () => zoomAt(1.5, pivot());
    $("zoom-fit").onclick = () => { fit(); render(); };
    $("all-domains").onchange = render;
    $("only-selected").onchange = constraintList;
    $("scrub").oninput = (e) => setPlayhead((+e.target.value / 1000) * S.duration);
    $("backend").onchange = (e) => edit("backend", { name: e.target.value }, `backend: ${e.target.value}`);
    $("order").onchange = (e) => edit("strategy", { order: e.target.value }, `order: ${e.target.value}`);
    $("value").onchange = (e) => edit("strategy", { value: e.target.value }, `value choice: ${e.target.value}`);
    $("insert-block").onclick = () => edit("insert_block", { block: $("block").value, at: String(+playhead.toFixed(3)) },
      (d) => `inserted ${d.instance} at ${playhead.toFixed(2)} s`).then(panels);
    $("add-type").onchange = () => slots(true);
    $("conflict-close").onclick = () => { conflict = null; banner(); render(); constraintList(); };
    $("add-form").addEventListener("submit", submitConstraint);
    $("add-constraint").addEventListener("toggle", () => slots(true));
    window.addEventListener("resize", render);
    document.addEventListener("keydown", (e) => {
      const mod = e.ctrlKey || e.metaKey;
      if (mod && e.key.toLowerCase() === "s") { e.preventDefault(); save(); return; }
      if (e.key === "Escape") {
        if (drag) { drag = null; render(); return; }
        conflict = null; selected = null; selectedConstraint = null; panels(); render(); return;
      }
      if (isTyping(e)) return;
      if (mod && e.key.toLowerCase() === "z") { e.preventDefault(); if (e.shiftKey) redo(); else undo(); return; }
      if (mod && e.key.toLowerCase() === "y") { e.preventDefault(); redo(); return; }
      if (e.key === " ") { e.preventDefault(); togglePlay(); return; }
      if ((e.key === "Delete" || e.key === "Backspace") && selected) { e.preventDefault(); deleteCp(selected); return; }
      if (e.key.toLowerCase() === "f" && selected && !mod) { e.preventDefault(); toggleFreeze(selected, ""); return; }
      const step = e.shiftKey ? 10 : 1;
      if (e.key === "ArrowLeft" && selected) { e.preventDefault(); nudge(-step, 0); }
      if (e.key === "ArrowRight" && selected) { e.preventDefault(); nudge(step, 0); }
      if (e.key === "ArrowUp" && selected) { e.preventDefault(); nudge(0, step); }
      if (e.key === "ArrowDown" && selected) { e.preventDefault(); nudge(0, -step); }
    });
    window.addEventListener("beforeunload", (e) => {
      if (S && S.dirty) { e.preventDefault(); e.returnValue = ""; }
    });
  }

  // Another tab on the same editor may have changed the state: poll cheaply when idle.
  async function poll() {
    if (!S || pending || drag || document.hidden) return;
    try {
      const res = await fetch(`/api/state?since=${S.version}`, { headers: { "X-Fesinc-Token": TOKEN } });
      if (!res.ok) return;
      const data = await res.json();
      if (!data.unchanged && !pending && !drag && data.version !== undefined) applyState(data);
    } catch (e) { /* the next call reports a lost connection */ }
  }
  setInterval(poll, 2000);

  api.livePatience = 400;  // ms: a slower preview turns the live view off for that drag
  window.fesincEditor = { state: () => S, idle: () => queue, select: pick, setPlayhead,
    setLivePatience: (ms) => { api.livePatience = ms; },
    // true when the live re-solve shows the dragged point's current position
    previewSettled: () => !drag || (!previewBusy && (drag.slow || drag.previewKey === dragKey(drag))),
    zoomTo: (t0, t1) => { view.t0 = t0; view.t1 = t1; clampView(); render(); } };
  wire();
  if (!TOKEN) status("no token in the address: open the URL that 'fesinc edit' printed", "error");
  api("state");
})();
