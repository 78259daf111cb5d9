"""The ``lp`` backend: exact projections and irreducible conflicts with HiGHS (``highspy``).

Needs
    ``highspy`` (HiGHS 1.7 or later; tested with 1.16).
Domain kind
    ``exact``: each end is the projection's end within ``1e-9`` (in the variable's
    own units), snapped to the simplest rational within that tolerance, so exact
    decimal ends (``0.8``) come back exactly. Bound/difference systems (temporal
    networks) are answered exactly by shortest paths, and ``certify=True`` proves
    every end exactly (:mod:`fesinc.backends._certify`). Witnesses are exact: a
    solution is only returned after the exact checker accepts it with zero tolerance.
Limits
    Any linear system (every row shape). Infinite ends come back as ``None``.
    Near-infeasibility below HiGHS's feasibility tolerance (1e-10) is not seen.

How the domains are computed (not two LPs per variable, DESIGN.md section 3):

1. bound propagation gives outer bounds (exact on difference rows);
2. variables whose outer bounds meet are fixed and cut the constraint graph;
   the rest splits into independent components, and a component of one
   variable needs no LP at all;
3. all components go into one block-diagonal HiGHS model, built in one call
   from numpy arrays; witness LPs with summed objectives settle every bound that
   some feasible point attains at its outer bound;
4. a bound that a witness attains and that the rows of the variable's
   neighbourhood (one hop in the constraint graph) already imply is exact:
   these local relaxations are copies in one more block-diagonal LP, one run;
5. each remaining bound gets its own objective, but one per component is solved
   in the same LP (the objective is separable across components), warm-started
   with the primal simplex (about 1.5 pivots after an objective change); every
   solution also settles the bounds it attains. The model shrinks to the
   components still open as they finish.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from fesinc.backends import _highs
from fesinc.backends._highs import INF, Bools, Floats, Ints, Lowered
from fesinc.backends._lowering import tighten_by_rows
from fesinc.backends.base import (
    NO_FIXED,
    Availability,
    Capabilities,
    DomainKind,
    Domains,
    Result,
    Status,
    certify,
    deletion_filter,
    rationalize,
    requires,
)
from fesinc.backends.registry import register
from fesinc.errors import BackendFailedError
from fesinc.linalg import solve
from fesinc.model.linear import LinearSystem, evaluate
from fesinc.model.numbers import simplest_near

TOLERANCE = Fraction(1, 10**9)
_CLOSE = 1e-10  # a witness this close to an outer bound attains it
_FIXED = 1e-12  # outer bounds this close fix the variable
_SHRINK = 0.75  # the loaded LP shrinks to the open components when they fit in this share


@register("lp", default_rank=0)
class LpBackend:
    """Exact (float-tolerance) domains and irreducible conflicts on HiGHS.

    Parameters
    ----------
    witness_rounds:
        Summed-objective witness LPs per direction before the per-bound rounds.
    local_hops:
        Neighbourhood radius of the local relaxations (0: none).
    propagation_rounds:
        Bound-propagation sweeps for the outer bounds (a guard, not a stopping rule).
    """

    name: ClassVar[str] = "lp"
    capabilities: ClassVar[Capabilities] = Capabilities(
        domain_kind=DomainKind.EXACT, explains=True, irreducible=True, tolerance=TOLERANCE,
        certifies=True)

    def __init__(self, *, witness_rounds: int = 2, local_hops: int = 1,
                 propagation_rounds: int = 40) -> None:
        self.witness_rounds = witness_rounds
        self.local_hops = local_hops
        self.propagation_rounds = propagation_rounds

    @staticmethod
    def available() -> Availability:
        """Available when HiGHS (``highspy``, a core dependency) is installed."""
        return requires("highspy")

    # --- feasibility -------------------------------------------------------------------------

    def feasible(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED) -> Result:
        """A witness that checks exactly, or an irreducible conflict."""
        x = _highs.feasible_point(system, fixed)
        if x is None:
            return Result(Status.INFEASIBLE, self.name, conflict=conflict(system, fixed))
        witness = exact_witness(system, fixed, x, backend=self.name)
        return Result(Status.FEASIBLE, self.name, witness=witness)

    # --- domains -----------------------------------------------------------------------------

    def domains(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED, *,
                certify: bool = False) -> Domains:
        """The projection of the feasible set onto every variable.

        Bound/difference systems (temporal networks) are answered exactly by
        shortest paths; others by the LPs below, with their float ends snapped.
        With ``certify``, every finite end is computed and proven exactly
        (:mod:`fesinc.backends._certify`) and the certificates come along. A
        status from HiGHS that contradicts what is already proven is never
        believed: the LP is re-solved cold, and then the certified path answers.
        """
        from fesinc.backends._certify import exact_domains

        kind = self.capabilities.kind_for(system)
        full = system.with_fixed(fixed) if fixed else system
        if certify or full.is_difference_only:
            return exact_domains(full, backend=self.name, certify=certify, kind=kind,
                                 conflict=lambda: conflict(system, fixed))
        low = _highs.lower(system, fixed)
        try:
            lo_hi = None if low.crossed else projections(low, self.propagation_rounds,
                                                         self.witness_rounds, self.local_hops)
        except _Distrusted:  # HiGHS contradicted itself twice: prove the answer instead
            return exact_domains(full, backend=self.name, certify=False, kind=kind,
                                 conflict=lambda: conflict(system, fixed))
        if lo_hi is None:
            return Domains(Status.INFEASIBLE, self.name, kind, tolerance=TOLERANCE,
                           conflict=conflict(system, fixed))
        lo, hi = lo_hi
        bounds: dict[str, tuple[Fraction | None, Fraction | None]] = {}
        snapped: dict[float, Fraction | None] = {-INF: None, INF: None}  # ends repeat a lot
        for name, a, b in zip(system.variables, lo.tolist(), hi.tolist(), strict=True):
            fa = snapped.get(a) if a in snapped else snapped.setdefault(a, _snap(a))
            fb = snapped.get(b) if b in snapped else snapped.setdefault(b, _snap(b))
            if fa is not None and fb is not None and fa > fb:  # a point domain seen twice
                fa = fb = min(fa, fb)
            bounds[name] = (fa, fb)
        for name, value in fixed.items():  # a fixed variable's domain is its value, exactly
            bounds[name] = (value, value)
        return Domains(Status.FEASIBLE, self.name, kind, bounds, tolerance=TOLERANCE)


class _Distrusted(Exception):
    """HiGHS gave a status that contradicts what is proven, even when solved afresh."""


def _snap(x: float) -> Fraction:
    return simplest_near(x, TOLERANCE)


# --- exact projections ---------------------------------------------------------------------------

def projections(low: Lowered, propagation_rounds: int = 40, witness_rounds: int = 2,
                local_hops: int = 1) -> tuple[Floats, Floats] | None:
    """Float lower and upper projections of every column, or ``None`` when infeasible."""
    olo, ohi = _highs.propagate(low, propagation_rounds)
    if np.any(olo > ohi + _highs.FEASIBILITY_TOLERANCE):
        return None
    olo = np.minimum(olo, ohi)
    scale = np.maximum(1.0, np.abs(np.where(np.isfinite(olo), olo, 0.0)))
    fixed = (ohi - olo) <= _FIXED * scale
    value = np.zeros(low.n)
    value[fixed] = (olo[fixed] + ohi[fixed]) / 2  # (inf + -inf elsewhere: not asked)
    rep, off = _aliases(low, fixed)
    aliased = rep != np.arange(low.n)
    if aliased.any():  # a representative's outer bounds: the intersection over its class
        np.maximum.at(olo, rep[aliased], olo[aliased] - off[aliased])
        np.minimum.at(ohi, rep[aliased], ohi[aliased] - off[aliased])
        if np.any(olo > ohi + _highs.FEASIBILITY_TOLERANCE):
            return None
    # rows on representatives with fixed columns substituted: what the LPs see
    sub = _substitute(low, rep, off, fixed, value)
    if sub is None:
        return None
    ptr, idx, coef, rlo, rhi = sub
    lo_res, hi_res = olo.copy(), ohi.copy()
    labels = _highs.components(low.n, ptr, idx)
    free = ~fixed & ~aliased
    size = np.bincount(labels[free], minlength=low.n)
    big = np.flatnonzero(free & (size[labels] >= 2))
    # a column alone in its component: its rows (after substitution) are bounds of it alone,
    # which propagation over the original rows need not have seen (an alias makes a
    # two-column ratio row a bound): their intersection is its exact domain
    if not _singles(ptr, idx, coef, rlo, rhi, lo_res, hi_res):
        return None
    if len(big):
        model = _Model(ptr, idx, coef, rlo, rhi, olo, ohi)
        if not _solve_blocks(model, big, labels[big], lo_res, hi_res, witness_rounds,
                             local_hops):
            return None
    lo_res[aliased] = lo_res[rep[aliased]] + off[aliased]
    hi_res[aliased] = hi_res[rep[aliased]] + off[aliased]
    return lo_res, hi_res


def _singles(ptr: Ints, idx: Ints, coef: Floats, rlo: Floats, rhi: Floats, lo: Floats,
             hi: Floats) -> bool:
    """Tighten ``lo``/``hi`` by every one-entry row; False when a column's bounds cross."""
    tighten_by_rows(ptr, idx, coef, rlo, rhi, lo, hi)
    tol = _highs.FEASIBILITY_TOLERANCE * np.maximum(1.0, np.abs(np.where(np.isfinite(lo), lo,
                                                                         0.0)))
    if np.any(lo > hi + tol):
        return False
    np.minimum(lo, hi, out=lo)
    return True


