/* Deltas: the server answers an edit with what changed since the version the page holds
 * (fesinc/editor/delta.py writes the format down), and the page applies it here. Pure
 * functions, no DOM: unit-tested with node --test.
 *
 *   {base, version, changes}   changes: null (nothing changed) or, recursively,
 *   {kind: "object", set: {field: value}, sub: {field: changes}, unset: [field]}
 *   {kind: "list", key: "id", changed: [entry], removed: [key], order: [key]}
 *   {kind: "map", changed: {name: value}, removed: [name]}
 */

function applyChanges(value, ch) {
  if (ch.kind === "object") {
    const out = { ...value };
    for (const k of ch.unset || []) delete out[k];
    for (const [k, inner] of Object.entries(ch.sub || {})) out[k] = applyChanges(out[k], inner);
    return Object.assign(out, ch.set || {});
  }
  if (ch.kind === "map") {
    const out = { ...value };
    for (const k of ch.removed || []) delete out[k];
    return Object.assign(out, ch.changed || {});
  }
  if (ch.kind === "list") {
    const key = ch.key, gone = new Set(ch.removed || []);
    const fresh = new Map((ch.changed || []).map((e) => [e[key], e]));
    const out = [];
    for (const e of value) {
      if (gone.has(e[key])) continue;
      if (fresh.has(e[key])) { out.push(fresh.get(e[key])); fresh.delete(e[key]); } else out.push(e);
    }
    out.push(...fresh.values());
    if (!ch.order) return out;
    const at = new Map(out.map((e) => [e[key], e]));
    return ch.order.map((k) => at.get(k));
  }
  throw new Error(`unknown kind of changes: ${ch.kind}`);
}

/** The state `delta` leads to from `state` (left as it is; unchanged parts are shared).
 *  Throws when `state` is not the delta's base version (the page then asks for it all). */
export function applyDelta(state, delta) {
  if (!state || state.version !== delta.base) {
    throw new Error(`a delta from version ${delta.base} for version ${state ? state.version : "none"}`);
  }
  const out = delta.changes ? applyChanges(state, delta.changes) : { ...state };
  out.version = delta.version;
  return out;
}
