"""Free-vertex optimal fit: the fewest control points on the frame grid, values free.

Problem: samples ``(x_j, y_j)`` at strictly increasing integer frames, a tolerance
``e >= 0`` and a value range ``[lo, hi]`` containing every sample. Find the fewest
vertices ``(f_0, v_0), ..., (f_m, v_m)`` with integer frames ``f_0 = x_0 < ... < f_m =
x_last`` (any frame of the grid, also one between two samples) and values ``v_i`` in
``[lo, hi]`` (any rational) whose linear interpolation is within ``e`` of every
sample. Unlike :func:`fesinc.interop.fit.fit_polyline`, a vertex need not sit on a
recorded value (nor on a recorded frame), so a noisy ramp takes one straight line
through its tube instead of a zigzag through its samples.

Method: a breadth-first search over frames whose states are *intervals of values*.
``T_k(f)`` is the set of values at frame ``f`` reachable as the last vertex of a
polyline of ``k`` vertices that stays within the tolerance of every sample before
``f``; ``K(f)`` the least ``k`` with ``T_k(f)`` not empty. Three facts keep it small:

- ``K`` never decreases along the frames and grows by at most one per frame, and
  ``T_{K(f)+1}(f)`` is already every admissible value at ``f`` (*full*): a segment
  from frame ``f-1`` to ``f`` passes no sample. So a frame needs only ``K(f)`` and the
  union of intervals ``P(f) = T_{K(f)}(f)``.
- A *source* ``(a, [u1, u2])`` (an interval of ``P(a)``, or the full set at ``a``)
  shines forward: the admissible segments from it form a convex polygon in
  ``(start value, slope)``, cut by two half-planes per sample passed; its *range* at
  frame ``b`` (the values a segment from it can end on) is one interval.
- A source whose range at a later frame ``a2`` lies inside a source of the same
  depth starting at ``a2`` can be dropped: every segment from it crosses ``a2``
  inside that source. (A long hold thus keeps one live source, not one per frame.)

The search runs in floats over the tube widened by a relative ``1e-9`` (a relaxation,
so it can only find *fewer* points than the exact optimum). Long holds keep hundreds of
sources of one depth alive (each cut at every sample: cost quadratic in the hold's
length), so the first float search merges the sources older than :data:`MERGE_AGE`
frames into the convex hull of their rays (a coarser relaxation; the merged source keeps
its windows for the walk back); should its path fail, the unmerged search runs. The
polyline is then rebuilt backwards, each value the shortest decimal near the middle of
its feasible interval, and **checked exactly** against the true tolerance in integers
(:func:`check`). A polyline that passes with the relaxation's count is optimal.
Should it fail (ties exactly at the tolerance, tolerance 0), the same search runs in
exact rationals instead, whose result always passes.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from fesinc.errors import ModelError

#: A float (the fast search) or a Fraction (the exact one): the code is the same.
Num = Any

#: Relative widening of the tube in the float search (keeps it a relaxation of the
#: exact problem despite rounding); relative to the value range.
RELAX = 1e-9
#: Slack allowed when a float source is found dominated (far below :data:`RELAX`).
DOMINATION_SLACK = 1e-14
#: The first float search merges the sources of one depth older than this many frames
#: into their convex hull (:meth:`_Search.merge_old`), once a frame has more than
#: :data:`MERGE_SOURCES`; should its path fail the exact check, the unmerged search runs.
MERGE_AGE = 40
MERGE_SOURCES = 20


@dataclass(frozen=True, slots=True)
class FreeFit:
    """A free-vertex fit: vertex frames, exact values, the largest error reached, and
    whether the exact (rational) search was needed."""

    frames: tuple[int, ...]
    values: tuple[Fraction, ...]
    max_error: Fraction
    exact_search: bool = False


class _Source:
    """An interval ``[u1, u2]`` of values at frame ``a`` shining forward (``tag``: the
    vertex count a segment from it reaches); ``poly`` the admissible (value, slope) pairs
    for the samples passed so far, a convex polygon as a vertex list."""

    __slots__ = ("a", "alive", "born", "members", "poly", "tag", "u1", "u2")

    def __init__(self, a: int, u1: Num, u2: Num, tag: int, smax: Num) -> None:
        self.a, self.u1, self.u2, self.tag = a, u1, u2, tag
        self.poly: list[tuple[Num, Num]] = [(u1, -smax), (u2, -smax), (u2, smax), (u1, smax)]
        self.alive = True
        self.born = a  # the frame of its newest window (a merged source: of its members)
        #: A merged source (:meth:`_Search.merge_old`): the windows ``(a, u1, u2)`` it holds.
        self.members: list[tuple[int, Num, Num]] | None = None

    def windows(self) -> list[tuple[int, Num, Num]]:
        """The windows ``(frame, u1, u2)`` its rays start from."""
        return self.members if self.members is not None else [(self.a, self.u1, self.u2)]


def _clip(poly: list[tuple[Num, Num]], d: int, c: Num, upper: bool) -> list[tuple[Num, Num]]:
    """``poly`` cut by ``u + s d <= c`` (``upper``) or ``u + s d >= c`` (``poly`` itself
    when no vertex is cut off). A vertex on the cut comes out once, not twice (the same
    point set, fewer vertices to cut next time)."""
    if not poly:
        return []
    vals = [u + s * d - c for u, s in poly] if upper else [c - u - s * d for u, s in poly]
    if max(vals) <= 0:
        return poly
    out: list[tuple[Num, Num]] = []
    add = out.append
    pu, ps = poly[-1]
    pv = vals[-1]
    for q, qv in zip(poly, vals, strict=True):
        qu, qs = q
        if (qv <= 0) != (pv <= 0):  # the edge crosses the cut
            t = pv / (pv - qv)
            x = (pu + t * (qu - pu), ps + t * (qs - ps))
            if not out or out[-1] != x:
                add(x)
        if qv <= 0 and (not out or out[-1] != q):
            add(q)
        pu, ps, pv = qu, qs, qv
    if len(out) > 1 and out[0] == out[-1]:
        out.pop()
    return out


def _range(poly: list[tuple[Num, Num]], dist: int) -> tuple[Num, Num]:
    vals = [u + s * dist for u, s in poly]
    return min(vals), max(vals)


Piece = tuple[Any, Any, list[Any]]  # lo, hi, contributing sources


class _Search:
    """The breadth-first search over frames (see the module docstring), generic in the
    number type: floats for speed, Fractions for the exact fallback."""

    def __init__(self, xs: Sequence[int], ys: Sequence[Num], e: Num, lo: Num, hi: Num,
                 slack: Num) -> None:
        self.xs, self.ys, self.e, self.lo, self.hi, self.slack = xs, ys, e, lo, hi, slack
        self.e_back = e  # the tolerance the backward walk keeps (the true one for floats)
        self.at = {x: j for j, x in enumerate(xs)}
        self.smax = hi - lo + 1
        self.K: dict[int, int] = {}
        #: Merge sources older than this many frames (:meth:`merge_old`); None: never.
        self.merge_age: int | None = None
        self.P: dict[int, list[Piece]] = {}

    def full(self, f: int) -> tuple[Num, Num]:
        """Every admissible value at frame ``f`` (the range, cut by ``f``'s sample)."""
        j = self.at.get(f)
        if j is None:
            return self.lo, self.hi
        return max(self.lo, self.ys[j] - self.e), min(self.hi, self.ys[j] + self.e)

    def run(self) -> int:
        """Sweep the frames; the fewest vertices reaching the last sample."""
        xs, ys, at, e, lo, hi, smax = self.xs, self.ys, self.at, self.e, self.lo, self.hi, \
            self.smax
        x0, xn = xs[0], xs[-1]
        l0, h0 = self.full(x0)
        self.K[x0] = 1
        first: _Source = _Source(x0, l0, h0, 2, smax)
        self.P[x0] = [(l0, h0, [])]
        sources: list[_Source] = [first]
        full_source: dict[int, _Source] = {}
        kprev = 1
        for b in range(x0 + 1, xn + 1):
            j = at.get(b)
            if j is None:
                lb, hb = lo, hi
            else:
                lb, hb = max(lo, ys[j] - e), min(hi, ys[j] + e)
            got: list[Piece] = []
            ranges: list[tuple[_Source, Num, Num]] = []
            keep: list[_Source] = []
            cut: list[tuple[_Source, bool, bool]] = []  # the sources the sample at b cuts
            for src in sources:
                if not src.alive or src.tag < kprev:
                    continue
                d = b - src.a
                vals = [u + sl * d for u, sl in src.poly]
                w1, w2 = min(vals), max(vals)
                up, down = w2 > hb, w1 < lb
                if down:
                    w1 = lb
                if up:
                    w2 = hb
                if w1 > w2:
                    if j is None:
                        keep.append(src)
                    continue  # else the sample at b leaves it no ray
                keep.append(src)
                if j is not None and (up or down):
                    cut.append((src, up, down))
                if src.tag == kprev:
                    got.append((w1, w2, [src]))
                else:
                    ranges.append((src, w1, w2))
            sources = keep
            if got:
                kb = kprev
                pieces = _merge(got) if len(got) > 1 else got
            else:
                kb = kprev + 1
                pieces = [(lb, hb, [])]  # reached from anywhere at b-1
                ranges = []  # tag kprev+1 sources are now the ones collected, nothing to drop
            self.K[b], self.P[b] = kb, pieces
            if kb == kprev:
                self._dominate(ranges, pieces, b, kb + 1)
            if cut:  # the sample at b cuts the sources whose rays pass it above or below
                gone = False
                for src, up, down in cut:
                    if not src.alive:
                        continue
                    d = b - src.a
                    poly = src.poly
                    if up:
                        poly = _clip(poly, d, hb, True)
                    if down:
                        poly = _clip(poly, d, lb, False)
                    src.poly = poly
                    gone = gone or not poly
                if gone:
                    sources = [src for src in sources if src.poly]
            for p in pieces:
                sources.append(_Source(b, p[0], p[1], kb + 1, smax))
            old = full_source.get(kb + 2)
            if old is not None:
                old.alive = False  # a later full source of the same depth sees all it sees
            fs: _Source = _Source(b, lb, hb, kb + 2, smax)
            full_source[kb + 2] = fs
            sources.append(fs)
            if self.merge_age is not None and len(sources) > MERGE_SOURCES:
                sources = self.merge_old(sources, b, self.merge_age)
            kprev = kb
        return self.K[xn]

    def merge_old(self, sources: list[_Source], b: int, age: int) -> list[_Source]:
        """``sources`` with those of one depth whose windows are all older than ``age``
        frames replaced by one source: the convex hull of their rays (a relaxation: it
        holds every ray they hold, and more), which remembers their windows for the walk
        back. Long holds keep hundreds of such sources alive, each cut at every sample."""
        old: dict[int, list[_Source]] = {}
        out: list[_Source] = []
        for src in sources:
            if not src.alive:
                continue
            if b - src.born > age:
                old.setdefault(src.tag, []).append(src)
            else:
                out.append(src)
        for tag, group in old.items():
            if len(group) == 1:
                out.extend(group)
                continue
            merged: _Source = _Source(b, group[0].u1, group[0].u2, tag, self.smax)
            merged.poly = _hull(sorted({(u + sl * (b - src.a), sl)
                                        for src in group for u, sl in src.poly}))
            merged.born = max(src.born for src in group)
            merged.members = [w for src in group for w in src.windows()]
            out.append(merged)
        return out

    def _dominate(self, ranges: list[tuple[_Source, Num, Num]], pieces: list[Piece], b: int,
                  tag: int) -> None:
        """Drop the rays of older sources of depth ``tag`` that cross ``b`` inside a new
        piece (the piece's own source sees all they see): a source wholly inside dies,
        one sticking out keeps only the rays beyond the pieces holding its ends."""
        slack = self.slack
        for src, w1, w2 in ranges:
            if src.tag != tag:
                continue
            low = high = None
            for p in pieces:
                if low is None and p[0] - slack <= w1 <= p[1] + slack:
                    low = p
                if high is None and p[0] - slack <= w2 <= p[1] + slack:
                    high = p
            if low is not None and low is high:
                src.alive = False
                continue
            d = b - src.a
            if low is not None:
                src.poly = _clip(src.poly, d, low[1] - slack, False)
            if high is not None:
                src.poly = _clip(src.poly, d, high[0] + slack, True)
            if not src.poly:
                src.alive = False

    def start_values(self, window: tuple[int, Num, Num], b: int, w: Num) -> tuple[Num, Num]:
        """The values ``u`` in ``window`` (``(a, u1, u2)``: ``[u1, u2]`` at frame ``a``)
        whose segment to ``(b, w)`` passes every sample between (an interval; empty when
        lo > hi)."""
        a, ulo, uhi = window
        dist = b - a
        for j in range(_next(self.xs, a), len(self.xs)):
            x = self.xs[j]
            if x >= b:
                break
            # value at x: u (b - x)/dist + w (x - src.a)/dist, within [y - e, y + e]
            cu = b - x
            base = w * (x - a)
            lo_u = ((self.ys[j] - self.e_back) * dist - base) / cu
            hi_u = ((self.ys[j] + self.e_back) * dist - base) / cu
            ulo, uhi = max(ulo, lo_u), min(uhi, hi_u)
        return ulo, uhi


def _next(xs: Sequence[int], a: int) -> int:
    """Index of the first sample after frame ``a``."""
    import bisect

    return bisect.bisect_right(xs, a)


def _merge(got: list[Piece]) -> list[Piece]:
    got.sort(key=lambda p: p[0])
    out: list[Piece] = [got[0]]
    for w1, w2, srcs in got[1:]:
        lo, hi, have = out[-1]
        if w1 <= hi:
            out[-1] = (lo, max(hi, w2), have + srcs)
        else:
            out.append((w1, w2, srcs))
    return out


def _decimal_between(lo: Num, hi: Num) -> Fraction:
    """The shortest decimal in ``[lo, hi]`` (exact for Fractions)."""
    if not lo <= hi:
        raise ArithmeticError("empty interval")
    for digits in range(0, 18):
        q = 10 ** digits
        n = math.ceil(lo * q)
        if n <= hi * q:
            return Fraction(n, q)
    return Fraction(lo + (hi - lo) / 2)


def _near_middle(a: Num, b: Num) -> Fraction:
    """A short decimal in the middle half of ``[a, b]``: slack on both sides."""
    quarter = (b - a) / 4
    return _decimal_between(a + quarter, b - quarter)


def _rebuild(search: _Search, xn: int, choose: Callable[[Num, Num], Fraction],
             as_num: Callable[[Fraction], Num]) -> tuple[list[int], list[Fraction]]:
    """Walk back from the last frame: each vertex value chosen inside its feasible
    interval by ``choose``, the previous vertex found among the sources of its piece.

    The state is ``(frame f, value, k)`` with ``k`` the vertices of the path so far,
    ``K(f) <= k <= K(f) + 1``: ``k = K(f) + 1`` (the value is anywhere in the full set)
    and a piece reached with no source (the depth grew at ``f``) both continue from
    anywhere in ``T_{k-1}(f - 1)``."""
    frames: list[int] = []
    values: list[Fraction] = []
    f = xn
    k = search.K[f]
    w = choose(*_widest(search.P[f]))
    while True:
        frames.append(f)
        values.append(w)
        if f == search.xs[0]:
            break
        wn = as_num(w)
        piece = (next((p for p in search.P[f] if p[0] <= wn <= p[1]), None)
                 if k == search.K[f] else None)
        if piece is None or not piece[2]:
            f, k = f - 1, k - 1
            w = choose(*(_widest(search.P[f]) if k == search.K[f] else search.full(f)))
            continue
        best: tuple[Any, Any, int] | None = None
        for src in piece[2]:
            for window in src.windows():
                u1, u2 = search.start_values(window, f, wn)
                if u1 <= u2 and (best is None or u2 - u1 > best[1] - best[0]):
                    best = (u1, u2, window[0])
        if best is None:
            raise ArithmeticError("no source reaches the chosen value")
        w, f, k = choose(best[0], best[1]), best[2], k - 1
    frames.reverse()
    values.reverse()
    return frames, values


def _hull(pts: list[tuple[Num, Num]]) -> list[tuple[Num, Num]]:
    """The convex hull of sorted, distinct points, counter-clockwise (Andrew's monotone
    chain)."""
    if len(pts) <= 2:
        return pts

    def chain(points: list[tuple[Num, Num]]) -> list[tuple[Num, Num]]:
        out: list[tuple[Num, Num]] = []
        for pu, ps in points:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (ps - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (pu - out[-2][0])) <= 0:
                out.pop()
            out.append((pu, ps))
        return out

    return chain(pts)[:-1] + chain(pts[::-1])[:-1]


def _widest(pieces: list[Piece]) -> tuple[Any, Any]:
    lo, hi, _ = max(pieces, key=lambda p: p[1] - p[0])
    return lo, hi


def check(xs: Sequence[int], ys: Sequence[Fraction], frames: Sequence[int],
          values: Sequence[Fraction]) -> Fraction:
    """The largest ``|polyline - sample|`` over all samples, exactly (integers over a
    common denominator); the polyline must span the samples."""
    if not frames or frames[0] != xs[0] or frames[-1] != xs[-1]:
        raise ModelError("the polyline must start and end on the first and last sample",
                         where="fit")
    den = 1
    for v in (*ys, *values):
        den = math.lcm(den, v.denominator)
    Y = [y.numerator * (den // y.denominator) for y in ys]
    V = [v.numerator * (den // v.denominator) for v in values]
    worst_n, worst_d = 0, 1
    seg = 0
    for j, x in enumerate(xs):
        while frames[seg + 1] < x if seg + 1 < len(frames) else False:
            seg += 1
        if seg + 1 == len(frames):
            a = b = frames[seg]
        else:
            a, b = frames[seg], frames[seg + 1]
        if a == b or x == a:
            num, dd = abs(V[seg] - Y[j]), 1
        elif x == b:
            num, dd = abs(V[seg + 1] - Y[j]), 1
        else:
            dd = b - a
            num = abs(V[seg] * (b - x) + V[seg + 1] * (x - a) - Y[j] * dd)
        if num * worst_d > worst_n * dd:
            worst_n, worst_d = num, dd
    return Fraction(worst_n, worst_d * den)


def fit_free(xs: Sequence[int], ys: Sequence[Fraction], tolerance: Fraction,
             lo: Fraction | None = None, hi: Fraction | None = None, *,
             use_kernel: bool | None = None) -> FreeFit:
    """The fewest vertices on the frame grid, values in ``[lo, hi]`` (default: the
    samples' span), whose polyline is within ``tolerance`` of every sample.

    Parameters
    ----------
    xs, ys
        The samples: strictly increasing frames, exact values.
    tolerance
        The largest distance allowed from any sample.
    lo, hi
        The range the vertex values must stay in.
    use_kernel
        The float search compiled with numba (:func:`kernel`): ``None`` when numba is
        installed, ``False`` never (the Python search), ``True`` always.

    Returns
    -------
    FreeFit
        The vertices, checked exactly.
    """
    from fesinc.interop.fit import check_samples

    if check_samples(xs, ys, tolerance) == 0:
        return FreeFit((), (), Fraction(0))
    low, high = _value_range(min(ys), max(ys), lo, hi)
    if len(xs) == 1:
        return FreeFit((xs[0],), (ys[0],), Fraction(0))
    tol = Fraction(tolerance)
    search = _compiled(use_kernel)
    if search is not None:
        den = math.lcm(*(y.denominator for y in ys))
        nums = [y.numerator * (den // y.denominator) for y in ys]
        if max(map(abs, nums)) < 2**62:
            import numpy as np

            fast = _fit_compiled(search, np.asarray(xs, dtype=np.int64),
                                 np.asarray(nums, dtype=np.int64), den, tol, low, high)
            if fast is not None:
                return fast
    return _fit_python(xs, ys, tol, low, high)


def fit_free_scaled(frames: Any, nums: Any, den: int, tolerance: Fraction,
                    lo: Fraction | None = None, hi: Fraction | None = None, *,
                    use_kernel: bool | None = None) -> FreeFit:
    """:func:`fit_free` for samples held as numpy integers, values ``nums / den`` (what a
    fast reader makes: no Python object per sample on the compiled path).

    Parameters
    ----------
    frames, nums
        int64 arrays: strictly increasing frames, value numerators.
    den
        The values' common denominator (positive).
    tolerance, lo, hi, use_kernel
        As for :func:`fit_free`.

    Returns
    -------
    FreeFit
        The vertices, checked exactly.
    """
    import numpy as np

    x = np.asarray(frames, dtype=np.int64)
    yn = np.asarray(nums, dtype=np.int64)
    if len(x) != len(yn):
        raise ModelError(f"{len(x)} sample times but {len(yn)} values", where="fit")
    if tolerance < 0:
        raise ModelError(f"tolerance must be >= 0, got {tolerance}", where="tolerance")
    bad = np.flatnonzero(np.diff(x) <= 0)
    if len(bad):
        k = int(bad[0])
        raise ModelError(f"sample times must increase strictly ({x[k]} then {x[k + 1]})",
                         where="fit")
    if len(x) == 0:
        return FreeFit((), (), Fraction(0))
    low, high = _value_range(Fraction(int(yn.min()), den), Fraction(int(yn.max()), den),
                             lo, hi)
    if len(x) == 1:
        return FreeFit((int(x[0]),), (Fraction(int(yn[0]), den),), Fraction(0))
    tol = Fraction(tolerance)
    search = _compiled(use_kernel)
    if search is not None:
        fast = _fit_compiled(search, x, yn, den, tol, low, high)
        if fast is not None:
            return fast
    return _fit_python(x.tolist(), [Fraction(v, den) for v in yn.tolist()], tol, low, high)


def _value_range(ymin: Fraction, ymax: Fraction, lo: Fraction | None,
                 hi: Fraction | None) -> tuple[Fraction, Fraction]:
    low = ymin if lo is None else Fraction(lo)
    high = ymax if hi is None else Fraction(hi)
    if low > ymin or high < ymax:
        raise ModelError("the value range must contain every sample", where="fit")
    return low, high


def _fit_python(xs: Sequence[int], ys: Sequence[Fraction], tol: Fraction, low: Fraction,
                high: Fraction) -> FreeFit:
    """The Python float search (merged, then unmerged), then the exact fallbacks."""
    scale = float(high - low) or 1.0
    fys = [float(y) for y in ys]
    fe = float(tol) + RELAX * scale

    def pick(a: float, b: float) -> Fraction:
        return min(max(_near_middle(a, b), low), high)

    for merge_age in (MERGE_AGE, None):  # merged old sources first: a coarser relaxation
        fsearch: _Search = _Search(xs, fys, fe, float(low) - RELAX * scale,
                                   float(high) + RELAX * scale, DOMINATION_SLACK * scale)
        fsearch.merge_age = merge_age
        count = fsearch.run()
        fsearch.e_back = float(tol)
        try:
            frames, values = _rebuild(fsearch, xs[-1], pick, float)
        except ArithmeticError:  # the float walk met a tie (or a merged ray no window has)
            frames = []
        if len(frames) == count:
            err = check(xs, ys, frames, values)
            if err <= tol and all(low <= v <= high for v in values):
                return FreeFit(tuple(frames), tuple(values), err)
    # the finest float search failed: solve on its frames exactly, else search exactly
    on = _on_frames(xs, ys, tol, low, high, _path_frames(fsearch, xs[-1]))
    if on is not None and len(on.frames) == count:
        return on
    return _exact(xs, ys, tol, low, high)


def kernel() -> Callable[..., Any] | None:
    """The float search compiled with numba, or ``None`` without numba (the Python
    search runs instead).

    Returns
    -------
    Callable or None
        :func:`fesinc.interop.freefit_kernel.search`.
    """
    try:
        from fesinc.interop.freefit_kernel import search
    except ImportError:
        return None
    return search


def _compiled(use_kernel: bool | None) -> Callable[..., Any] | None:
    search = kernel() if use_kernel is not False else None
    if use_kernel and search is None:
        raise ModelError("the compiled search needs numba (pip install 'fesinc[fast]')",
                         where="fit")
    return search


def _fit_compiled(search: Callable[..., Any], x: Any, yn: Any, den: int, tol: Fraction,
                  low: Fraction, high: Fraction) -> FreeFit | None:
    """The compiled float search's polyline (merged old sources first, then unmerged),
    checked exactly; ``None`` when neither passes (the Python searches take over)."""
    import numpy as np

    from fesinc.interop.freefit_kernel import GROW, OK, OVERFLOW

    scale = float(high - low) or 1.0
    y = yn.astype(np.float64) / den
    for merge_age in (MERGE_AGE, -1):
        status, cap = GROW, 1
        while status == GROW:  # its arrays were too small: larger ones
            status, count, frames, nums, digits = search(
                x, y, float(tol) + RELAX * scale, float(low) - RELAX * scale,
                float(high) + RELAX * scale, DOMINATION_SLACK * scale, merge_age,
                MERGE_SOURCES, float(tol), float(low), float(high), cap)
            cap *= 4
        if status == OVERFLOW:
            return None
        if status != OK or len(frames) != count:
            continue
        values = [low if d == -1 else high if d == -2 else Fraction(n, 10 ** d)
                  for n, d in zip(nums.tolist(), digits.tolist(), strict=True)]
        err = check_scaled(x, yn, den, frames, values, low, high)
        if err is not None and err <= tol:
            return FreeFit(tuple(frames.tolist()), tuple(values), err)
    return None


def check_scaled(x: Any, yn: Any, den: int, frames: Any, values: Sequence[Fraction],
                 low: Fraction, high: Fraction) -> Fraction | None:
    """:func:`check` for samples ``(x, yn / den)`` held as int64 arrays, in numpy int64
    where the magnitudes provably fit (else in Python integers); ``None`` when a value
    leaves ``[low, high]``.

    Parameters
    ----------
    x, yn, den
        The samples (strictly increasing frames, numerators, common denominator).
    frames, values
        The polyline's vertices; it must start and end on the first and last sample.
    low, high
        The range the values must stay in.

    Returns
    -------
    Fraction or None
        The largest ``|polyline - sample|``, exactly.
    """
    import numpy as np

    dd = math.lcm(den, *(v.denominator for v in values))
    vn = [v.numerator * (dd // v.denominator) for v in values]
    lo_n, hi_n = math.ceil(low * dd), math.floor(high * dd)
    if not all(lo_n <= v <= hi_n for v in vn):
        return None
    fr = np.asarray(frames, dtype=np.int64)
    span = int(x[-1] - x[0]) + 1
    big = max(max(map(abs, vn)), int(np.abs(yn).max()) * (dd // den))
    if len(fr) < 2 or 3 * big * span >= 2**62:  # beyond int64: in Python integers
        return check(x.tolist(), [Fraction(v, den) for v in yn.tolist()], fr.tolist(),
                     values)
    if fr[0] != x[0] or fr[-1] != x[-1]:
        raise ModelError("the polyline must start and end on the first and last sample",
                         where="fit")
    v = np.asarray(vn, dtype=np.int64)
    y = yn * (dd // den)
    seg = np.minimum(np.searchsorted(fr, x, side="right") - 1, len(fr) - 2)
    a, b = fr[seg], fr[seg + 1]
    num = np.abs(v[seg] * (b - x) + v[seg + 1] * (x - a) - y * (b - a))
    ratio = num / (b - a)
    top = float(ratio.max())
    if top == 0:
        return Fraction(0)
    near = np.flatnonzero(ratio >= top * (1 - 1e-9))  # the exact maximum is among these
    return max(Fraction(int(num[k]), int(b[k] - a[k]) * dd) for k in near)


def _path_frames(search: _Search, xn: int) -> list[int]:
    """The frames of a shortest path of the float search (its values discarded)."""
    search.e_back = search.e
    frames, _ = _rebuild(search, xn, lambda a, b: Fraction(a + (b - a) / 2), float)
    return frames


def _on_frames(xs: Sequence[int], ys: Sequence[Fraction], tol: Fraction, low: Fraction,
               high: Fraction, frames: Sequence[int]) -> FreeFit | None:
    """Exact values for vertices on ``frames`` (the middle of each feasible interval,
    walking back), or ``None`` when no polyline on those frames fits."""
    search: _Search = _Search(xs, list(ys), tol, low, high, Fraction(0))
    spans: list[_Source] = []
    u1, u2 = search.full(frames[0])
    for a, b in itertools.pairwise(frames):
        src: _Source = _Source(a, u1, u2, 0, search.smax)
        for j in range(_next(xs, a), len(xs)):
            if xs[j] >= b:
                break
            d = xs[j] - a
            src.poly = _clip(_clip(src.poly, d, ys[j] + tol, True), d, ys[j] - tol, False)
        if not src.poly:
            return None
        lb, hb = search.full(b)
        w1, w2 = _range(src.poly, b - a)
        u1, u2 = max(w1, lb), min(w2, hb)
        if u1 > u2:
            return None
        spans.append(src)
    w = _near_middle(u1, u2)
    values = [w]
    for src, b in zip(reversed(spans), reversed(frames[1:]), strict=True):
        a1, a2 = search.start_values((src.a, src.u1, src.u2), b, w)
        w = _near_middle(a1, a2)
        values.append(w)
    values.reverse()
    err = check(xs, ys, frames, values)
    return FreeFit(tuple(frames), tuple(values), err) if err <= tol else None


def _exact(xs: Sequence[int], ys: Sequence[Fraction], tol: Fraction, low: Fraction,
           high: Fraction) -> FreeFit:
    search: _Search = _Search(xs, list(ys), tol, low, high, Fraction(0))
    search.run()

    frames, values = _rebuild(search, xs[-1], _near_middle, Fraction)
    err = check(xs, ys, frames, values)
    if err > tol:  # pragma: no cover - the exact search is exact
        raise ArithmeticError(f"exact free-vertex fit off by {err - tol}")
    return FreeFit(tuple(frames), tuple(values), err, exact_search=True)