def _aliases(low: Lowered, fixed: Bools) -> tuple[Ints, Floats]:
    """Representatives of columns tied by ``x_p - x_q = c`` rows: ``x = x[rep] + off``.

    Sync constraints make groups of equal times; one LP column per group makes
    fewer, smaller LPs. Rows closing a cycle stay in the model (they are checked
    by the LP, never assumed).
    """
    n = low.n
    rep = np.arange(n, dtype=np.int64)
    off = np.zeros(n)
    lengths = np.diff(low.indptr)
    at = low.indptr[:-1]
    two = np.flatnonzero((lengths == 2) & (low.row_lo == low.row_hi))
    if len(two) == 0:
        return rep, off
    p, q = low.indices[at[two]], low.indices[at[two] + 1]
    a, b = low.data[at[two]], low.data[at[two] + 1]
    ok = (a == -b) & ~fixed[p] & ~fixed[q]
    parent = list(range(n))
    delta = [0.0] * n  # x[j] = x[parent[j]] + delta[j]

    def find(j: int) -> tuple[int, float]:
        path = []
        while parent[j] != j:
            path.append(j)
            j = parent[j]
        acc = 0.0
        for k in reversed(path):  # compress, accumulating offsets towards the root
            acc += delta[k]
            delta[k] = acc
            parent[k] = j
        return j, (delta[path[0]] if path else 0.0)

    rows_c = low.row_lo[two] / a  # x_p - x_q = c
    for pi, qi, c in zip(p[ok].tolist(), q[ok].tolist(), rows_c[ok].tolist(), strict=True):
        rp, op = find(pi)
        rq, oq = find(qi)
        if rp == rq:
            continue
        parent[rp] = rq
        delta[rp] = oq + c - op
    for j in range(n):
        r, o = find(j)
        rep[j] = r
        off[j] = o
    return rep, off


