/* The live re-solve of a drag: where the release would put every point, the dragged one
 * included, shown while the pointer moves.
 *
 * One preview request is in flight at a time, and only the pointer's latest position is
 * ever sent: positions that came while one was in flight are dropped for the newest,
 * so a slow re-solve (a 4000-point scene) shows fewer previews, never stale ones, and
 * the preview never switches itself off. The server's preview is the move's own
 * re-solve (the same clamp: the time into its domain, then the value into its domain
 * at that time), so the dragged point is drawn where the release will leave it. */

/** The body a drag sends (to preview and, on release, to move): each coordinate whose
 *  dragged text differs from the point's. `c` is the point as the state has it. */
export function dragBody(d, c) {
  const body = { cp: d.id };
  if (d.tText !== c.t_text) body.t = d.tText;
  if (d.vText !== c.v_text) body.v = d.vText;
  return body;
}

/** A drag body's key: two bodies with one key are answered with one preview. */
export const bodyKey = (body) => `${body.t ?? ""}|${body.v ?? ""}`;

/** Where a dragged point `d` (the point `c` as the state has it) is drawn: the preview's
 *  re-solved coordinates when the preview is of the pointer's current position; else the
 *  pointer's for the coordinates being dragged and the last preview's (or the point's
 *  own) for the others. */
export function draggedAt(d, c) {
  const body = dragBody(d, c), p = d.preview && d.preview[d.id];
  if (p && d.previewKey === bodyKey(body)) return { t: p[0], v: p[1] };
  return { t: body.t !== undefined || !p ? d.t : p[0], v: body.v !== undefined || !p ? d.v : p[1] };
}

/** The previews of one page's drags. `ask(body)` asks the server (resolves to its answer
 *  or null), `drag()` is the drag in progress (or null), `point(id)` the point as the
 *  state has it, `shown()` redraws, `enabled()` says whether live previews are on; each
 *  round trip (ms, by `now()`) is pushed onto `times`. `request()` is called on every
 *  pointer move; `settled()` is true when the preview shown is of the current position. */
export function previews({ ask, drag, point, shown, enabled = () => true, now = () => performance.now(), times = [] }) {
  let flying = false;
  async function request() {
    const d = drag();
    if (!d || !d.moved || flying || !enabled()) return;
    const body = dragBody(d, point(d.id)), key = bodyKey(body);
    if (key === d.previewKey) return;
    if (body.t === undefined && body.v === undefined) { d.preview = null; d.previewKey = key; shown(); return; }
    flying = true;
    const started = now();
    const data = await ask(body);
    flying = false;
    times.push(now() - started);
    if (drag() === d) {  // else released meanwhile: the move's answer is drawn
      d.preview = data ? data.preview : null;
      d.previewTexts = data ? data.dragged : null;
      d.previewKey = key;  // a failed one is asked again when the pointer moves
      shown();
    }
    request();  // the newest position, if the pointer moved meanwhile
  }
  function settled() {
    const d = drag();
    return !d || !d.moved || !enabled() || (!flying && d.previewKey === bodyKey(dragBody(d, point(d.id))));
  }
  return { request, settled, inFlight: () => flying };
}
