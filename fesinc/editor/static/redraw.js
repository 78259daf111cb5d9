/* What a delta changes on the score, planned without the DOM (unit-tested with node):
 * the lanes to redraw in place, or null when the score must be drawn again whole.
 *
 * A lane is redrawn when one of its points changed (cps) or one of its points' domains
 * changed (domains.bounds); the ruler, the labels and the other lanes stay as they are.
 * Anything else the score draws from (the lanes, the constraints' links, the blocks'
 * spans, the duration, the audio) changing, a point added or removed, or the lists
 * reordered: drawn again whole. What only the panels show (version, undo labels, the
 * domains' backend...) redraws no lane. */

/** State fields the score draws from beyond points and domains: a change redraws it whole. */
export const SCORE_FIELDS = ["parameters", "constraints", "instances", "duration", "fps", "audio"];

const keysOf = (ch) => [...Object.keys(ch.set || {}), ...Object.keys(ch.sub || {}), ...(ch.unset || [])];
const cpOf = (variable) => variable.slice(0, variable.lastIndexOf("."));

/** The lanes `changes` (a delta's, see delta.js) redraws, as a Set of parameter names, or
 *  null for a whole redraw. `before` and `after` map point ids to the points of the state
 *  before and after it (a point's lane is taken from either). */
export function redrawPlan(changes, before, after) {
  const lanes = new Set();
  if (changes === null) return lanes;
  if (changes.kind !== "object") return null;
  const keys = keysOf(changes);
  if (keys.some((k) => SCORE_FIELDS.includes(k))) return null;
  const laneOf = (id) => (after.get(id) || before.get(id) || {}).parameter;
  if (keys.includes("cps")) {
    const ch = changes.sub && changes.sub.cps;
    if (!ch || ch.kind !== "list" || (ch.removed || []).length || ch.order) return null;
    for (const c of ch.changed || []) {
      const old = before.get(c.id);
      if (!old) return null;  // a new point
      lanes.add(old.parameter).add(c.parameter);
    }
  }
  if (keys.includes("domains")) {
    const ch = changes.sub && changes.sub.domains;
    if (!ch || ch.kind !== "object" || "bounds" in (ch.set || {}) || (ch.unset || []).includes("bounds")) return null;
    const b = ch.sub && ch.sub.bounds;
    if (b) {
      if (b.kind !== "map") return null;
      for (const v of [...Object.keys(b.changed || {}), ...(b.removed || [])]) {
        const lane = laneOf(cpOf(v));
        if (lane === undefined) return null;
        lanes.add(lane);
      }
    }
  }
  return lanes;
}

/** Whether two view keys (lists of what a whole redraw drew from: numbers, strings and
 *  objects compared by identity) are the same. */
export function sameKey(a, b) {
  return !!a && !!b && a.length === b.length && a.every((x, i) => x === b[i]);
}

/** Two plans in one (states that came before one drawing): `undefined` is no plan yet,
 *  null a whole redraw. */
export function mergePlans(a, b) {
  if (a === undefined) return b;
  if (a === null || b === null) return null;
  return new Set([...a, ...b]);
}