def _substitute(low: Lowered, rep: Ints, off: Floats, fixed: Bools, value: Floats,
                ) -> tuple[Ints, Ints, Floats, Floats, Floats] | None:
    """Rows over free representatives: aliases renamed, fixed columns moved to the bounds.

    Rows left with no term are checked here (``None``: one is violated).
    """
    rid = _highs.row_ids(low.indptr)
    j = low.indices
    a = low.data
    gone = fixed[j]
    nrow = len(low.row_lo)
    shift = np.bincount(rid, weights=np.where(gone, a * value[j], a * off[j]), minlength=nrow)
    keep = ~gone
    rid, cols, a = rid[keep], rep[j[keep]], a[keep]
    # merge repeated columns of a row (an alias and its representative)
    key = rid * low.n + cols
    order = np.argsort(key, kind="stable")
    key, rid, cols, a = key[order], rid[order], cols[order], a[order]
    first = np.ones(len(key), dtype=bool)
    first[1:] = key[1:] != key[:-1]
    starts = np.flatnonzero(first)
    if len(starts):
        a = np.add.reduceat(a, starts)
        rid, cols = rid[starts], cols[starts]
    nz = np.abs(a) > 1e-13
    rid, cols, a = rid[nz], cols[nz], a[nz]
    rlo, rhi = low.row_lo - shift, low.row_hi - shift
    counts = np.bincount(rid, minlength=nrow)
    empty = counts == 0
    tol = 1e-9 * np.maximum(1.0, np.abs(shift))
    if np.any(empty & ((rlo > tol) | (rhi < -tol))):
        return None
    live = ~empty
    ptr = np.zeros(int(live.sum()) + 1, dtype=np.int64)
    np.cumsum(counts[live], out=ptr[1:])
    return ptr, cols, a, rlo[live], rhi[live]


