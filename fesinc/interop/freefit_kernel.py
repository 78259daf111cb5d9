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
OK, WALK_FAILED, OVERFLOW, GROW = 0, 1, 2, 3
#: Decimal digits a vertex value may have (shortest decimal in the middle half).
DIGITS = 12

_I = np.int64
#: The columns of a source's row: its frame, tag (the depth its rays reach), alive
#: (0/1), born (its newest window's frame), window list (head and tail node, length),
#: polygon slot.
S_A, S_TAG, S_ALIVE, S_BORN, S_HEAD, S_TAIL, S_CNT, S_SLOT = range(8)
_F = np.float64


@njit(cache=True, inline="always")
def _extreme(pu: Any, ps: Any, slot: int, n: int, d: float, i: int,
             sign: float) -> int:  # pragma: no cover - compiled
    """The vertex of polygon ``slot`` maximising ``sign * (u + s d)``, climbing from
    vertex ``i``: along a convex polygon a linear function rises to its maximum and falls
    (plateaus at most: an edge parallel to its level lines, a repeated vertex), and the
    extreme moves little from one frame to the next, so the climb is short."""
    if i >= n:
        i = 0
    fi = sign * (pu[slot, i] + ps[slot, i] * d)
    for step in (1, -1):  # forward while not lower, then backward (plateaus crossed)
        for _ in range(n - 1):
            j = (i + step) % n
            fj = sign * (pu[slot, j] + ps[slot, j] * d)
            if fj < fi:
                break
            i, fi = j, fj
    return i


