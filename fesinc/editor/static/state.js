/* The editing state the server sends (GET /api/state, and "state" in every answer).
 *
 * Its shape is written down once, here, between the markers: a JSON object giving,
 * for every field, its type ("number", "string", "boolean", "number|null", ...), a
 * nested object, or a one-element list for a list of such. The server's tests read
 * this block and check Editor.state() against it; the page checks every state it
 * receives with checkState() (a mismatch is shown, never drawn half-right).
 */

/* shape:begin */
export const STATE_SHAPE = {
  "version": "number", "file": "string", "path": "string|null", "folder": "string",
  "name": "string|null", "dirty": "boolean", "can_undo": "boolean", "can_redo": "boolean",
  "undo_label": "string|null", "redo_label": "string|null",
  "duration": "number", "fps": "number", "gap": "number",
  "parameters": [{"name": "string", "lo": "number", "hi": "number", "neutral": "number",
                  "fap": "number|null"}],
  "cps": [{"id": "string", "parameter": "string", "t": "number", "v": "number",
           "t_text": "string", "v_text": "string", "frozen_t": "boolean", "frozen_v": "boolean",
           "instance": "string|null"}],
  "constraints": [{"id": "string", "type": "string", "text": "string", "cps": ["string"],
                   "json": "object", "instance": "string|null"}],
  "frozen": ["string"],
  "domains": {"backend": "string", "kind": "string", "feasible": "boolean",
              "conflict": ["string"],
              "bounds": {"*": {"lo": "number|null", "hi": "number|null",
                               "lo_text": "string|null", "hi_text": "string|null"}}},
  "strategy": {"order": "string|array", "value": "string", "seed": "number|null"},
  "orders": ["string"], "values": ["string"],
  "backends": [{"name": "string", "usable": "boolean", "why": "string", "kind": "string"}],
  "blocks": ["string"],
  "instances": [{"name": "string", "block": "string", "at": "number", "cps": ["string"]}],
  "face": {"rules": [{"prefix": "string", "character": "string"}],
           "map": {"*": "string"}},
  "audio": "string|null", "face_model": "string|null",
  "recovery": "object|null",
  "notice": "string|null"
};
/* shape:end */

function typeOf(x) {
  if (x === null) return "null";
  if (Array.isArray(x)) return "array";
  return typeof x;
}

/** Every place where `value` does not match `shape` ("" when it matches), as paths. */
export function mismatches(value, shape = STATE_SHAPE, path = "state") {
  const out = [];
  if (typeof shape === "string") {
    if (!shape.split("|").includes(typeOf(value))) out.push(`${path}: ${typeOf(value)}, not ${shape}`);
    return out;
  }
  if (Array.isArray(shape)) {
    if (!Array.isArray(value)) return [`${path}: ${typeOf(value)}, not a list`];
    value.forEach((x, i) => out.push(...mismatches(x, shape[0], `${path}[${i}]`)));
    return out;
  }
  if (typeOf(value) !== "object") return [`${path}: ${typeOf(value)}, not an object`];
  if ("*" in shape) {
    for (const [k, x] of Object.entries(value)) out.push(...mismatches(x, shape["*"], `${path}.${k}`));
    return out;
  }
  for (const k of Object.keys(shape)) {
    if (!(k in value)) out.push(`${path}.${k}: missing`);
    else out.push(...mismatches(value[k], shape[k], `${path}.${k}`));
  }
  for (const k of Object.keys(value)) if (!(k in shape)) out.push(`${path}.${k}: not in the shape`);
  return out;
}

/** Where what a delta brought does not match `shape`: the fields it set, and the entries
 *  of the lists and tables it changed (the rest was checked when it came). */
export function deltaMismatches(changes, shape = STATE_SHAPE, path = "state") {
  if (!changes) return [];
  if (changes.kind === "list") return mismatches(changes.changed || [], shape, path);
  if (changes.kind === "map") return mismatches(changes.changed || {}, shape, path);
  const out = [];
  for (const [k, x] of Object.entries(changes.set || {})) {
    out.push(...(k in shape ? mismatches(x, shape[k], `${path}.${k}`) : [`${path}.${k}: not in the shape`]));
  }
  for (const [k, inner] of Object.entries(changes.sub || {})) {
    out.push(...(k in shape ? deltaMismatches(inner, shape[k], `${path}.${k}`) : [`${path}.${k}: not in the shape`]));
  }
  for (const k of changes.unset || []) if (k in shape) out.push(`${path}.${k}: missing`);
  return out;
}

/** The domain of a variable: {lo, hi, lo_text, hi_text} (null ends: infinite). */
export function bound(state, variable) {
  return state.domains.bounds[variable] || { lo: null, hi: null, lo_text: null, hi_text: null };
}

/** Indexes over a state: points by id, constraints by id, each lane's points in time order.
 *  With `prev` (the indexes of the state before, `{state, ...indexes}`), what a delta left
 *  as it was is reused: the constraints' and lanes' indexes when those lists are the same,
 *  each lane none of whose points changed (4000 points: a few ms less per state). */
export function index(state, prev = null) {
  const cpById = new Map(state.cps.map((c) => [c.id, c]));
  const was = prev && prev.state;
  const conById = was && was.constraints === state.constraints ? prev.conById
    : new Map(state.constraints.map((c) => [c.id, c]));
  const sameLanes = was && was.parameters === state.parameters && was.cps.length === state.cps.length;
  const paramIndex = sameLanes ? prev.paramIndex : new Map(state.parameters.map((p, i) => [p.name, i]));
  const dirty = new Set();
  if (sameLanes) {
    for (const c of state.cps) {
      const old = prev.cpById.get(c.id);
      if (old === c) continue;
      if (!old) return index(state);  // a point added (and one removed): all of it
      dirty.add(c.parameter).add(old.parameter);
    }
  }
  const lanes = new Map(state.parameters.map((p) => [p.name, sameLanes && !dirty.has(p.name) ? prev.lanes.get(p.name) : []]));
  for (const c of state.cps) if (!sameLanes || dirty.has(c.parameter)) lanes.get(c.parameter).push(c);
  for (const [name, list] of lanes) if (!sameLanes || dirty.has(name)) list.sort((a, b) => a.t - b.t);
  return { cpById, conById, paramIndex, lanes };
}