class _Model:
    """Rows over representative columns; builds one HiGHS model for any set of columns.

    Components are closed under rows, so restricting to whole components keeps
    every row of theirs intact.
    """

    def __init__(self, ptr: Ints, idx: Ints, coef: Floats, rlo: Floats, rhi: Floats,
                 olo: Floats, ohi: Floats) -> None:
        self.ptr, self.idx, self.coef, self.rlo, self.rhi = ptr, idx, coef, rlo, rhi
        self.rid = _highs.row_ids(ptr)
        self.olo, self.ohi = olo, ohi

    @cached_property
    def incidence(self) -> Incidence:
        """The rows for the local relaxations (built when one is asked for)."""
        return Incidence(self.ptr, self.idx, len(self.olo))

    def highs(self, cols: Ints) -> tuple[Any, Ints]:
        """A HiGHS instance holding ``cols`` (whole components) and their rows, and which
        rows those are."""
        local = np.full(len(self.olo), -1, dtype=np.int64)
        local[cols] = np.arange(len(cols), dtype=np.int64)
        inside = local[self.idx] >= 0
        rows = np.unique(self.rid[inside])
        ip, ix, d = _highs.take_rows(self.ptr, self.idx, self.coef, rows)
        h = _highs.new_highs()
        _highs.pass_model(h, self.olo[cols], self.ohi[cols], ip, local[ix], d, self.rlo[rows],
                          self.rhi[rows])
        return h, rows

    def relaxed_bounds(self, seeds: Ints, sign: float, hops: int) -> Floats:
        """Min (``sign=1``) or max of each seed column over its ``hops``-neighbourhood's rows.

        Only the rows whose columns all lie in the neighbourhood are kept, and the
        other columns stay within their outer bounds: a relaxation, so each result
        is a valid bound. All neighbourhoods are copies in one block-diagonal LP
        (the objective is separable), solved in one run (:class:`Incidence`).
        """
        k = len(seeds)
        owner, col = self.incidence.grow(seeds, hops)
        blocks = self.incidence.blocks(owner, col)
        cost = np.zeros(len(col))
        seed_at = blocks.column_of(np.arange(k, dtype=np.int64), seeds)
        cost[seed_at] = sign
        h = _highs.new_highs()
        _highs.pass_model(h, self.olo[col], self.ohi[col], blocks.ptr, blocks.index,
                          self.coef[blocks.entry], self.rlo[blocks.rows],
                          self.rhi[blocks.rows], cost)
        if _highs.run(h) != "optimal":  # never weaker than "no information"
            return np.full(k, -sign * INF)
        out: Floats = _highs.values(h)[seed_at]
        return out