@njit(cache=True, inline="always")
def _clip(pu: Any, ps: Any, hint: Any, slot: int, n: int, d: float, c: float,
          upper: bool, ou: Any, os_: Any) -> int:  # pragma: no cover - compiled
    """Cut polygon ``slot`` by ``u + s d <= c`` (``upper``) or ``>= c`` in place (the
    point set of :func:`fesinc.interop.freefit._clip`): the vertices cut off are the
    chain around the extreme beyond the cut (``hint[slot]``: the vertices of least and
    greatest ``u + s d``, kept up to date), replaced by the two crossing points. The new
    vertex count, -1 when it would outgrow :data:`CAP`."""
    if n == 0:
        return 0
    sign = 1.0 if upper else -1.0
    side = 1 if upper else 0
    top = _extreme(pu, ps, slot, n, d, hint[slot, side], sign)
    if sign * (pu[slot, top] + ps[slot, top] * d - c) <= 0:
        hint[slot, side] = top
        return n
    last, k = top, 1
    while k < n:
        nx = last + 1 if last + 1 < n else 0
        if sign * (pu[slot, nx] + ps[slot, nx] * d - c) <= 0:
            break
        last, k = nx, k + 1
    if k == n:
        return 0
    first = top
    while True:
        pv = first - 1 if first > 0 else n - 1
        if sign * (pu[slot, pv] + ps[slot, pv] * d - c) <= 0:
            break
        first, k = pv, k + 1
    p = first - 1 if first > 0 else n - 1  # kept, before the cut chain
    q = last + 1 if last + 1 < n else 0  # kept, after it
    m, i = 0, q
    while True:  # the kept chain q .. p, then the crossings on p->first and last->q
        ou[m], os_[m] = pu[slot, i], ps[slot, i]
        m += 1
        if i == p:
            break
        i = i + 1 if i + 1 < n else 0
    vp = sign * (pu[slot, p] + ps[slot, p] * d - c)
    if vp < 0:
        vf = sign * (pu[slot, first] + ps[slot, first] * d - c)
        t = vp / (vp - vf)
        ou[m] = pu[slot, p] + t * (pu[slot, first] - pu[slot, p])
        os_[m] = ps[slot, p] + t * (ps[slot, first] - ps[slot, p])
        m += 1
    vq = sign * (pu[slot, q] + ps[slot, q] * d - c)
    if vq < 0:
        vl = sign * (pu[slot, last] + ps[slot, last] * d - c)
        t = vl / (vl - vq)
        xu = pu[slot, last] + t * (pu[slot, q] - pu[slot, last])
        xs = ps[slot, last] + t * (ps[slot, q] - ps[slot, last])
        if ou[m - 1] != xu or os_[m - 1] != xs:
            ou[m], os_[m] = xu, xs
            m += 1
    if m > CAP:
        return -1
    for i in range(m):
        pu[slot, i], ps[slot, i] = ou[i], os_[i]
    other = hint[slot, 1 - side]  # the other extreme is kept: where it went
    hint[slot, 1 - side] = (other - q) % n if (other - first) % n >= k else m - 1
    hint[slot, side] = m - 1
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
           high: float, cap: int) -> tuple[int, int, Any, Any, Any]:  # pragma: no cover
    """The float search and its walk back: ``(status, count, frames, numerators,
    digits)`` — the vertex values as decimals ``numerator / 10**digits`` (digits -1:
    ``low``, -2: ``high``). ``merge_age < 0``: never merge. Its arrays are allocated
    once, ``cap`` times a guess (status :data:`GROW`: too small, call again with a larger
    ``cap``): arrays never reassigned in the loop need no reference counting there."""
    x0, xn = xs[0], xs[-1]
    nf = xn - x0 + 1
    at = np.full(nf, -1, _I)
    for j in range(len(xs)):
        at[xs[j] - x0] = j
    smax = hi - lo + 1
    K = np.empty(nf, _I)
    pstart = np.empty(nf + 1, _I)  # pieces of frame f: pstart[f] .. pstart[f+1]
    n_src = cap * (4 * nf + 256)  # sources (and windows: one each, merged ones none)
    n_piece = cap * (2 * nf + 64)
    n_slot = cap * 128  # sources alive at once (each holds a polygon slot)
    plo = np.empty(n_piece, _F)
    phi = np.empty(n_piece, _F)
    pcs = np.empty(n_piece + 1, _I)  # piece i: contributions pcs[i] .. pcs[i+1]
    c_head = np.empty(8 * n_piece, _I)
    c_cnt = np.empty(8 * n_piece, _I)
    np_, nc = 0, 0
    # windows (a, u1, u2), each a node of its source's linked list (the next window)
    win_a = np.empty(n_src, _I)
    win_u1 = np.empty(n_src, _F)
    win_u2 = np.empty(n_src, _F)
    node_next = np.empty(n_src, _I)
    nw = 0
    S = np.empty((n_src, 8), _I)  # one row per source: the columns below
    ns = 0
    poly_u = np.empty((n_slot, CAP), _F)
    poly_s = np.empty((n_slot, CAP), _F)
    poly_n = np.zeros(n_slot, _I)
    hint = np.zeros((n_slot, 2), _I)  # the vertices of least and greatest range (a guess)
    free = np.empty(n_slot, _I)  # free slots (a stack)
    nfree = 0
    nslots = 0
    live = np.empty(n_slot, _I)
    nlive = 0
    keep = np.empty(n_slot, _I)
    tu = np.empty(CAP + 2, _F)
    ts = np.empty(CAP + 2, _F)
    full_source = np.full(nf + 4, -1, _I)  # the newest full source of each tag
    # per-frame scratch (at most one entry per live source)
    g_w1 = np.empty(n_slot, _F)
    g_w2 = np.empty(n_slot, _F)
    g_src = np.empty(n_slot, _I)
    r_src = np.empty(n_slot, _I)
    r_w1 = np.empty(n_slot, _F)
    r_w2 = np.empty(n_slot, _F)
    c_src = np.empty(n_slot, _I)
    c_up = np.empty(n_slot, np.bool_)
    c_down = np.empty(n_slot, np.bool_)
    order = np.empty(n_slot, _I)
    tags = np.empty(n_slot, _I)  # merge scratch
    olds = np.empty(n_slot, _I)
    group = np.empty(n_slot, _I)
    done = np.empty(n_slot, np.bool_)
    hull_u = np.empty(n_slot * 16, _F)
    hull_s = np.empty(n_slot * 16, _F)
    new_a = np.empty(n_slot + 2, _I)
    new_u1 = np.empty(n_slot + 2, _F)
    new_u2 = np.empty(n_slot + 2, _F)
    new_tag = np.empty(n_slot + 2, _I)
    l0 = max(lo, ys[0] - e)
    h0 = min(hi, ys[0] + e)
    K[0] = 1
    pstart[0] = 0
    plo[0], phi[0] = l0, h0
    pcs[0] = 0
    pcs[1] = 0
    np_ = 1
    pstart[1] = 1
    new_a[0], new_u1[0], new_u2[0], new_tag[0] = x0, l0, h0, 2
    nnew = 1
    kprev = 1
    for b in range(x0 + 1, xn + 1):
        # create the sources queued at the previous frame (the Python search appends
        # them at the end of that frame, then merges: both happen here)
        if ns + nnew + 4 > n_src:  # also room for this frame's merged sources
            return GROW, 0, np.empty(0, _I), np.empty(0, _I), np.empty(0, _I)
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
                if nslots == n_slot:
                    return GROW, 0, np.empty(0, _I), np.empty(0, _I), np.empty(0, _I)
                slot = nslots
                nslots += 1
            S[ns, S_SLOT] = slot
            u1, u2 = new_u1[q], new_u2[q]
            if u1 < u2:
                poly_u[slot, 0], poly_s[slot, 0] = u1, -smax
                poly_u[slot, 1], poly_s[slot, 1] = u2, -smax
                poly_u[slot, 2], poly_s[slot, 2] = u2, smax
                poly_u[slot, 3], poly_s[slot, 3] = u1, smax
                poly_n[slot] = 4
            else:  # one value: a segment (no repeated vertex, on which a climb would stop)
                poly_u[slot, 0], poly_s[slot, 0] = u1, -smax
                poly_u[slot, 1], poly_s[slot, 1] = u1, smax
                poly_n[slot] = 2
            hint[slot, 0], hint[slot, 1] = 0, 1
            live[nlive] = ns
            nlive += 1
            nw += 1
            ns += 1
        nnew = 0
        # merge old sources (at the end of the previous frame in the Python search)
        if merge_age >= 0 and nlive > merge_sources:
            bm = b - 1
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
                    return GROW, 0, np.empty(0, _I), np.empty(0, _I), np.empty(0, _I)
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
                hint[slot, 0], hint[slot, 1] = 0, 0
                for r in range(1, ng):
                    free[nfree] = S[group[r], S_SLOT]
                    nfree += 1
                # link the members' window lists one after the other
                for r in range(ng - 1):
                    node_next[S[group[r], S_TAIL]] = S[group[r + 1], S_HEAD]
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
            for q in range(nk):
                live[q] = keep[q]
            nlive = nk
        f = b - x0
        j = at[f]
        if j < 0:
            lb, hb = lo, hi
        else:
            lb, hb = max(lo, ys[j] - e), min(hi, ys[j] + e)
        ng_, nr, ncut, nk = 0, 0, 0, 0
        for q in range(nlive):
            src = live[q]
            slot = S[src, S_SLOT]
            if not S[src, S_ALIVE] or S[src, S_TAG] < kprev:
                free[nfree] = slot
                nfree += 1
                continue
            d = b - S[src, S_A]
            n = poly_n[slot]
            lo_i = _extreme(poly_u, poly_s, slot, n, d, hint[slot, 0], -1.0)
            hi_i = _extreme(poly_u, poly_s, slot, n, d, hint[slot, 1], 1.0)
            hint[slot, 0], hint[slot, 1] = lo_i, hi_i
            w1 = poly_u[slot, lo_i] + poly_s[slot, lo_i] * d
            w2 = poly_u[slot, hi_i] + poly_s[slot, hi_i] * d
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
        for q in range(nk):
            live[q] = keep[q]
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
            if np_ + ng_ + 1 > n_piece or nc + ng_ > c_head.shape[0]:
                return GROW, 0, np.empty(0, _I), np.empty(0, _I), np.empty(0, _I)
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
            if np_ + 2 > n_piece:
                return GROW, 0, np.empty(0, _I), np.empty(0, _I), np.empty(0, _I)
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
                    n = _clip(poly_u, poly_s, hint, slot, n, d, phi[low_p] - slack,
                              False, tu, ts)
                if high_p >= 0 and n > 0:
                    n = _clip(poly_u, poly_s, hint, slot, n, d, plo[high_p] + slack,
                              True, tu, ts)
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
                    n = _clip(poly_u, poly_s, hint, slot, n, d, hb, True, tu, ts)
                if c_down[q] and n > 0:
                    n = _clip(poly_u, poly_s, hint, slot, n, d, lb, False, tu, ts)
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
        for p in range(p0, np_):
            new_a[nnew], new_u1[nnew], new_u2[nnew], new_tag[nnew] = b, plo[p], phi[p], kb + 1
            nnew += 1
        old = full_source[kb + 2]
        if old >= 0:
            S[old, S_ALIVE] = 0
        full_source[kb + 2] = ns + nnew  # the id it will get
        new_a[nnew], new_u1[nnew], new_u2[nnew], new_tag[nnew] = b, lb, hb, kb + 2
        nnew += 1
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
