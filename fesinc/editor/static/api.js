/* Talking to the server: one queue of calls (answered in order), the token, and the
 * page's busy / answered-calls markers (the browser tests wait on them).
 *
 * The page holds the last state the server sent; every edit says which version that is
 * (X-Fesinc-Since) and is answered with the delta from it (delta.js applies it), or with
 * the whole state when the server no longer has that version. A delta that does not fit
 * the held state makes the page ask for the whole state. */

import { applyDelta } from "./delta.js";

const TOKEN = new URLSearchParams(location.search).get("token") || "";
const HEADERS = { "Content-Type": "application/json", "X-Fesinc-Token": TOKEN };

let queue = Promise.resolve(), pending = 0, calls = 0, held = null;
const hooks = { state: () => {}, lost: () => {}, refused: () => {} };

/** The last answers (states, deltas, previews...): {op, bytes, delta, server} (server: the
 *  ms the server says it took, its Server-Timing; null when it does not say). */
export const traffic = [];
function note(op, res, text, isDelta) {
  const took = /dur=([\d.]+)/.exec(res.headers.get("server-timing") || "");
  traffic.push({ op, bytes: +(res.headers.get("content-length") || text.length), delta: isDelta,
    server: took ? +took[1] : null });
  if (traffic.length > 500) traffic.shift();
}

async function whole() {
  const res = await fetch("/api/state", { headers: { "X-Fesinc-Token": TOKEN } });
  const text = await res.text();
  note("state", res, text, false);
  return JSON.parse(text);
}

/** The state an answer leads to and the delta it came by: its whole `state` [st, null], or
 *  its `delta` applied to the held one [st, delta] (the whole state fetched when it does not
 *  fit); null when nothing changed. */
async function stateOf(data) {
  if (data.state && data.state.version !== undefined) return [data.state, null];
  if (!data.delta) return null;
  if (held && data.delta.changes === null && data.delta.version === held.version) return null;
  try { return [applyDelta(held, data.delta), data.delta]; } catch (e) { return [await whole(), null]; }
}

export const token = () => TOKEN;
export const idle = () => queue;
export const busy = () => pending > 0;

/** Where the answers go: `state(st, delta)` for every new state (delta: what it came by, or
 *  null for a whole state), `lost()` when the server is gone, `refused(msg)` on a 403. */
export function onAnswers(h) { Object.assign(hooks, h); }

/** One API call, queued behind the others; resolves to {status, data}. */
export function api(op, body) {
  const run = async () => {
    pending++; document.body.dataset.busy = "1";
    try {
      const get = op === "state";
      const headers = held && !get ? { ...HEADERS, "X-Fesinc-Since": String(held.version) } : HEADERS;
      const res = await fetch(get ? "/api/state" : `/api/${op}`, {
        method: get ? "GET" : "POST", headers,
        body: get ? undefined : JSON.stringify(body || {}),
      });
      let data, text = "";
      try { text = await res.text(); data = JSON.parse(text); } catch (e) { data = { error: `the editor answered ${res.status}` }; }
      if (get || data.state || data.delta) note(op, res, text, !!data.delta);
      const got = await stateOf(get ? { state: data } : data);
      if (got) { held = got[0]; hooks.state(...got); }
      if (res.status === 403) hooks.refused(data.error || "refused by the editor");
      return { status: res.status, data };
    } catch (e) {
      hooks.lost();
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

/** A read-only call outside the queue (live previews, group domains, "why here?"):
 *  resolves to the answer's JSON, or null on any failure. */
export async function ask(op, body) {
  try {
    const res = await fetch(`/api/${op}`, { method: "POST", headers: HEADERS, body: JSON.stringify(body) });
    const text = await res.text();
    note(op, res, text, false);
    return res.ok ? JSON.parse(text) : null;
  } catch (e) { return null; }
}

/** Take another tab's edits: the state if it changed since the held one (its delta
 *  applied), drawn when `accept()` still says so when it arrives (no call in flight). */
export async function poll(accept) {
  if (!held || pending) return;
  try {
    const res = await fetch(`/api/state?since=${held.version}`, { headers: { "X-Fesinc-Token": TOKEN } });
    if (!res.ok) return;
    const data = await res.json();
    if (data.unchanged || pending || !accept()) return;
    const got = await stateOf(data.delta ? data : { state: data });
    if (got && !pending && accept()) { held = got[0]; hooks.state(...got); }
  } catch (e) { /* the next poll tries again */ }
}