@dataclass(frozen=True)
class Blocks:
    """Neighbourhoods' rows as one block-diagonal CSR matrix (see :meth:`Incidence.blocks`)."""

    ptr: Ints  #: the blocks' row pointers
    index: Ints  #: each entry's column in the blocks (a position in the sorted pairs)
    entry: Ints  #: each entry's position in the source matrix (for its coefficient)
    owner: Ints  #: each block row's neighbourhood
    rows: Ints  #: each block row's row in the source matrix
    hood: Ints  #: the sorted pairs as ``owner * n + column``
    n: int

    def column_of(self, owner: Ints, column: Ints) -> Ints:
        """Where ``column`` of neighbourhood ``owner`` sits among the blocks' columns."""
        found: Ints = np.searchsorted(self.hood, owner * self.n + column)
        return found


class Incidence:
    """A CSR matrix (rows over ``n`` columns) with the rows of each column: the
    neighbourhoods of local relaxations grow on it and are cut out of it, for all
    seeds at once, as sorted ``(seed, column)`` and ``(seed, row)`` pairs (so each
    block lists its columns and rows in increasing order). ``lp``'s relaxations and
    the certifier's (:mod:`fesinc.backends._certify`) share it.
    """

    def __init__(self, ptr: Ints, idx: Ints, n: int) -> None:
        self.ptr, self.idx, self.n, self.nrow = ptr, idx, n, len(ptr) - 1
        order = np.argsort(idx, kind="stable")
        self.vstart = np.searchsorted(idx[order], np.arange(n + 1))
        self.rows_of = _highs.row_ids(ptr)[order]

    def grow(self, seeds: Ints, hops: int) -> tuple[Ints, Ints]:
        """Each seed's ``hops``-neighbourhood as sorted pairs ``(seed position, column)``."""
        owner, col = np.arange(len(seeds), dtype=np.int64), seeds.astype(np.int64)
        for _ in range(hops):  # a neighbourhood grows by the columns of its rows
            ro, rows = _expand(owner, col, self.vstart, self.rows_of, self.nrow)
            co, cols = _expand(ro, rows, self.ptr, self.idx, self.n)
            owner, col = _unique_pairs(np.concatenate([owner, co]),
                                       np.concatenate([col, cols]), self.n)
        return owner, col

    def blocks(self, owner: Ints, col: Ints) -> Blocks:
        """The rows wholly inside each neighbourhood of the sorted pairs ``(owner, col)``,
        neighbourhood by neighbourhood."""
        n = self.n
        hood = owner * n + col
        ro, rows = _expand(owner, col, self.vstart, self.rows_of, self.nrow)  # rows touching
        eptr, pos = _highs.row_positions(self.ptr, rows)  # their entries, block by block
        lengths = np.diff(eptr)
        key = np.repeat(ro, lengths) * n + self.idx[pos]
        at = np.minimum(np.searchsorted(hood, key), len(hood) - 1)
        inside = hood[at] == key
        whole = (np.minimum.reduceat(inside, eptr[:-1]) if len(rows)
                 else inside[:0]).astype(bool)
        entries = np.repeat(whole, lengths)
        ptr = np.zeros(int(whole.sum()) + 1, dtype=np.int64)
        np.cumsum(lengths[whole], out=ptr[1:])
        return Blocks(ptr, at[entries], pos[entries], ro[whole], rows[whole], hood, n)


