/* The panels around the score: toolbar, inspector, selection, constraints (and the
 * form that adds one), block instances, the refusal banner, "why here?", the help
 * overlay and the modal question. They call back into app.js through `act`. */

import { ui } from "./ui.js";
import { bound } from "./state.js";
import { fmt } from "./score.js";
import { helpRows, PRESETS } from "./keymap.js";
import { ask as askServer } from "./api.js";
import { sameKey } from "./redraw.js";

const $ = (id) => document.getElementById(id);
export const act = {};  // filled by app.js: edit, render, toggleFreeze, deleteCps, typedMove, ...

export function status(text, kind) {
  const el = $("status");
  el.textContent = text || "";
  el.className = kind || "";
  el.title = text || "";
}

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

export function toolbar() {
  const S = ui.S;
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
  $("lanes-hidden").textContent = ui.hidden.size ? `${ui.hidden.size} hidden: show` : "";
  $("lanes-hidden").hidden = !ui.hidden.size;
}

export function panels() {
  if (!ui.S) return;
  inspector(); selectionPanel(); constraintList(); instances(); slots(false); banner(); whyBox(); toolbar();
  refreshForms();
}

/** The refusal, in words, above the score (the curves show it in red). */
export function banner() {
  const box = $("conflict-banner"), c = ui.conflict;
  box.hidden = !c;
  if (!c) return;
  const text = $("conflict-text");
  text.textContent = "";
  const head = document.createElement("div");
  const strong = document.createElement("strong"); strong.textContent = "Refused. ";
  head.append(strong, document.createTextNode(c.error.replace(/ \(conflicting:.*$/, "") + (c.ids.length ? ". It conflicts with:" : ".")));
  text.appendChild(head);
  const ul = document.createElement("ul");
  for (const id of c.ids) {
    const li = document.createElement("li");
    const con = ui.conById.get(id), own = c.texts[id] || (reqById().get(id) || {}).text;
    li.appendChild(own ? sentence(own) : con ? sentence(con.text) : document.createTextNode(implicitText(id)));
    const small = document.createElement("span"); small.className = "muted small"; small.textContent = `  (${id})`;
    li.appendChild(small); ul.appendChild(li);
  }
  if (c.ids.length) text.appendChild(ul);
}

/** "Why here?": the constraints that stop a dragged point at its domain's end. */
export function whyBox() {
  const box = $("why-box"), w = ui.why;
  box.hidden = !w;
  if (!w) return;
  const text = $("why-text");
  text.textContent = "";
  const head = document.createElement("div");
  const strong = document.createElement("strong"); strong.textContent = "Why here? ";
  const [cp, coord] = w.variable.split(/\.(?=[tv]$)/);
  const way = w.end === "hi" ? (coord === "t" ? "later" : "higher") : (coord === "t" ? "earlier" : "lower");
  const who = w.group ? `the ${w.group.length} selected keys` : cp;
  head.append(strong, document.createTextNode(w.items === null ? `asking what stops ${who}…` : w.group
    ? `${who} cannot move ${way} together because:`
    : `${cp}'s ${coord === "t" ? "time" : "value"} cannot go ${way} because:`));
  text.appendChild(head);
  if (w.items && w.items.length) {
    const ul = document.createElement("ul");
    for (const item of w.items) {
      const li = document.createElement("li");
      li.dataset.origin = item.origin;
      li.appendChild(sentence(item.text));
      const small = document.createElement("span"); small.className = "muted small"; small.textContent = `  (${item.origin})`;
      li.appendChild(small); ul.appendChild(li);
    }
    text.appendChild(ul);
  } else if (w.items) {
    text.appendChild(document.createTextNode(w.note || "no explanation is available for this end."));
  }
}

/** Words for an implicit row's origin (time:ID, value:ID, order:A<B, frozen:ID.t ...). */
export function implicitText(origin) {
  const [kind, rest] = origin.split(/:(.*)/s);
  if (kind === "time") return `${rest} lies within the animation (0 to ${ui.S.duration} s)`;
  if (kind === "value") return `${rest} stays within its parameter's range`;
  if (kind === "order") { const [a, b] = rest.split("<"); return `${a} comes before ${b} (at least ${fmt(ui.S.gap)} s apart)`; }
  if (kind === "frozen") return `${rest} is frozen`;
  if (kind === "fixed") return `${rest} is held where it is`;
  return origin;
}

export function inspector() {
  const box = $("inspector-body");
  box.textContent = "";
  if (!ui.selected) { box.className = "muted"; box.textContent = "Click a control point to inspect it; drag it to move it."; return; }
  box.className = "";
  const c = ui.cpById.get(ui.selected);
  const bt = bound(ui.S, `${c.id}.t`), bv = bound(ui.S, `${c.id}.v`);
  const inst = c.instance ? ` · block ${c.instance}` : "";
  box.innerHTML = `
    <div><span class="cp-id"></span> <span class="muted where"></span></div>
    <table>
      <tr><td>time</td><td><input id="insp-t"> s</td><td class="muted small" id="insp-tdom"></td></tr>
      <tr><td>value</td><td><input id="insp-v"></td><td class="muted small" id="insp-vdom"></td></tr>
    </table>
    <div class="buttons">
      <button id="insp-freeze" class="${c.frozen_t && c.frozen_v ? "on" : ""}" title="Alt-click the point">❄ point</button>
      <button id="insp-freeze-t" class="${c.frozen_t ? "on" : ""}">❄ time</button>
      <button id="insp-freeze-v" class="${c.frozen_v ? "on" : ""}">❄ value</button>
      <button id="insp-delete" class="danger">Delete</button>
    </div>`;
  box.querySelector(".cp-id").textContent = c.id;
  box.querySelector(".where").textContent = `on ${c.parameter}${inst}`;
  $("insp-t").value = c.t_text; $("insp-v").value = c.v_text;
  $("insp-tdom").textContent = `in [${bt.lo_text}, ${bt.hi_text}]`;
  $("insp-vdom").textContent = `in [${bv.lo_text}, ${bv.hi_text}]`;
  $("insp-t").addEventListener("change", () => act.typedMove(c.id));
  $("insp-v").addEventListener("change", () => act.typedMove(c.id));
  $("insp-freeze").onclick = () => act.toggleFreeze(c.id, "");
  $("insp-freeze-t").onclick = () => act.toggleFreeze(c.id, "t");
  $("insp-freeze-v").onclick = () => act.toggleFreeze(c.id, "v");
  $("insp-delete").onclick = () => act.deleteSelection();
}

/** The selection: how many keys, their time span, retiming, copy / paste. */
export function selectionPanel() {
  const n = ui.selection.size;
  $("selection-panel").hidden = n < 2 && !ui.clipboard.length;
  $("selection-count").textContent = n ? `${n} key${n > 1 ? "s" : ""} selected` : "no keys selected";
  const ts = [...ui.selection].map((id) => ui.cpById.get(id)).filter(Boolean).map((c) => c.t);
  $("selection-span").textContent = ts.length > 1 ? `${fmt(Math.min(...ts))} … ${fmt(Math.max(...ts))} s` : "";
  $("scale-times").disabled = n < 2;
  $("copy-keys").disabled = !n;
  $("paste-keys").disabled = !ui.clipboard.length;
  $("paste-keys").textContent = ui.clipboard.length ? `Paste ${ui.clipboard.length} at playhead` : "Paste";
}

let idPattern = null, idPatternFor = null, idPatternIds = null;
export function sentence(text) {
  // the CP ids in a describe() sentence, highlighted (one pattern per set of ids: a move's
  // state has the same ones, and the pattern of 1000 ids takes 10 ms to build)
  const frag = document.createDocumentFragment();
  if (idPatternFor !== ui.S) {
    idPatternFor = ui.S;
    const ids = [...ui.cpById.keys()], key = ids.join("\n");
    if (key !== idPatternIds) {
      idPatternIds = key;
      ids.sort((a, b) => b.length - a.length);
      idPattern = ids.length ? new RegExp(`(?<![\\w-])(${ids.map((x) => x.replace(/[-.]/g, "\\$&")).join("|")})(?![\\w-])`, "g") : null;
    }
  }
  let last = 0;
  if (idPattern) for (const m of text.matchAll(idPattern)) {
    frag.appendChild(document.createTextNode(text.slice(last, m.index)));
    const span = document.createElement("span"); span.className = "cp-id"; span.textContent = m[0];
    frag.appendChild(span); last = m.index + m[0].length;
  }
  frag.appendChild(document.createTextNode(text.slice(last)));
  return frag;
}

/** The constraints' list, drawn again only when what it shows changed (a move's delta
 *  leaves the constraints as they were: the same list). */
let listed = null;
export function constraintList() {
  const ul = $("constraints");
  const sel = ui.selected;
  const only = $("only-selected").checked && sel;
  const key = [ui.S.constraints, sel, only, ui.conflict, ui.selectedConstraint, ui.editing];
  if (sameKey(listed, key)) return;
  listed = key;
  ul.textContent = "";
  const conflictIds = new Set(ui.conflict ? ui.conflict.ids : []);
  const list = ui.S.constraints.filter((c) => !only || c.cps.includes(sel));
  $("constraint-count").textContent = `(${list.length}${only ? ` of ${ui.S.constraints.length}` : ""})`;
  const rank = (c) => (conflictIds.has(c.id) ? 0 : sel && c.cps.includes(sel) ? 1 : 2);
  list.sort((a, b) => rank(a) - rank(b));
  const LIMIT = 150;  // beyond this the list is a haystack: filter by a point instead
  for (const c of list.slice(0, LIMIT)) {
    const li = document.createElement("li");
    li.dataset.constraint = c.id;
    if (conflictIds.has(c.id)) li.classList.add("conflict");
    if (c.id === ui.selectedConstraint) li.classList.add("selected");
    const text = document.createElement("div"); text.className = "text";
    text.appendChild(sentence(c.text));
    const kind = document.createElement("span"); kind.className = "ctype";
    kind.textContent = `${c.id} · ${c.type.replaceAll("_", " ")}${c.instance ? ` · block ${c.instance}` : ""}`;
    text.appendChild(kind);
    if (ui.editing === c.id) {
      const row = document.createElement("div"); row.className = "edit";
      const [lo, hi] = c.json.in;
      row.innerHTML = `<input class="lo" placeholder="−∞"><input class="hi" placeholder="+∞"><button class="ok">OK</button><button class="cancel">✕</button>`;
      row.querySelector(".lo").value = lo === null ? "" : lo;
      row.querySelector(".hi").value = hi === null ? "" : hi;
      row.querySelector(".ok").onclick = (e) => { e.stopPropagation(); saveInterval(c, row); };
      row.querySelector(".cancel").onclick = (e) => { e.stopPropagation(); ui.editing = null; constraintList(); };
      row.addEventListener("keydown", (e) => { if (e.key === "Enter") saveInterval(c, row); });
      row.onclick = (e) => e.stopPropagation();
      text.appendChild(row);
    }
    li.appendChild(text);
    const ed = document.createElement("button"); ed.textContent = "✎"; ed.title = "edit the interval"; ed.className = "edit-btn";
    ed.onclick = (e) => { e.stopPropagation(); ui.editing = ui.editing === c.id ? null : c.id; constraintList(); };
    const del = document.createElement("button"); del.textContent = "✕"; del.title = "delete"; del.className = "danger del-btn";
    del.onclick = (e) => { e.stopPropagation(); act.edit("delete_constraint", { id: c.id }, `deleted ${c.id}`).then(panels); };
    li.append(ed, del);
    li.onclick = () => { ui.selectedConstraint = ui.selectedConstraint === c.id ? null : c.id; constraintList(); act.render(); };
    li.onmouseenter = () => { ui.hoverConstraint = c.id; act.render(); };
    li.onmouseleave = () => { ui.hoverConstraint = null; act.render(); };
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
  ui.editing = null;
  act.edit("modify_constraint", { id: c.id, constraint: obj }, `changed ${c.id}`).then(panels);
}

let instancesShown = null;
export function instances() {
  const ul = $("instances");
  const key = [ui.S.instances, [...shownControls].join("\n")];  // open controls follow every state
  if (!shownControls.size && sameKey(instancesShown, key)) return;
  instancesShown = key;
  ul.textContent = "";
  for (const i of ui.S.instances) {
    const li = document.createElement("li");
    const name = document.createElement("span");
    name.textContent = `${i.name} · ${i.block} at ${fmt(i.at, 2)} s`;
    const sel = document.createElement("button"); sel.textContent = "select"; sel.dataset.selectInstance = i.name;
    sel.onclick = () => act.selectIds(i.cps);
    const dup = document.createElement("button"); dup.textContent = "duplicate"; dup.dataset.duplicateInstance = i.name;
    dup.title = "insert the same block at the playhead";
    dup.onclick = () => act.duplicateInstance(i);
    const b = document.createElement("button"); b.textContent = "remove"; b.className = "danger";
    b.onclick = () => removeInstance(i.name);
    const ctl = document.createElement("button"); ctl.textContent = "controls";
    ctl.dataset.controlsInstance = i.name;
    ctl.title = "intensity, tempo and exaggerate of this instance (1: the block as written)";
    ctl.onclick = () => { shownControls.has(i.name) ? shownControls.delete(i.name) : shownControls.add(i.name); instances(); };
    li.append(name, sel, dup, ctl, b); ul.appendChild(li);
    if (shownControls.has(i.name)) li.appendChild(controlSliders(i.name));
  }
}

// ---------------------------------------------------------------- instance controls (issue 13)
const shownControls = new Set();  // instances whose sliders are open

/* One slider per control, its ends the values that keep the constraints consistent (the
 * server's `controls` answer: the control's own domain); releasing it sets the controls
 * in one transaction, which re-solves the animation. */
function controlSliders(name) {
  const box = document.createElement("div");
  box.className = "controls"; box.dataset.controlsOf = name;
  askServer("controls", { instance: name }).then((answer) => {
    const mine = answer && answer.controls[name];
    if (!mine) { box.textContent = "no controls (the block is not in the library)"; return; }
    for (const [control, c] of Object.entries(mine)) {
      const label = document.createElement("label");
      const input = document.createElement("input");
      input.type = "range"; input.step = "0.01"; input.dataset.control = control;
      input.min = c.domain ? c.domain[0] : c.value; input.max = c.domain ? c.domain[1] : c.value;
      input.value = c.value; input.disabled = !c.domain;
      const shown = document.createElement("output"); shown.textContent = fmt(c.value, 2);
      input.oninput = () => { shown.textContent = fmt(+input.value, 2); previewControl(input, name, control); };
      input.onchange = () => {
        sliding = null; ui.controlPreview = null;
        const values = Object.fromEntries(Object.entries(mine).map(([k, v]) => [k, v.value]));
        values[control] = input.value;
        act.edit("set_controls", { instance: name, controls: values }, `${control} of ${name}`).then(panels);
      };
      label.title = c.domain ? `consistent for ${c.domain[0]} to ${c.domain[1]} (range ${c.range[0]} to ${c.range[1]})`
        : "no value keeps the constraints consistent";
      label.append(`${control} `, input, shown);
      box.appendChild(label);
    }
  });
  return box;
}

/* The live re-solve while a slider is dragged: the server's `preview_controls` (read
 * only, clamped to the control's domain), one call at a time, the latest value next;
 * nothing is committed until the slider is released. */
let sliding = null, slideBusy = false;
async function previewControl(input, name, control) {
  if (!$("live").checked) return;
  sliding = { input, name, control };
  if (slideBusy) return;
  slideBusy = true;
  let asked = null;
  while (sliding && sliding.input.value !== asked) {
    const s = sliding; asked = s.input.value;
    const data = await askServer("preview_controls", { instance: s.name, control: s.control, value: asked });
    if (!sliding || sliding.input !== s.input || !data) break;  // released: the committed state comes
    ui.controlPreview = data.preview; act.render();
    document.body.dataset.slidePreview = asked;  // the value shown live (the browser tests wait on it)
  }
  slideBusy = false;
}

async function removeInstance(name) {
  const r = await act.edit("delete_instance", { name }, `removed ${name}`);
  if (r.status === 400) {  // other constraints name its points: offer to delete them too
    const choice = await ask(`${r.data.error}. Remove ${name} and those constraints?`, ["Remove all", "Cancel"]);
    if (choice === "Remove all") await act.edit("delete_instance", { name, cascade: true }, `removed ${name}`);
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

export function slots(force) {
  const type = $("add-type").value;
  pointList();
  if (!force && slotType === type) { markNextSlot(); return; }
  slotType = type;
  const box = $("add-slots");
  box.textContent = "";
  const user = userType(type);
  $("add-interval").style.display = user ? "none" : "";  // a template has no interval of its own
  for (const name of user ? user.points : SLOTS[type]) {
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
  if (user) {
    const div = document.createElement("div"); div.className = "interval";
    for (const p of user.parameters) {
      const lab = document.createElement("label"); lab.textContent = `${p.name} `;
      const inp = document.createElement("input"); inp.dataset.extra = p.name; inp.size = 5;
      inp.placeholder = p.default === null ? "required" : String(p.default);
      lab.appendChild(inp); div.appendChild(lab);
    }
    box.appendChild(div);
    const say = document.createElement("p"); say.className = "small muted"; say.textContent = user.sentence;
    box.appendChild(say);
  }
  if (type === "linear") {
    box.insertAdjacentHTML("beforeend", `<label>terms <input data-extra="terms" size="28" placeholder="ly1.t - ly0.t + 0.5*ly2.v"></label>`);
  }
  markNextSlot();
}
/** The points' ids the slots offer, rebuilt when they changed. */
let listedIds = null;
function pointList() {
  const ids = [...ui.cpById.keys()].join("\n");
  if (ids === listedIds) return;
  listedIds = ids;
  let list = $("cp-ids");
  if (!list) { list = document.createElement("datalist"); list.id = "cp-ids"; document.body.appendChild(list); }
  list.textContent = "";
  for (const id of ui.cpById.keys()) { const o = document.createElement("option"); o.value = id; list.appendChild(o); }
}
function markNextSlot() {
  const inputs = [...document.querySelectorAll("#add-slots input[data-slot]")];
  inputs.forEach((i) => i.parentElement.classList.remove("next"));
  const next = inputs.find((i) => !i.value);
  if (next) next.parentElement.classList.add("next");
}
export function fillSlot(id) {
  const inputs = [...document.querySelectorAll("#add-slots input[data-slot]")];
  const focused = inputs.find((i) => i === document.activeElement);
  const target = focused || inputs.find((i) => !i.value);
  if (target) { target.value = id; markNextSlot(); }
}

function constraintFromForm() {
  const type = $("add-type").value;
  const get = (k) => { const i = document.querySelector(`#add-slots [data-slot="${k}"]`); return i ? i.value.trim() : ""; };
  const extra = (k) => { const i = document.querySelector(`#add-slots [data-extra="${k}"]`); return i ? i.value.trim() : ""; };
  const user = userType(type);
  if (user) {  // a user-defined type (a template): its formal points and its arguments
    const obj = { type, points: {}, args: {} };
    for (const k of user.points) { if (!get(k)) throw new Error(`pick a control point for '${k}'`); obj.points[k] = get(k); }
    for (const p of user.parameters) {
      if (extra(p.name)) obj.args[p.name] = extra(p.name);
      else if (p.default === null) throw new Error(`give a value for '${p.name}'`);
    }
    return obj;
  }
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
export function attemptCps(obj) {
  const out = [];
  for (const k of ["cp", "from", "to", "relative_to"]) if (typeof obj[k] === "string") out.push(obj[k]);
  for (const k of ["span", "relative_to"]) if (Array.isArray(obj[k])) out.push(...obj[k]);
  if (obj.terms) for (const v of Object.keys(obj.terms)) out.push(v.replace(/\.[tv]$/, ""));
  if (obj.points) out.push(...Object.values(obj.points));
  return out.filter((x) => ui.cpById.has(x));
}

export async function submitConstraint(ev) {
  ev.preventDefault();
  let obj;
  try { obj = constraintFromForm(); } catch (e) { status(e.message, "error"); return; }
  const r = await act.edit("add_constraint", { constraint: obj }, (d) => `added ${d.added}`);
  if (r.status === 200) {
    ui.selectedConstraint = r.data.added;
    document.querySelectorAll("#add-slots input").forEach((i) => { i.value = ""; });
  }
  panels(); act.render();
}

// ---------------------------------------------------------------- forms and requirements (issue 13)
let forms = null;  // the last `constraint_forms` answer: user types and requirements
let formsVersion = null;
const reqById = () => new Map(((forms && forms.requirements) || []).map((r) => [r.id, r]));
const userType = (type) => ((forms && forms.user_types) || []).find((t) => t.type === type) || null;

/** Ask the server for the user-defined types and the requirements once per state version,
 * then redraw the requirements list and the user types in the add-constraint form. */
export async function refreshForms() {
  const version = ui.S.version;
  if (formsVersion === version) { requirementList(); return; }
  formsVersion = version;
  const answer = await askServer("constraint_forms", {});
  if (!answer || formsVersion !== version) return;
  const sameTypes = forms && JSON.stringify(forms.user_types) === JSON.stringify(answer.user_types);
  forms = answer;
  if (!sameTypes) userTypeOptions();  // (it rebuilds the form's slots and the points' list)
  requirementList();
}

function userTypeOptions() {
  const sel = $("add-type");
  let group = sel.querySelector("optgroup[data-user]");
  if (!group) { group = document.createElement("optgroup"); group.label = "user-defined"; group.dataset.user = "1"; sel.appendChild(group); }
  const current = sel.value;
  group.textContent = "";
  for (const t of forms.user_types) {
    const o = document.createElement("option"); o.value = t.type;
    o.textContent = `${t.type.replaceAll("_", " ")}: ${t.sentence.replace(/[{}]/g, "")}`;
    group.appendChild(o);
  }
  if ([...sel.options].some((o) => o.value === current)) sel.value = current;
  slots(true);
}

export function requirementList() {
  const ul = $("requirements");
  if (!forms) return;
  ul.textContent = "";
  const conflictIds = new Set(ui.conflict ? ui.conflict.ids : []);
  $("requirement-count").textContent = `(${forms.requirements.length})`;
  for (const r of forms.requirements) {
    const li = document.createElement("li"); li.dataset.requirement = r.id;
    if (conflictIds.has(r.id)) li.classList.add("conflict");
    const text = document.createElement("div"); text.className = "text";
    text.appendChild(sentence(r.text));
    const kind = document.createElement("span"); kind.className = "ctype"; kind.textContent = `${r.id} · ${r.type.replaceAll("_", " ")}`;
    text.appendChild(kind);
    const del = document.createElement("button"); del.textContent = "✕"; del.title = "delete"; del.className = "danger del-btn";
    del.onclick = () => act.edit("delete_requirement", { id: r.id }, `deleted ${r.id}`).then(panels);
    li.append(text, del); ul.appendChild(li);
  }
  if (!forms.requirements.length) {
    const li = document.createElement("li"); li.className = "muted small"; li.textContent = "none"; ul.appendChild(li);
  }
}

const REQ_FIELDS = {
  max_speed: [["speed", "speed (per second)", "e.g. 2"], ["parameters", "parameters", "all; or a, b"]],
  symmetric: [["pairs", "pairs", "mouth_l_y:mouth_r_y, …"], ["mirror", "mirror", ""],
    ["within", "values within", "0"], ["time_within", "times within", "0"]],
};
export function requirementFields() {
  const box = $("req-fields");
  box.textContent = "";
  for (const [key, label, hint] of REQ_FIELDS[$("req-type").value]) {
    const lab = document.createElement("label"); lab.textContent = `${label} `;
    const inp = document.createElement("input"); inp.dataset.req = key;
    if (key === "mirror") { inp.type = "checkbox"; inp.title = "opposite displacements"; } else { inp.placeholder = hint; inp.size = 14; }
    lab.appendChild(inp); box.appendChild(lab);
  }
}

function requirementFromForm() {
  const type = $("req-type").value, id = $("req-id").value.trim();
  const get = (k) => { const i = document.querySelector(`#req-fields [data-req="${k}"]`); return i ? (i.type === "checkbox" ? i.checked : i.value.trim()) : ""; };
  if (!id) throw new Error("give the requirement an id");
  const list = (text) => text.split(",").map((x) => x.trim()).filter(Boolean);
  const obj = { id, type };
  if (type === "max_speed") {
    if (!get("speed")) throw new Error("give the speed: at most so much per second");
    obj.speed = get("speed");
    if (get("parameters")) obj.parameters = list(get("parameters"));
  } else {
    obj.pairs = list(get("pairs")).map((p) => p.split(":").map((x) => x.trim()));
    if (!obj.pairs.length || obj.pairs.some((p) => p.length !== 2 || !p[0] || !p[1])) throw new Error("write the pairs as a:b, c:d");
    if (get("mirror")) obj.mirror = true;
    if (get("within")) obj.within = get("within");
    if (get("time_within")) obj.time_within = get("time_within");
  }
  return obj;
}

export async function submitRequirement(ev) {
  ev.preventDefault();
  let obj;
  try { obj = requirementFromForm(); } catch (e) { status(e.message, "error"); return; }
  const r = await act.edit("add_requirement", { requirement: obj }, (d) => `added requirement ${d.added}`);
  if (r.status === 200) { $("req-id").value = ""; requirementFields(); }
  panels(); act.render();
}

// ---------------------------------------------------------------- modal, recovery, help
export function ask(text, buttons) {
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
export async function offerRecovery() {
  if (offering) return;
  offering = true;
  const r = ui.S.recovery;
  const choice = await ask(`Unsaved changes to ${ui.S.file} were kept from an earlier session (${r.time}, ` +
    `${r.cps} control points). ${r.file_newer ? "Careful: the file itself has changed since. " : ""}` +
    "Restore them?", ["Restore", "Discard"]);
  offering = false;
  await act.edit("restore", { accept: choice === "Restore" },
    choice === "Restore" ? "restored the unsaved changes (not saved yet)" : "discarded the recovered changes");
}

/** The help overlay: every shortcut of the current keymap, and the mouse. */
export function showHelp(show) {
  const box = $("help-overlay");
  box.hidden = !show;
  if (!show) return;
  $("help-preset").textContent = ui.keymap;
  const table = $("help-keys");
  table.textContent = "";
  for (const [what, keys] of helpRows(ui.keymap)) {
    const tr = document.createElement("tr");
    const a = document.createElement("td"); a.textContent = keys.join(", "); a.className = "keys";
    const b = document.createElement("td"); b.textContent = what;
    tr.append(a, b); table.appendChild(tr);
  }
  const mouse = [["drag a key", "move it inside its domain (Shift: one axis)"], ["Shift/Ctrl-click", "add to / remove from the selection"],
    ["Shift/Ctrl-drag the background", "box select"], ["drag a selected key", "move the selection (clamped to its group domain)"],
    ["drag the background, middle button, Space-drag", "pan"], ["double-click a lane", "add a key"],
    ["Ctrl+wheel / Alt+wheel on a lane", "zoom time / zoom the lane's values"], ["S H L in a lane's label", "solo, hide, lock the lane"]];
  for (const [a, b] of mouse) {
    const tr = document.createElement("tr");
    const x = document.createElement("td"); x.textContent = a; x.className = "keys";
    const y = document.createElement("td"); y.textContent = b;
    tr.append(x, y); table.appendChild(tr);
  }
}
export const presets = () => Object.keys(PRESETS);
