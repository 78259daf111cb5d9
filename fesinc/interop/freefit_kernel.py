"""The float search of :mod:`fesinc.interop.freefit` compiled with numba (optional).

The same breadth-first search over frames as :class:`fesinc.interop.freefit._Search`
(sources as convex polygons in (start value, slope), domination, the merge of old
sources, the walk back), over preallocated numpy arrays instead of Python objects.
Like the Python float search it is only a relaxation: its polyline is checked exactly
by the caller, which falls back to the generic searches when the check fails or when
this kernel gives up (:data:`OVERFLOW`: a polygon outgrew :data:`CAP` vertices).

Only imported by :func:`fesinc.interop.freefit.kernel` (numba loads lazily, never at
``import fesinc``). Compiled functions are cached on disk (``cache=True``); where the
package's own folder is read-only numba's user-wide cache locator takes over, or
``NUMBA_CACHE_DIR`` when set.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

#: Vertices a source's polygon may have (each cut adds at most one).
CAP = 256
#: Status codes of :func:`search`.
OK, WALK_FAILED, OVERFLOW = 0, 1, 2
#: Decimal digits a vertex value may have (shortest decimal in the middle half).
DIGITS = 12

_I = np.int64
#: The columns of a source's row: its frame, tag (the depth its rays reach), alive
#: (0/1), born (its newest window's frame), window list (head and tail node, length),
#: polygon slot.
S_A, S_TAG, S_ALIVE, S_BORN, S_HEAD, S_TAIL, S_CNT, S_SLOT = range(8)
_F = np.float64


@njit(cache=True)
def _grow(arr: Any, need: int) -> Any:  # pragma: no cover - compiled
    if need <= arr.shape[0]:
        return arr
    out = np.empty(max(need, 2 * arr.shape[0]), arr.dtype)
    out[:arr.shape[0]] = arr
    return out


@njit(cache=True)
def _grow2(arr: Any, need: int) -> Any:  # pragma: no cover - compiled
    if need <= arr.shape[0]:
        return arr
    out = np.empty((max(need, 2 * arr.shape[0]), arr.shape[1]), arr.dtype)
    out[:arr.shape[0]] = arr
    return out


@njit(cache=True, inline="always")
def _clip(pu: Any, ps: Any, slot: int, n: int, d: float, c: float, upper: bool,
          vals: Any, ou: Any, os_: Any) -> int:  # pragma: no cover - compiled
    """Cut the polygon ``pu[slot, :n], ps[slot, :n]`` by ``u + s d <= c`` (``upper``) or
    ``>= c`` in place (as :func:`fesinc.interop.freefit._clip`); the new vertex count,
    -1 when it would outgrow :data:`CAP`."""
    if n == 0:
        return 0
    worst = -np.inf
    for i in range(n):
        v = pu[slot, i] + ps[slot, i] * d - c if upper else c - pu[slot, i] - ps[slot, i] * d
        vals[i] = v
        if v > worst:
            worst = v
    if worst <= 0:
        return n
    m = 0
    pu_, ps_, pv = pu[slot, n - 1], ps[slot, n - 1], vals[n - 1]
    for i in range(n):
        qu, qs, qv = pu[slot, i], ps[slot, i], vals[i]
        if (qv <= 0) != (pv <= 0):
            t = pv / (pv - qv)
            xu, xs = pu_ + t * (qu - pu_), ps_ + t * (qs - ps_)
            if m == 0 or ou[m - 1] != xu or os_[m - 1] != xs:
                if m >= CAP:
                    return -1
                ou[m], os_[m] = xu, xs
                m += 1
        if qv <= 0 and (m == 0 or ou[m - 1] != qu or os_[m - 1] != qs):
            if m >= CAP:
                return -1
            ou[m], os_[m] = qu, qs
            m += 1
        pu_, ps_, pv = qu, qs, qv
    if m > 1 and ou[0] == ou[m - 1] and os_[0] == os_[m - 1]:
        m -= 1
    for i in range(m):
        pu[slot, i], ps[slot, i] = ou[i], os_[i]
    return m


@njit(cache=True)
def _hull(u: Any, s: Any, ou: Any, os_: Any) -> int:  # pragma: no cover - compiled
    """The convex hull of the points ``(u, s)``, counter-clockwise, into ``ou, os_``
    (Andrew's monotone chain, as :func:`fesinc.interop.freefit._hull`); its size, -1
    beyond :data:`CAP`."""
    order = np.argsort(s, kind="mergesort")
    order = order[np.argsort(u[order], kind="mergesort")]
    pu = np.empty(len(u), _F)
    ps = np.empty(len(u), _F)
    n = 0
    for k in order:
        if n == 0 or pu[n - 1] != u[k] or ps[n - 1] != s[k]:
            pu[n], ps[n] = u[k], s[k]
            n += 1
    if n <= 2:
        if n > CAP:
            return -1
        for i in range(n):
            ou[i], os_[i] = pu[i], ps[i]
        return n
    hu = np.empty(2 * n, _F)
    hs = np.empty(2 * n, _F)
    m = 0
    for rev in range(2):
        start = m
        for step in range(n):
            i = step if rev == 0 else n - 1 - step
            qu, qs = pu[i], ps[i]
            while m - start >= 2 and ((hu[m - 1] - hu[m - 2]) * (qs - hs[m - 2])
                                      - (hs[m - 1] - hs[m - 2]) * (qu - hu[m - 2])) <= 0:
                m -= 1
            hu[m], hs[m] = qu, qs
            m += 1
        m -= 1  # the chain's last point starts the other chain
    if m > CAP:
        return -1
    for i in range(m):
        ou[i], os_[i] = hu[i], hs[i]
    return m


@njit(cache=True)
def _choose(a: float, b: float, low: float, high: float) -> tuple[int, int, float]:
    """A short decimal ``n / 10**d`` in the middle half of ``[a, b]``, clamped to
    ``[low, high]``: ``(n, d, value)``; ``d = -1`` means ``low``, ``-2`` ``high``."""
    q = (b - a) / 4
    lo2, hi2 = a + q, b - q
    n, d = 0, -3
    for dd in range(DIGITS + 1):
        scale = 10.0 ** dd
        if max(abs(lo2), abs(hi2)) * scale > 2.0 ** 52:
            break  # beyond a float's integers
        c = math.ceil(lo2 * scale)
        if c <= hi2 * scale:
            n, d = int(c), dd
            break
    if d == -3:  # the middle, rounded to the finest decimal a float holds
        d = 0
        while d < DIGITS and max(abs(lo2), abs(hi2)) * 10.0 ** (d + 1) <= 2.0 ** 52:
            d += 1
        n = int(round((lo2 + (hi2 - lo2) / 2) * 10.0 ** d))  # noqa: RUF046 - numba
    v = n / 10.0 ** d
    if v < low:
        return 0, -1, low
    if v > high:
        return 0, -2, high
    return n, d, v


@njit(cache=True)
def _start_values(xs: Any, ys: Any, e: float, a: int, u1: float, u2: float, b: int,
                  w: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """The values in ``[u1, u2]`` at ``a`` whose segment to ``(b, w)`` passes every
    sample between (as ``_Search.start_values``)."""
    dist = b - a
    j = np.searchsorted(xs, a, side="right")
    while j < len(xs) and xs[j] < b:
        x = xs[j]
        cu = b - x
        base = w * (x - a)
        lo_u = ((ys[j] - e) * dist - base) / cu
        hi_u = ((ys[j] + e) * dist - base) / cu
        u1, u2 = max(u1, lo_u), min(u2, hi_u)
        j += 1
    return u1, u2


@njit(cache=True)
def search(xs: Any, ys: Any, e: float, lo: float, hi: float, slack: float,
           merge_age: int, merge_sources: int, e_back: float, low: float,
           high: float) -> tuple[int, int, Any, Any, Any]:  # pragma: no cover - compiled
    """The float search and its walk back: ``(status, count, frames, numerators,
    digits)`` — the vertex values as decimals ``numerator / 10**digits`` (digits -1:
    ``low``, -2: ``high``). ``merge_age < 0``: never merge."""
    x0, xn = xs[0], xs[-1]
    nf = xn - x0 + 1
    at = np.full(nf, -1, _I)
    for j in range(len(xs)):
        at[xs[j] - x0] = j
    smax = hi - lo + 1
    K = np.empty(nf, _I)
    pstart = np.empty(nf + 1, _I)  # pieces of frame f: pstart[f] .. pstart[f+1]
    plo = np.empty(64, _F)
    phi = np.empty(64, _F)
    pcs = np.empty(65, _I)  # piece i: contributions pcs[i] .. pcs[i+1]; one longer than plo
    c_head = np.empty(64, _I)
    c_cnt = np.empty(64, _I)
    np_, nc = 0, 0
    # windows (a, u1, u2), each a node of its source's linked list (the next window)
    win_a = np.empty(64, _I)
    win_u1 = np.empty(64, _F)
    win_u2 = np.empty(64, _F)
    node_next = np.empty(64, _I)
    nw = 0
    # sources
    S = np.empty((64, 8), _I)  # one row per source: the columns below
    ns = 0
    poly_u = np.empty((64, CAP), _F)
    poly_s = np.empty((64, CAP), _F)
    poly_n = np.zeros(64, _I)
    free = np.empty(64, _I)  # free slots (a stack)
    nfree = 0
    nslots = 0
    live = np.empty(64, _I)
    nlive = 0
    keep = np.empty(64, _I)
    tu = np.empty(CAP + 2, _F)
    vals = np.empty(CAP + 2, _F)
    ts = np.empty(CAP + 2, _F)
    full_source = np.full(nf + 4, -1, _I)  # the newest full source of each tag
    # per-frame scratch
    g_w1 = np.empty(64, _F)
    g_w2 = np.empty(64, _F)
    g_src = np.empty(64, _I)
    r_src = np.empty(64, _I)
    r_w1 = np.empty(64, _F)
    r_w2 = np.empty(64, _F)
    c_src = np.empty(64, _I)
    c_up = np.empty(64, np.bool_)
    c_down = np.empty(64, np.bool_)
    order = np.empty(64, _I)
    tags = np.empty(64, _I)  # merge scratch
    olds = np.empty(64, _I)
    group = np.empty(64, _I)
    done = np.empty(64, np.bool_)
    hull_u = np.empty(256, _F)
    hull_s = np.empty(256, _F)
    l0 = max(lo, ys[0] - e)
    h0 = min(hi, ys[0] + e)
    K[0] = 1
    pstart[0] = 0
    plo[0], phi[0] = l0, h0
    pcs[0] = 0
    pcs[1] = 0
    np_ = 1
    pstart[1] = 1
    new_a = np.empty(8, _I)
    new_u1 = np.empty(8, _F)
    new_u2 = np.empty(8, _F)
    new_tag = np.empty(8, _I)
    new_a[0], new_u1[0], new_u2[0], new_tag[0] = x0, l0, h0, 2
    nnew = 1
    kprev = 1
    for b in range(x0 + 1, xn + 1):
        # create the sources queued at the previous frame (the Python search appends
        # them at the end of that frame, then merges: both happen here)
        if nw + nnew > win_a.shape[0]:
            win_a = _grow(win_a, nw + nnew)
            win_u1 = _grow(win_u1, nw + nnew)
            win_u2 = _grow(win_u2, nw + nnew)
            node_next = _grow(node_next, nw + nnew)
        if ns + nnew + 4 > S.shape[0]:  # also room for this frame's merged sources
            need = ns + nnew + 4
            S = _grow2(S, need)
        for q in range(nnew):
            win_a[nw], win_u1[nw], win_u2[nw] = new_a[q], new_u1[q], new_u2[q]
            node_next[nw] = -1
            S[ns, S_A], S[ns, S_TAG], S[ns, S_ALIVE] = new_a[q], new_tag[q], 1
            S[ns, S_BORN] = new_a[q]
            S[ns, S_HEAD], S[ns, S_TAIL], S[ns, S_CNT] = nw, nw, 1
            if nfree > 0:
                nfree -= 1
                slot = free[nfree]
            else:
                if nslots + 1 > poly_n.shape[0]:
                    poly_u = _grow2(poly_u, nslots + 1)
                    poly_s = _grow2(poly_s, nslots + 1)
                    poly_n = _grow(poly_n, nslots + 1)
                slot = nslots
                nslots += 1
            S[ns, S_SLOT] = slot
            u1, u2 = new_u1[q], new_u2[q]
            poly_u[slot, 0], poly_s[slot, 0] = u1, -smax
            poly_u[slot, 1], poly_s[slot, 1] = u2, -smax
            poly_u[slot, 2], poly_s[slot, 2] = u2, smax
            poly_u[slot, 3], poly_s[slot, 3] = u1, smax
            poly_n[slot] = 4
            if nlive + 1 > live.shape[0]:
                live = _grow(live, nlive + 1)
            live[nlive] = ns
            nlive += 1
            nw += 1
            ns += 1
        nnew = 0
        # merge old sources (at the end of the previous frame in the Python search)
        if merge_age >= 0 and nlive > merge_sources:
            bm = b - 1
            if nlive > keep.shape[0]:
                keep = _grow(keep, nlive)
            if nlive > tags.shape[0]:
                tags = np.empty(2 * nlive, _I)
                olds = np.empty(2 * nlive, _I)
                group = np.empty(2 * nlive, _I)
                done = np.empty(2 * nlive, np.bool_)
            nk = 0
            nold = 0
            for q in range(nlive):
                src = live[q]
                if not S[src, S_ALIVE]:
                    free[nfree] = S[src, S_SLOT]
                    nfree += 1
                    continue
                if bm - S[src, S_BORN] > merge_age:
                    olds[nold] = src
                    tags[nold] = S[src, S_TAG]
                    nold += 1
                else:
                    keep[nk] = src
                    nk += 1
            done[:nold] = False
            for q in range(nold):
                if done[q]:
                    continue
                tag = tags[q]
                ng = 0
                npts = 0
                for r in range(q, nold):
                    if not done[r] and tags[r] == tag:
                        done[r] = True
                        group[ng] = olds[r]
                        ng += 1
                        npts += poly_n[S[olds[r], S_SLOT]]
                if ng == 1:
                    keep[nk] = group[0]
                    nk += 1
                    continue
                if npts > hull_u.shape[0]:
                    hull_u = np.empty(2 * npts, _F)
                    hull_s = np.empty(2 * npts, _F)
                m = 0
                born = 0
                for r in range(ng):
                    src = group[r]
                    slot = S[src, S_SLOT]
                    d = bm - S[src, S_A]
                    for i in range(poly_n[slot]):
                        hull_u[m] = poly_u[slot, i] + poly_s[slot, i] * d
                        hull_s[m] = poly_s[slot, i]
                        m += 1
                    born = max(born, S[src, S_BORN])
                # the merged source takes the first member's slot; the others are freed
                first = group[0]
                slot = S[first, S_SLOT]
                hn = _hull(hull_u[:m], hull_s[:m], tu, ts)
                if hn < 0:
                    return OVERFLOW, 0, np.empty(0, _I), np.empty(0, _I), np.empty(0, _I)
                for i in range(hn):
                    poly_u[slot, i], poly_s[slot, i] = tu[i], ts[i]
                poly_n[slot] = hn
                for r in range(1, ng):
                    free[nfree] = S[group[r], S_SLOT]
                    nfree += 1
                # link the members' window lists one after the other
                for r in range(ng - 1):
                    node_next[S[group[r], S_TAIL]] = S[group[r + 1], S_HEAD]
                if ns + 1 > S.shape[0]:
                    S = _grow2(S, ns + 1)
                cnt = 0
                for r in range(ng):
                    cnt += S[group[r], S_CNT]
                    S[group[r], S_ALIVE] = 0
                S[ns, S_A], S[ns, S_TAG], S[ns, S_ALIVE], S[ns, S_BORN] = bm, tag, 1, born
                S[ns, S_HEAD], S[ns, S_TAIL] = S[first, S_HEAD], S[group[ng - 1], S_TAIL]
                S[ns, S_CNT] = cnt
                S[ns, S_SLOT] = slot
                keep[nk] = ns
                nk += 1
                ns += 1
            live, keep = keep, live
            nlive = nk
        f = b - x0
        j = at[f]
        if j < 0:
            lb, hb = lo, hi
        else:
            lb, hb = max(lo, ys[j] - e), min(hi, ys[j] + e)
        ng_, nr, ncut, nk = 0, 0, 0, 0
        if nlive > keep.shape[0]:  # keep and live swap: each its own size
            keep = _grow(keep, nlive)
        if nlive > g_w1.shape[0]:
            g_w1 = _grow(g_w1, nlive)
            g_w2 = _grow(g_w2, nlive)
            g_src = _grow(g_src, nlive)
            r_src = _grow(r_src, nlive)
            r_w1 = _grow(r_w1, nlive)
            r_w2 = _grow(r_w2, nlive)
            c_src = _grow(c_src, nlive)
            c_up = _grow(c_up, nlive)
            c_down = _grow(c_down, nlive)
            order = _grow(order, nlive)
        for q in range(nlive):
            src = live[q]
            slot = S[src, S_SLOT]
            if not S[src, S_ALIVE] or S[src, S_TAG] < kprev:
                free[nfree] = slot
                nfree += 1
                continue
            d = b - S[src, S_A]
            w1, w2 = np.inf, -np.inf
            for i in range(poly_n[slot]):
                v = poly_u[slot, i] + poly_s[slot, i] * d
                w1 = min(w1, v)
                w2 = max(w2, v)
            up, down = w2 > hb, w1 < lb
            if down:
                w1 = lb
            if up:
                w2 = hb
            if w1 > w2:
                if j < 0:
                    keep[nk] = src
                    nk += 1
                else:
                    free[nfree] = slot
                    nfree += 1
                continue
            keep[nk] = src
            nk += 1
            if j >= 0 and (up or down):
                c_src[ncut], c_up[ncut], c_down[ncut] = src, up, down
                ncut += 1
            if S[src, S_TAG] == kprev:
                g_w1[ng_], g_w2[ng_], g_src[ng_] = w1, w2, src
                ng_ += 1
            else:
                r_src[nr], r_w1[nr], r_w2[nr] = src, w1, w2
                nr += 1
        live, keep = keep, live
        nlive = nk
        # the pieces of frame b
        p0 = np_
        if ng_ > 0:
            kb = kprev
            for q in range(ng_):  # a stable insertion sort by w1 (few pieces)
                r = q
                while r > 0 and g_w1[order[r - 1]] > g_w1[q]:
                    order[r] = order[r - 1]
                    r -= 1
                order[r] = q
            if np_ + ng_ + 1 > plo.shape[0]:
                plo = _grow(plo, np_ + ng_ + 1)
                phi = _grow(phi, np_ + ng_ + 1)
                pcs = _grow(pcs, plo.shape[0] + 1)
            if nc + ng_ > c_head.shape[0]:
                c_head = _grow(c_head, nc + ng_)
                c_cnt = _grow(c_cnt, nc + ng_)
            for qq in range(ng_):
                q = order[qq]
                w1, w2, src = g_w1[q], g_w2[q], g_src[q]
                if np_ > p0 and w1 <= phi[np_ - 1]:
                    phi[np_ - 1] = max(phi[np_ - 1], w2)
                else:
                    plo[np_], phi[np_] = w1, w2
                    pcs[np_] = nc
                    np_ += 1
                c_head[nc], c_cnt[nc] = S[src, S_HEAD], S[src, S_CNT]
                nc += 1
                pcs[np_] = nc
        else:
            kb = kprev + 1
            if np_ + 2 > plo.shape[0]:
                plo = _grow(plo, np_ + 2)
                phi = _grow(phi, np_ + 2)
                pcs = _grow(pcs, plo.shape[0] + 1)
            plo[np_], phi[np_] = lb, hb
            pcs[np_] = nc
            np_ += 1
            pcs[np_] = nc
            nr = 0
        K[f] = kb
        pstart[f] = p0
        pstart[f + 1] = np_
        if kb == kprev:  # domination
            tag = kb + 1
            for q in range(nr):
                src = r_src[q]
                if S[src, S_TAG] != tag:
                    continue
                w1, w2 = r_w1[q], r_w2[q]
                low_p, high_p = -1, -1
                for p in range(p0, np_):
                    if low_p < 0 and plo[p] - slack <= w1 <= phi[p] + slack:
                        low_p = p
                    if high_p < 0 and plo[p] - slack <= w2 <= phi[p] + slack:
                        high_p = p
                if low_p >= 0 and low_p == high_p:
                    S[src, S_ALIVE] = 0
                    continue
                slot = S[src, S_SLOT]
                d = b - S[src, S_A]
                n = poly_n[slot]
                if low_p >= 0:
                    n = _clip(poly_u, poly_s, slot, n, d, phi[low_p] - slack, False,
                              vals, tu, ts)
                if high_p >= 0 and n > 0:
                    n = _clip(poly_u, poly_s, slot, n, d, plo[high_p] + slack, True,
                              vals, tu, ts)
                if n < 0:
                    return OVERFLOW, 0, np.empty(0, _I), np.empty(0, _I), np.empty(0, _I)
                poly_n[slot] = n
                if n == 0:
                    S[src, S_ALIVE] = 0
        if ncut > 0:  # the sample at b cuts the sources whose rays pass it above or below
            gone = False
            for q in range(ncut):
                src = c_src[q]
                if not S[src, S_ALIVE]:
                    continue
                slot = S[src, S_SLOT]
                d = b - S[src, S_A]
                n = poly_n[slot]
                if c_up[q]:
                    n = _clip(poly_u, poly_s, slot, n, d, hb, True, vals, tu, ts)
                if c_down[q] and n > 0:
                    n = _clip(poly_u, poly_s, slot, n, d, lb, False, vals, tu, ts)
                if n < 0:
                    return OVERFLOW, 0, np.empty(0, _I), np.empty(0, _I), np.empty(0, _I)
                poly_n[slot] = n
                gone = gone or n == 0
            if gone:
                nk = 0
                for q in range(nlive):
                    src = live[q]
                    if poly_n[S[src, S_SLOT]] > 0:
                        live[nk] = src
                        nk += 1
                    else:
                        free[nfree] = S[src, S_SLOT]
                        nfree += 1
                        S[src, S_ALIVE] = 0
                nlive = nk
        # queue the new sources: one per piece, and the full source
        npieces = np_ - p0
        if npieces + 1 > new_a.shape[0]:
            new_a = _grow(new_a, npieces + 1)
            new_u1 = _grow(new_u1, npieces + 1)
            new_u2 = _grow(new_u2, npieces + 1)
            new_tag = _grow(new_tag, npieces + 1)
        for p in range(p0, np_):
            new_a[nnew], new_u1[nnew], new_u2[nnew], new_tag[nnew] = b, plo[p], phi[p], kb + 1
            nnew += 1
        old = full_source[kb + 2]
        if old >= 0:
            S[old, S_ALIVE] = 0
        full_source[kb + 2] = ns + nnew  # the id it will get
        new_a[nnew], new_u1[nnew], new_u2[nnew], new_tag[nnew] = b, lb, hb, kb + 2
        nnew += 1
        if nslots + nnew + 1 > free.shape[0]:
            free = _grow(free, nslots + nnew + 1)
        kprev = kb
    count = K[nf - 1]
    return _walk(xs, ys, e, e_back, lo, hi, low, high, at, K, pstart, plo, phi, pcs, c_head,
                 c_cnt, win_a, win_u1, win_u2, node_next, count)


@njit(cache=True)
def _walk(xs: Any, ys: Any, e: float, e_back: float, lo: float, hi: float, low: float,
          high: float, at: Any, K: Any, pstart: Any, plo: Any, phi: Any, pcs: Any,
          c_head: Any, c_cnt: Any, win_a: Any, win_u1: Any, win_u2: Any, node_next: Any,
          count: int) -> tuple[int, int, Any, Any, Any]:  # pragma: no cover
    """The walk back of ``_rebuild`` over the search's arrays."""
    x0, xn = xs[0], xs[-1]
    frames = np.empty(count + 1, _I)
    nums = np.empty(count + 1, _I)
    digs = np.empty(count + 1, _I)
    m = 0
    f = xn
    k = K[f - x0]
    a, b = _widest(pstart, plo, phi, f - x0)
    n, d, w = _choose(a, b, low, high)
    while True:
        if m >= count + 1:
            return WALK_FAILED, count, np.empty(0, _I), np.empty(0, _I), np.empty(0, _I)
        frames[m], nums[m], digs[m] = f, n, d
        m += 1
        if f == x0:
            break
        piece = -1
        if k == K[f - x0]:
            for p in range(pstart[f - x0], pstart[f - x0 + 1]):
                if plo[p] <= w <= phi[p]:
                    piece = p
                    break
        if piece < 0 or pcs[piece] == pcs[piece + 1]:
            f, k = f - 1, k - 1
            if k == K[f - x0]:
                a, b = _widest(pstart, plo, phi, f - x0)
            else:
                jj = at[f - x0]
                if jj < 0:
                    a, b = lo, hi
                else:
                    a, b = max(lo, ys[jj] - e), min(hi, ys[jj] + e)
            n, d, w = _choose(a, b, low, high)
            continue
        best_lo, best_hi, best_a = 0.0, -1.0, -1
        for c in range(pcs[piece], pcs[piece + 1]):
            node = c_head[c]
            for _ in range(c_cnt[c]):
                wi = node
                u1, u2 = _start_values(xs, ys, e_back, win_a[wi], win_u1[wi], win_u2[wi],
                                       f, w)
                if u1 <= u2 and (best_a < 0 or u2 - u1 > best_hi - best_lo):
                    best_lo, best_hi, best_a = u1, u2, win_a[wi]
                node = node_next[node]
        if best_a < 0:
            return WALK_FAILED, count, np.empty(0, _I), np.empty(0, _I), np.empty(0, _I)
        n, d, w = _choose(best_lo, best_hi, low, high)
        f, k = best_a, k - 1
    return OK, count, frames[:m][::-1].copy(), nums[:m][::-1].copy(), digs[:m][::-1].copy()


@njit(cache=True)
def _widest(pstart: Any, plo: Any, phi: Any, f: int) -> tuple[float, float]:
    best = pstart[f]
    for p in range(pstart[f], pstart[f + 1]):
        if phi[p] - plo[p] > phi[best] - plo[best]:
            best = p
    return plo[best], phi[best]