def _expand(owner: Ints, item: Ints, start: Ints, values: Ints, width: int,
            ) -> tuple[Ints, Ints]:
    """The distinct pairs ``(owner, v)`` for every ``v`` in the CSR row ``item`` of
    ``start`` / ``values`` (``v`` below ``width``), sorted."""
    ptr, pos = _highs.row_positions(start, item)
    return _unique_pairs(np.repeat(owner, np.diff(ptr)), values[pos], width)


def _unique_pairs(owner: Ints, item: Ints, width: int) -> tuple[Ints, Ints]:
    """The distinct pairs, sorted by owner then item (``item < width``)."""
    key = np.unique(owner * width + item)
    return key // width, key % width


def _solve_blocks(model: _Model, cols: Ints, comp: Ints, lo_res: Floats, hi_res: Floats,
                  witness_rounds: int, local_hops: int) -> bool:
    """Fill ``lo_res``/``hi_res`` for ``cols`` (global ids) grouped by ``comp`` labels."""
    olo, ohi = model.olo[cols], model.ohi[cols]
    m = len(cols)
    open_lo = np.isfinite(olo)
    open_hi = np.isfinite(ohi)
    inner_lo = np.full(m, INF)
    inner_hi = np.full(m, -INF)
    res_lo, res_hi = olo.copy(), ohi.copy()
    with np.errstate(invalid="ignore"):  # infinite ends stay open: they get their own LP
        close_lo = olo + _CLOSE * np.maximum(1.0, np.abs(olo))
        close_hi = ohi - _CLOSE * np.maximum(1.0, np.abs(ohi))
    state = _Run(model, cols)
    x = state.start(np.arange(m))
    if x is None:
        return False

    def absorb(x: Floats, where: Ints) -> None:
        np.minimum.at(inner_lo, where, x)
        np.maximum.at(inner_hi, where, x)
        open_lo[where] &= inner_lo[where] > close_lo[where]
        open_hi[where] &= inner_hi[where] < close_hi[where]

    absorb(x, state.where)
    cost = np.zeros(m)
    for _ in range(witness_rounds):
        for opened, sign in ((open_lo, 1.0), (open_hi, -1.0)):
            if opened.any():
                cost[:] = 0.0
                cost[opened] = sign
                absorb(state.solve(cost, dual=True), state.where)
    # local relaxations, all in one LP: a bound that a witness attains and that a
    # neighbourhood's rows alone already imply is exact
    if local_hops and (open_lo.any() or open_hi.any()):
        for opened, inner, sign in ((open_lo, inner_lo, 1.0), (open_hi, inner_hi, -1.0)):
            pos = np.flatnonzero(opened)
            if len(pos) == 0:
                continue
            bound = model.relaxed_bounds(cols[pos], sign, local_hops)
            near = _CLOSE * np.maximum(1.0, np.abs(inner[pos]))
            done = (bound >= inner[pos] - near) if sign > 0 else (bound <= inner[pos] + near)
            (res_lo if sign > 0 else res_hi)[pos[done]] = inner[pos[done]]
            opened[pos[done]] = False
    # one open bound per component per LP: separable objectives solve in one run
    marked = np.zeros(int(comp.max()) + 1 if m else 0, dtype=bool)  # per component label
    while open_lo.any() or open_hi.any():
        marked[:] = False
        marked[comp[open_lo | open_hi]] = True
        state.shrink(np.flatnonzero(marked[comp]))
        cost[:] = 0.0
        pick_lo = _first_per_component(open_lo, comp)
        marked[:] = False
        marked[comp[pick_lo]] = True
        pick_hi = _first_per_component(open_hi & ~marked[comp], comp)
        cost[pick_lo] = 1.0
        cost[pick_hi] = -1.0
        x = state.solve(cost)
        full = np.empty(m)
        full[state.where] = x
        res_lo[pick_lo] = full[pick_lo]
        res_hi[pick_hi] = full[pick_hi]
        open_lo[pick_lo] = False
        open_hi[pick_hi] = False
        absorb(x, state.where)
    # infinite outer ends: one LP each (rare: the model's implicit rows bound every variable)
    for ends, sign, res in ((~np.isfinite(olo), 1.0, res_lo), (~np.isfinite(ohi), -1.0, res_hi)):
        for i in np.flatnonzero(ends).tolist():
            state.shrink(np.flatnonzero(comp == comp[i]))
            cost[:] = 0.0
            cost[i] = sign
            got = state.solve(cost, allow_unbounded=True)
            if got is None:
                res[i] = -sign * INF
            else:
                res[i] = got[np.searchsorted(state.where, i)]
    lo_res[cols] = res_lo
    hi_res[cols] = res_hi
    return True


