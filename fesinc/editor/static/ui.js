/* The page's own state, in one object: what the server sent (S and its indexes) and
 * what is the page's alone (view, selection, drag, lanes shown...). Every module reads
 * and writes this object; nothing else is mutable at module level. */

import { index } from "./state.js";

export const ui = {
  S: null,                                   // the last state the server sent
  cpById: new Map(), conById: new Map(), paramIndex: new Map(), lanes: new Map(),
  view: { t0: 0, t1: 10, fitted: false },
  playhead: 0, playing: false, speed: 1, range: null,  // range: [in, out] seconds or null
  selected: null,                            // the primary selected point (the inspector's)
  selection: new Set(),                      // every selected point (the primary included)
  selectedConstraint: null, hoverConstraint: null,
  conflict: null,                            // {ids, cps, error, texts, attempt} after a refusal
  why: null,                                 // {variable, end, items} after a drag stopped at an end
  drag: null, group: null, pan: null, box: null, scrubbing: false,
  editing: null,                             // constraint id whose interval is being edited
  width: 900, laneH: 96,
  hidden: new Set(), solo: new Set(), locked: new Set(), filter: "",
  zoom: new Map(),                           // lane -> [lo, hi] of its value axis (zoomed)
  normalize: false,
  clipboard: [],
  peaks: null,                               // the audio's waveform: {min, max, duration}
  keymap: "default",
  character: null,                           // the preview face's character (null: the first)
  lastDown: null,                            // {time, x, y} of the last background press (double-click)
  plan: undefined,                           // the lanes the states since the last drawing changed (redraw.js)
  // page-side ms: pointer move -> drawn, release -> redrawn (its DOM written; painted: the
  // frame after it drawn), preview round trips
  timings: { feedback: [], redraw: [], painted: [], preview: [] },
};

/** Take a new state from the server and rebuild the indexes; drop what no longer exists. */
export function takeState(st) {
  const prev = ui.S ? { state: ui.S, cpById: ui.cpById, conById: ui.conById, paramIndex: ui.paramIndex, lanes: ui.lanes } : null;
  ui.S = st;
  Object.assign(ui, index(st, prev));
  if (ui.selected && !ui.cpById.has(ui.selected)) ui.selected = null;
  for (const id of [...ui.selection]) if (!ui.cpById.has(id)) ui.selection.delete(id);
  if (ui.selected) ui.selection.add(ui.selected);
  if (ui.selectedConstraint && !ui.conById.has(ui.selectedConstraint)) ui.selectedConstraint = null;
  if (ui.editing && !ui.conById.has(ui.editing)) ui.editing = null;
  for (const set of [ui.hidden, ui.solo, ui.locked]) for (const n of [...set]) if (!ui.paramIndex.has(n)) set.delete(n);
  ui.playhead = Math.min(ui.playhead, st.duration);
}

/** Select exactly these points (the first is the primary). */
export function selectOnly(ids) {
  ui.selection = new Set(ids);
  ui.selected = ids.length ? ids[0] : null;
}