class _Run:
    """The HiGHS model currently loaded: a subset ``where`` of the block columns.

    It shrinks to the components still open once they fit in three quarters of the
    model, so that late rounds do not pay for finished components (a run's fixed
    cost grows with the model). The smaller model starts from the loaded model's
    basis restricted to it: components share no row, so that basis is optimal for
    the same objective, and the first run after a shrink pivots as little as before.
    """

    def __init__(self, model: _Model, cols: Ints) -> None:
        self.model = model
        self.cols = cols
        self.where = np.arange(0)
        self.rows = np.arange(0)
        self.cost = np.zeros(0)  # the loaded model's objective
        self.h: Any = None

    def start(self, where: Ints) -> Floats | None:
        self.where = where
        self.h, self.rows = self.model.highs(self.cols[where])
        status = _highs.run(self.h)
        if status == "infeasible":
            return None
        self.h.setOptionValue("simplex_strategy", 4)  # primal simplex after objective changes
        self.cost = np.zeros(len(where))
        return _highs.values(self.h) if status == "optimal" else np.zeros(len(where))

    def shrink(self, where: Ints) -> None:
        if len(where) > _SHRINK * len(self.where):
            return
        basis = self.h.getBasis()
        keep_cols = np.searchsorted(self.where, where)
        h, rows = self.model.highs(self.cols[where])
        keep_rows = np.searchsorted(self.rows, rows)
        col_status, row_status = basis.col_status, basis.row_status
        basis.col_status = [col_status[i] for i in keep_cols.tolist()]
        basis.row_status = [row_status[i] for i in keep_rows.tolist()]
        h.setBasis(basis)
        h.setOptionValue("simplex_strategy", 4)
        self.h, self.rows, self.where = h, rows, where
        self.cost = np.zeros(len(where))

    def solve(self, cost: Floats, *, allow_unbounded: bool = False, dual: bool = False,
              ) -> Floats:
        """The optimum for ``cost``; a status that contradicts the bounds is retried cold.

        ``dual``: by the dual simplex, for an objective far from the last one (a summed
        witness objective: half the iterations of the primal at 4000 CPs, 6607 against
        12637); the primal suits the one-bound changes that follow (a pivot or two).

        Every column of the model has finite outer bounds unless ``allow_unbounded``,
        so "unbounded" (or "infeasible", after a feasible start) is a claim of the
        warm-started simplex to verify, not an answer: HiGHS hot starts can report
        ``kUnbounded`` for a bounded objective (issue 17's rover networks).
        """
        wanted = cost[self.where]
        changed = np.flatnonzero(wanted != self.cost).astype(np.int32)
        if len(changed):  # the one or two costs that change (a call's cost grows with it)
            self.h.changeColsCost(len(changed), changed, wanted[changed])
            self.cost = wanted
        if dual:
            self.h.setOptionValue("simplex_strategy", 1)
        status = _highs.run(self.h, doubt=("infeasible",) if allow_unbounded
                            else ("infeasible", "unbounded"))
        if dual:
            self.h.setOptionValue("simplex_strategy", 4)
        if status == "optimal":
            return _highs.values(self.h)
        if status == "unbounded" and allow_unbounded:
            return None  # type: ignore[return-value]
        raise _Distrusted(status)


def _first_per_component(mask: Bools, comp: Ints) -> Ints:
    """Index of the first ``True`` of each component label."""
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return idx
    _, first = np.unique(comp[idx], return_index=True)
    return idx[first]


# --- exact witnesses ------------------------------------------------------------------------------

def exact_witness(system: LinearSystem, fixed: Mapping[str, Fraction], x: Floats, *,
                  backend: str) -> dict[str, Fraction]:
    """An exact assignment from the float point ``x``: snapped, else the exact vertex."""
    full = system.with_fixed(fixed) if fixed else system
    point = dict(zip(system.variables, x.tolist(), strict=True))
    try:
        return certify(full, point, backend=backend, tolerance=TOLERANCE)
    except BackendFailedError:
        repaired = _repair(full, rationalize(point, TOLERANCE))
        if repaired is None:
            raise  # certify's error, naming the rows
        return repaired


def _repair(system: LinearSystem, snapped: dict[str, Fraction]) -> dict[str, Fraction] | None:
    """Re-solve the rows a snapped point nearly meets as equalities, exactly.

    A vertex is fixed by its tight rows; when snapping misses it (denominators
    too large for the tolerance), solving those tight rows in rationals for the
    variables they involve, with the other variables kept, recovers it.
    """
    x = [snapped[name] for name in system.variables]
    eqs: list[dict[int, Fraction]] = []
    rhs: list[Fraction] = []
    for row in system.rows:
        act = row.value(x)
        near = 1000 * TOLERANCE * max(1, sum(abs(c) for _, c in row.terms))  # snapping error
        for end in (row.lo, row.hi):
            if end is not None and abs(act - end) <= near:
                eqs.append(dict(row.terms))
                rhs.append(end)
                break
    solved = solve(eqs, rhs, dict(enumerate(x)))
    if solved is None:
        return None
    for i, v in solved.items():
        x[i] = v
    out = dict(zip(system.variables, x, strict=True))
    return out if not evaluate(system, out) else None


# --- irreducible conflicts ----------------------------------------------------------------------

def conflict(system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED) -> tuple[str, ...]:
    """An irreducible set of origins whose rows (with the fixings) are infeasible.

    HiGHS's IIS (elastic LP, then a true IIS within it) gives a small infeasible
    row set; a deletion filter over its origins then drops every origin whose
    removal keeps the rest infeasible, so that dropping any one remaining origin
    makes the rest feasible.
    """
    full = system.with_fixed(fixed) if fixed else system
    candidates = _iis_origins(full)
    if candidates is None or _feasible(full.only(candidates)):
        candidates = list(full.origins)
        if _feasible(full):
            raise BackendFailedError("HiGHS found the system infeasible, then feasible")
    return deletion_filter(candidates, lambda trial: None if _feasible(full.only(trial))
                           else trial)


def _feasible(system: LinearSystem) -> bool:
    return _highs.feasible_point(system, NO_FIXED) is not None


def _iis_origins(system: LinearSystem) -> list[str] | None:
    """Origins of HiGHS's IIS over all rows (columns left free), or None when it fails."""
    import highspy

    csr = system.csr
    n = len(system.variables)
    h = _highs.new_highs()
    _highs.pass_model(h, np.full(n, -INF), np.full(n, INF), csr.indptr, csr.indices, csr.data,
                      csr.lo, csr.hi)
    if _highs.run(h) != "infeasible":
        return None
    # 6 = elastic LP, then a true IIS inside its answer: 40 ms at 1000 CPs, where the true
    # IIS from scratch (4) takes 10 s; the elastic LP alone (2) is the fallback
    for strategy in (6, 2):
        h.setOptionValue("iis_strategy", strategy)
        status, iis = h.getIis()
        if status == highspy.HighsStatus.kOk and iis.valid_ and len(iis.row_index_):
            rows = system.rows
            return list(dict.fromkeys(rows[i].origin for i in iis.row_index_))
    return None
