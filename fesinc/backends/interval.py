"""``interval``: the native numpy propagator — exact on difference rows, outer otherwise.

Needs only numpy. Two phases, both vectorised over all rows at once:

1. **Difference part, exact.** Bound rows and difference rows ``x - y in [a, b]``
   form a graph (bounds are edges to a zero node); their projection is given
   by shortest paths, computed by Bellman–Ford in *exact integers* (all
   constants over one common denominator; int64 when it fits, Python integers
   otherwise). A negative cycle is found exactly, by a cycle in the predecessor
   graph, within at most ``V + 2`` rounds whatever the constants — so a cycle
   infeasible by 1e-6 on ``[0, 1000]`` takes a handful of rounds, not the
   ``width / epsilon`` of plain propagation. Its rows are the conflict.
2. **Other rows, outer.** Speed, ratio and general linear rows are propagated as
   bounds in floats from the exact box of phase 1, at most ``max_rounds`` rounds,
   each derived bound widened by a few ulps so that the box stays a superset;
   the ends that moved are snapped to the simplest rational within
   :data:`TOLERANCE`.

Domains are therefore the exact projection when every row is a bound or a
difference (``Capabilities.exact_shapes``), and an outer box otherwise
(DESIGN.md section 3 shows by how much). ``feasible`` gives an exactly checked
witness for difference-only systems (the shortest-path potential) and tries a
propagate-and-fix dive otherwise; it answers ``UNKNOWN`` when the dive fails.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, Any, ClassVar, overload

from fesinc.backends._lowering import derived, row_bound
from fesinc.backends.base import (
    NO_FIXED,
    Capabilities,
    DomainKind,
    Domains,
    Result,
    Status,
    certify,
    deletion_filter,
)
from fesinc.backends.registry import register
from fesinc.certificates import Certificate, ProofStep, Witness
from fesinc.errors import BackendFailedError, ModelError, UnsupportedConstraintError
from fesinc.model.linear import LinearSystem, Shape
from fesinc.model.numbers import simplest_between, simplest_near

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

    IntArray = npt.NDArray[Any]
    FloatArray = npt.NDArray[np.float64]

__all__ = ["TOLERANCE", "Bounds", "IntervalBackend", "Propagation", "ShortestPaths", "propagate",
           "shortest_paths"]

TOLERANCE = Fraction(1, 10**9)
"""How far a snapped outer end may lie inside the float bound it stands for (row units)."""

FILTER_LIMIT = 200
"""Origins beyond which a conflict found by emptying the box is not shrunk (each step of
the deletion filter is one propagation)."""

_ULPS = 8 * 2.0**-52  # outward widening of every float-derived bound, relative
_IMPROVE = 1e-9  # a float bound must improve by this (relative, plus absolute) to count
_INT64_SAFE = 2**61


Bound = tuple[Fraction | None, Fraction | None]


class Bounds(Sequence[Bound]):
    """Each variable's interval, turned into ``Fraction`` ends only when read.

    Phase 1 leaves integer distances over one denominator, phase 2 floats for the
    ends it moved; converting all of them up front would cost more than the
    propagation itself on large scenes, and a caller (the editor) mostly reads a
    few. Exact ends come from the integers; moved ends are snapped (:func:`_snap`).
    """

    def __init__(self, lo: IntArray, lo_ok: npt.NDArray[np.bool_], hi: IntArray,
                 hi_ok: npt.NDArray[np.bool_], den: int,
                 moved: dict[int, tuple[float | None, float | None]] | None = None) -> None:
        self._lo, self._lo_ok, self._hi, self._hi_ok, self._den = lo, lo_ok, hi, hi_ok, den
        self._moved = moved or {}
        self._cache: dict[int, Bound] = {}

    def __len__(self) -> int:
        return len(self._lo)

    @overload
    def __getitem__(self, i: int) -> Bound: ...

    @overload
    def __getitem__(self, i: slice) -> Sequence[Bound]: ...

    def __getitem__(self, i: int | slice) -> Bound | Sequence[Bound]:
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        hit = self._cache.get(i)
        if hit is None:
            lo = Fraction(int(self._lo[i]), self._den) if self._lo_ok[i] else None
            hi = Fraction(int(self._hi[i]), self._den) if self._hi_ok[i] else None
            moved = self._moved.get(i)
            if moved is not None:
                mlo, mhi = moved
                lo = _snap(mlo) if mlo is not None else lo
                hi = _snap(mhi) if mhi is not None else hi
                if lo is not None and hi is not None and lo > hi:  # snapped across: a point
                    lo = hi = hi if mhi is None else lo
            hit = self._cache[i] = (lo, hi)
        return hit


class _Named(Mapping[str, Bound]):
    """``Domains.bounds``: variable name -> interval, over a lazy :class:`Bounds`."""

    def __init__(self, index: Mapping[str, int], bounds: Bounds,
                 fixed: Mapping[str, Fraction]) -> None:
        self._index, self._bounds, self._fixed = index, bounds, fixed

    def __getitem__(self, name: str) -> Bound:
        v = self._fixed.get(name)
        return (v, v) if v is not None else self._bounds[self._index[name]]

    def __iter__(self) -> Iterator[str]:
        return iter(self._index)

    def __len__(self) -> int:
        return len(self._index)


@dataclass(frozen=True)
class Propagation:
    """What one propagation found.

    ``bounds[i]`` is variable ``i``'s interval; ``exact`` says it is the exact
    projection (difference-only system). ``infeasible`` comes with ``conflict``
    (the origins of a negative cycle's rows, empty when the box emptied on other
    rows). ``rounds`` counts every vectorised relaxation round of both phases.
    """

    infeasible: bool
    bounds: Bounds | None
    exact: bool
    conflict: tuple[str, ...]
    rounds: int
    _potential: IntArray | None = None
    _den: int = 1
    _crossed: list[int] | None = None  # variables whose box emptied in phase 2

    def potential(self) -> list[Fraction]:
        """A solution of the bound/difference rows with the fixed values (not infeasible)."""
        if self._potential is None:
            raise ValueError("an infeasible propagation has no potential")
        return [Fraction(int(x), self._den) for x in self._potential]


# --- lowering (cached per system) --------------------------------------------------------------

@dataclass(frozen=True)
class _Graph:
    """Bound and difference rows as edges ``src -> dst`` (``x_dst - x_src <= w``).

    Node ``n`` (the number of variables) is the zero node. Weights are integers
    over ``denominator``; ``edge_row`` gives each edge's row index.
    """

    n: int
    src: IntArray
    dst: IntArray
    weight: list[int]
    denominator: int
    edge_row: IntArray
    edge_var: list[int]  # the row's variable the edge is read for ...
    edge_sign: list[int]  # ... and its coefficient: the edge is that multiple of the row
    empty_conflict: tuple[str, ...]  # origins of term-less rows that exclude 0
    weight_array: IntArray  # ``weight`` as int64 when safe, else Python ints
    largest: int


@dataclass(frozen=True)
class _Rows:
    """The non-bound rows in float CSR form, entries grouped by row and by variable."""

    starts: IntArray  # row start offsets into the entries (rows with terms only)
    row_of: IntArray
    var: IntArray
    coef: FloatArray
    lo: FloatArray
    hi: FloatArray
    var_perm: IntArray  # entries ordered by variable
    var_starts: IntArray
    var_ids: IntArray


@dataclass(frozen=True)
class _Lowering:
    graph: _Graph
    rows: _Rows | None  # None: difference-only


def _lowering(system: LinearSystem) -> _Lowering:
    """The system lowered once; later calls (a strategy's many ``domains``) reuse it."""
    return derived(system, "interval", lambda: _Lowering(
        _lower_graph(system), None if system.is_difference_only else _lower_rows(system)))


def _lcm_of_denominators(values: list[Fraction]) -> int:
    d = 1
    for v in values:
        if v.denominator != 1:
            d = math.lcm(d, v.denominator)
    return d


def _lower_graph(system: LinearSystem) -> _Graph:
    import numpy as np

    n = len(system.variables)
    src: list[int] = []
    dst: list[int] = []
    weight: list[Fraction] = []
    erow: list[int] = []
    evar: list[int] = []
    esign: list[int] = []
    empty: list[str] = []
    for k, row in enumerate(system.rows):
        terms = row.terms
        if not terms:
            if (row.lo is not None and row.lo > 0) or (row.hi is not None and row.hi < 0):
                empty.append(row.origin)
            continue
        shape = row.shape
        if shape is Shape.BOUND:
            (i, c), j = terms[0], n  # c*x_i in [lo, hi]: x_i - x_zero in [lo/c, hi/c]
        elif shape is Shape.DIFFERENCE:
            (i, c), (j, _) = terms
        else:
            continue
        a, b = row_bound(c, row.lo, row.hi)
        # x_i - x_j in [a, b]:  x_i <= x_j + b (edge j->i), x_j <= x_i - a (edge i->j)
        if b is not None:
            src.append(j)
            dst.append(i)
            weight.append(b)
            erow.append(k)
            evar.append(i)
            esign.append(1)
        if a is not None:
            src.append(i)
            dst.append(j)
            weight.append(-a)
            erow.append(k)
            evar.append(i)
            esign.append(-1)
    den = _lcm_of_denominators(weight)
    ints = [w.numerator * (den // w.denominator) for w in weight]
    largest = max(map(abs, ints), default=0)
    dtype: Any = np.int64 if largest * (n + 2) < _INT64_SAFE else object
    return _Graph(n, np.asarray(src, dtype=np.int64), np.asarray(dst, dtype=np.int64), ints,
                  den, np.asarray(erow, dtype=np.int64), evar, esign, tuple(dict.fromkeys(empty)),
                  np.asarray(ints, dtype=dtype), largest)


def _lower_rows(system: LinearSystem) -> _Rows:
    import numpy as np

    from fesinc.backends._highs import row_ids, take_rows

    csr = system.csr
    keep = np.flatnonzero(np.diff(csr.indptr) >= 2)
    ptr, var, coef = take_rows(csr.indptr, csr.indices, csr.data, keep)  # kept rows' entries
    starts, row_of = ptr[:-1], row_ids(ptr)
    perm = np.argsort(var, kind="stable")
    sorted_var = var[perm]
    var_ids, var_starts = np.unique(sorted_var, return_index=True)
    return _Rows(starts, row_of, var, coef, csr.lo[keep], csr.hi[keep], perm,
                 var_starts.astype(np.int64), var_ids.astype(np.int64))


# --- phase 1: exact shortest paths ------------------------------------------------------------

def _weights(graph: _Graph, fixed: list[tuple[int, Fraction]],
             ) -> tuple[IntArray, IntArray, IntArray, int, IntArray]:
    """Edge arrays with the fixed values added as bound edges, over one common denominator."""
    import numpy as np

    if not fixed:
        return graph.src, graph.dst, graph.weight_array, graph.denominator, graph.edge_row
    den = math.lcm(graph.denominator, *(v.denominator for _, v in fixed))
    scale = den // graph.denominator
    extra_src: list[int] = []
    extra_dst: list[int] = []
    extra_w: list[int] = []
    for i, v in fixed:
        num = int(v * den)
        extra_src += [graph.n, i]
        extra_dst += [i, graph.n]
        extra_w += [num, -num]
    base = [w * scale for w in graph.weight] if scale != 1 else graph.weight
    allw = base + extra_w
    big = max(graph.largest * scale, *(abs(w) for w in extra_w)) * (graph.n + 2)
    dtype: Any = np.int64 if big < _INT64_SAFE else object
    w = np.asarray(allw, dtype=dtype) if allw else np.zeros(0, dtype=np.int64)
    src = np.concatenate((graph.src, np.asarray(extra_src, dtype=np.int64)))
    dst = np.concatenate((graph.dst, np.asarray(extra_dst, dtype=np.int64)))
    erow = np.concatenate((graph.edge_row, np.full(len(extra_w), -1, dtype=np.int64)))
    return src, dst, w, den, erow


@dataclass
class _Search:
    """Bellman–Ford state over ``nodes``: distances (None entries unreachable) and parents."""

    dist: IntArray
    reached: npt.NDArray[np.bool_]
    parent_edge: IntArray


def _find_cycle(parent_edge: IntArray, src: IntArray, w: IntArray, nodes: int) -> list[int] | None:
    """Edges of a negative cycle in the parent graph, if it has a cycle (pointer doubling)."""
    import numpy as np

    idx = np.arange(nodes)
    parent = np.where(parent_edge >= 0, src[np.maximum(parent_edge, 0)], idx)
    jump = parent.copy()
    for _ in range(max(1, int(nodes).bit_length()) + 1):
        jump = jump[jump]
    seen: set[int] = set()
    for start in np.unique(jump[parent[jump] != jump]).tolist():  # one node on each cycle
        if start in seen:
            continue
        edges = []
        node = start
        while True:
            seen.add(node)
            e = int(parent_edge[node])
            edges.append(e)
            node = int(src[e])
            if node == start:
                break
        if sum(int(w[e]) for e in edges) < 0:  # always, for Bellman–Ford parents
            return edges
    return None


def _bellman_ford(src: IntArray, dst: IntArray, w: IntArray, nodes: int,
                  sources: IntArray | None) -> tuple[_Search | None, list[int] | None, int]:
    """Shortest paths from ``sources`` (None: every node at 0, i.e. a virtual source).

    Returns the search (None on a negative cycle), the cycle's edges, and the rounds.
    Vectorised Jacobi relaxation; converges within ``nodes + 1`` rounds unless a
    negative cycle exists, which the parent graph reveals (checked every few rounds).
    """
    import numpy as np

    dist = np.zeros(nodes, dtype=w.dtype)
    reached = np.ones(nodes, dtype=bool)
    if sources is not None:
        reached[:] = False
        reached[sources] = True
    parent_edge = np.full(nodes, -1, dtype=np.int64)
    if not len(src):
        return _Search(dist, reached, parent_edge), None, 0
    order = np.argsort(dst, kind="stable")
    s_src, s_dst, s_w = src[order], dst[order], w[order]
    heads, starts = np.unique(s_dst, return_index=True)
    group = np.repeat(np.arange(len(heads)), np.diff(np.append(starts, len(s_dst))))
    rounds = 0
    check_at = 4
    while True:
        rounds += 1
        live = reached[s_src]
        cand = dist[s_src] + s_w
        if not live.all():
            if not live.any():
                break
            sentinel = cand[live].max() if w.dtype == object else np.iinfo(np.int64).max
            cand = np.where(live, cand, sentinel)
        best = np.minimum.reduceat(cand, starts)
        head_live = np.logical_or.reduceat(live, starts)
        better = head_live & (~reached[heads] | (best < dist[heads]))
        if not better.any():
            break
        upd = heads[better]
        dist[upd] = best[better]
        reached[upd] = True
        # parents: an edge attaining the new distance of each updated head
        hit = better[group] & live & (cand == best[group])
        parent_edge[s_dst[hit]] = order[hit]
        if rounds >= check_at or rounds > nodes + 1:
            cycle = _find_cycle(parent_edge, src, w, nodes)
            if cycle is not None:
                return None, cycle, rounds
            if rounds > nodes + 1:  # impossible without a negative cycle: a bug
                raise BackendFailedError("interval: Bellman–Ford did not converge")
            check_at = rounds + max(4, rounds // 2)
    return _Search(dist, reached, parent_edge), None, rounds


def _difference_phase(low: _Lowering, system: LinearSystem, fixed: list[tuple[int, Fraction]],
                      ) -> tuple[Bounds | None, tuple[str, ...], int, IntArray | None, int]:
    """Exact bounds of the bound/difference rows, or the conflict of a negative cycle."""
    import numpy as np

    g = low.graph
    if g.empty_conflict:
        return None, g.empty_conflict, 0, None, 1
    src, dst, w, den, erow = _weights(g, fixed)
    nodes = g.n + 1

    def conflict(edges: list[int]) -> tuple[str, ...]:
        out = []
        for e in edges:
            k = int(erow[e])
            if k < 0:  # a fixed value: the fixed variable is the destination or the source
                var = int(dst[e]) if int(dst[e]) != g.n else int(src[e])
                out.append(f"fixed:{system.variables[var]}")
            else:
                out.append(system.rows[k].origin)
        return tuple(dict.fromkeys(out))

    pot, cycle, r0 = _bellman_ford(src, dst, w, nodes, None)
    if pot is None:
        assert cycle is not None
        return None, conflict(cycle), r0, None, 1
    zero = np.asarray([g.n])
    up, _, r1 = _bellman_ford(src, dst, w, nodes, zero)
    down, _, r2 = _bellman_ford(dst, src, w, nodes, zero)
    assert up is not None and down is not None  # no negative cycle: none from the zero node
    n = g.n
    bounds = Bounds(-down.dist[:n], down.reached[:n], up.dist[:n], up.reached[:n], den)
    return bounds, (), r0 + r1 + r2, pot.dist[:n] - pot.dist[n], den


class ShortestPaths:
    """Exact bounds of the bound and difference rows of a system, each with its proof.

    The bounds are shortest paths from the zero node (upper ends) and to it
    (lower ends); the edges of a path are rows with multipliers ``1/|c|``, which
    telescope to the variable: a proof (DESIGN.md section 3). The other rows are
    ignored, so on a general system these are outer bounds — proven ones.
    ``None`` from :func:`shortest_paths` means a negative cycle: no solution.
    """

    def __init__(self, system: LinearSystem, graph: _Graph, up: _Search, down: _Search,
                 potential: IntArray) -> None:
        self.system, self.graph, self.up, self.down = system, graph, up, down
        self.potential = potential
        self._proofs: dict[int, dict[int, tuple[ProofStep, ...]]] = {1: {}, -1: {}}

    def bound(self, i: int, sign: int) -> Fraction | None:
        """The upper (``sign=1``) or lower end of variable ``i`` (None: infinite)."""
        search = self.up if sign > 0 else self.down
        if not search.reached[i]:
            return None
        return sign * Fraction(int(search.dist[i]), self.graph.denominator)

    def proof(self, i: int, sign: int) -> tuple[ProofStep, ...]:
        """The rows of the shortest path that bounds ``i`` on that side.

        Paths share their tails (a tree towards the zero node), so each node's
        path is its parent's plus one edge, built once and kept.
        """
        g = self.graph
        search = self.up if sign > 0 else self.down
        ends = g.src if sign > 0 else g.dst  # walking back towards the zero node
        memo = self._proofs[sign]
        chain = []
        node = i
        while node != g.n and node not in memo:
            chain.append(node)
            node = int(ends[int(search.parent_edge[node])])
        tail: tuple[ProofStep, ...] = () if node == g.n else memo[node]
        for v in reversed(chain):
            e = int(search.parent_edge[v])
            row = self.system.rows[int(g.edge_row[e])]
            a = next(c for u, c in row.terms if u == g.edge_var[e])
            lam = Fraction(g.edge_sign[e]) / a
            tail = (ProofStep(row, 1 if lam > 0 else -1, abs(lam)), *tail)
            memo[v] = tail
        return memo[i]

    def extreme(self, sign: int) -> dict[str, Fraction]:
        """A solution with every variable at its upper (``sign=1``) or lower end where finite.

        Difference constraints are closed under min and max: ``min(ends, p + K)``
        is a solution for any solution ``p`` and ``K >= 0``, and a large enough
        ``K`` leaves every finite end in place.
        """
        import numpy as np

        n, den = self.graph.n, self.graph.denominator
        search = self.up if sign > 0 else self.down
        ends = search.dist[:n] * sign
        reached = search.reached[:n]
        p = self.potential
        gap = (ends - p) * sign
        k = max([0, *gap[reached].tolist()])
        out = np.where(reached, ends, p + sign * k)
        return {name: Fraction(int(v), den) for name, v in zip(self.system.variables,
                                                               out.tolist(), strict=True)}


def shortest_paths(system: LinearSystem) -> ShortestPaths | None:
    """Proven bounds from the bound and difference rows of ``system`` (None: infeasible)."""
    import numpy as np

    g = _lowering(system).graph
    if g.empty_conflict:
        return None
    nodes = g.n + 1
    w = g.weight_array
    pot, _, _ = _bellman_ford(g.src, g.dst, w, nodes, None)
    if pot is None:
        return None
    zero = np.asarray([g.n])
    up, _, _ = _bellman_ford(g.src, g.dst, w, nodes, zero)
    down, _, _ = _bellman_ford(g.dst, g.src, w, nodes, zero)
    assert up is not None and down is not None
    return ShortestPaths(system, g, up, down, pot.dist[:g.n] - pot.dist[g.n])


def path_certificates(paths: ShortestPaths, *, backend: str,
                      ) -> dict[str, tuple[Certificate | None, Certificate | None]]:
    """Certificates of every finite end of a bound/difference system from its shortest paths.

    One witness serves all upper ends (every variable at its upper end at once:
    :meth:`ShortestPaths.extreme`), one all lower ends. Each is verified by the
    checker before it is returned.
    """
    from fesinc.checker import Checker

    system = paths.system
    checker = Checker(system)
    witness = {s: Witness(paths.extreme(s)) for s in (1, -1)}
    out: dict[str, tuple[Certificate | None, Certificate | None]] = {}
    for j, name in enumerate(system.variables):
        pair: list[Certificate | None] = []
        for s, end in ((-1, "lo"), (1, "hi")):
            value = paths.bound(j, s)
            if value is None:
                pair.append(None)
                continue
            cert = Certificate(name, end, value, witness[s], paths.proof(j, s))  # type: ignore[arg-type]
            checker.verify(cert)  # a wrong path is a bug: raise, never return it
            pair.append(cert)
        out[name] = (pair[0], pair[1])
    return out


def _component_rows(system: LinearSystem, seeds: list[int]) -> list[int]:
    """The rows of the constraint-graph component(s) of the variables ``seeds``."""
    rows_of: dict[int, list[int]] = {}
    for k, row in enumerate(system.rows):
        for i, _ in row.terms:
            rows_of.setdefault(i, []).append(k)
    seen = set(seeds)
    stack = list(seeds)
    rows: set[int] = set()
    while stack:
        v = stack.pop()
        for k in rows_of.get(v, ()):
            if k in rows:
                continue
            rows.add(k)
            for i, _ in system.rows[k].terms:
                if i not in seen:
                    seen.add(i)
                    stack.append(i)
    return sorted(rows)


# --- phase 2: float bounds propagation over the other rows ----------------------------------

def _linear_phase(rows: _Rows, lo: FloatArray, hi: FloatArray, max_rounds: int,
                  ) -> tuple[bool, int]:
    """Tighten ``lo``/``hi`` in place; True when the box emptied. Returns the rounds too."""
    import numpy as np

    c = rows.coef
    pos = c > 0
    ninf, pinf = -np.inf, np.inf
    rounds = 0
    with np.errstate(invalid="ignore", over="ignore"):
        while rounds < max_rounds:
            rounds += 1
            lv, hv = lo[rows.var], hi[rows.var]
            emin = np.where(pos, c * lv, c * hv)
            emax = np.where(pos, c * hv, c * lv)
            min_inf = emin == ninf
            max_inf = emax == pinf
            emin_f = np.where(min_inf, 0.0, emin)
            emax_f = np.where(max_inf, 0.0, emax)
            rmin = np.add.reduceat(emin_f, rows.starts)[rows.row_of]
            rmax = np.add.reduceat(emax_f, rows.starts)[rows.row_of]
            nmin = np.add.reduceat(min_inf.astype(np.int64), rows.starts)[rows.row_of]
            nmax = np.add.reduceat(max_inf.astype(np.int64), rows.starts)[rows.row_of]
            res_min = np.where(nmin - min_inf > 0, ninf, rmin - emin_f)
            res_max = np.where(nmax - max_inf > 0, pinf, rmax - emax_f)
            from_hi = (rows.hi[rows.row_of] - res_min) / c
            from_lo = (rows.lo[rows.row_of] - res_max) / c
            ub = np.where(pos, from_hi, from_lo)
            lb = np.where(pos, from_lo, from_hi)
            ub = ub + _ULPS * (1.0 + np.abs(ub) + np.abs(res_min / c))
            lb = lb - _ULPS * (1.0 + np.abs(lb) + np.abs(res_max / c))
            ub = np.where(np.isnan(ub), pinf, ub)
            lb = np.where(np.isnan(lb), ninf, lb)
            new_hi = np.minimum.reduceat(ub[rows.var_perm], rows.var_starts)
            new_lo = np.maximum.reduceat(lb[rows.var_perm], rows.var_starts)
            ids = rows.var_ids
            old_hi, old_lo = hi[ids], lo[ids]
            better_hi = new_hi < old_hi - _IMPROVE * (1.0 + np.abs(new_hi))
            better_lo = new_lo > old_lo + _IMPROVE * (1.0 + np.abs(new_lo))
            if not (better_hi.any() or better_lo.any()):
                break
            hi[ids[better_hi]] = new_hi[better_hi]
            lo[ids[better_lo]] = new_lo[better_lo]
            width_tol = _IMPROVE * (1.0 + np.abs(lo) + np.abs(hi))
            if (lo > hi + width_tol).any():
                return True, rounds
    return False, rounds


def _snap(x: float) -> Fraction | None:
    if math.isinf(x):
        return None
    return simplest_near(x, TOLERANCE)


def propagate(system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED, *,
              max_rounds: int = 100) -> Propagation:
    """Propagate ``system`` with ``fixed``: exact on bound/difference rows, outer beyond.

    The number of rounds is bounded on every input: phase 1 by the number of
    variables plus two (three searches), phase 2 by ``max_rounds``.
    """
    import numpy as np

    low = _lowering(system)
    index = system.index
    unknown = [name for name in fixed if name not in index]
    if unknown:
        raise ModelError(f"fixes unknown variable {unknown[0]!r}", where="fixed")
    fixed_items = [(index[name], Fraction(v)) for name, v in fixed.items()]
    bounds, conflict, rounds, potential, den = _difference_phase(low, system, fixed_items)
    if bounds is None:
        return Propagation(True, None, system.is_difference_only, conflict, rounds)
    if low.rows is None:
        return Propagation(False, bounds, True, (), rounds, potential, den)
    with np.errstate(over="ignore"):
        lo = np.where(bounds._lo_ok, bounds._lo.astype(np.float64) / den, -np.inf)
        hi = np.where(bounds._hi_ok, bounds._hi.astype(np.float64) / den, np.inf)
    lo0, hi0 = lo.copy(), hi.copy()
    empty, r2 = _linear_phase(low.rows, lo, hi, max_rounds)
    if empty:
        crossed = np.flatnonzero(lo > hi + _IMPROVE * (1.0 + np.abs(lo) + np.abs(hi)))
        return Propagation(True, None, False, (), rounds + r2, _crossed=crossed.tolist())
    moved: dict[int, tuple[float | None, float | None]] = {}
    for i in np.flatnonzero((lo != lo0) | (hi != hi0)).tolist():
        moved[i] = (float(lo[i]) if lo[i] != lo0[i] else None,
                    float(hi[i]) if hi[i] != hi0[i] else None)
    out = Bounds(bounds._lo, bounds._lo_ok, bounds._hi, bounds._hi_ok, den, moved)
    return Propagation(False, out, False, (), rounds + r2, potential, den)


# --- the backend --------------------------------------------------------------------------------

def _choices(lo: Fraction | None, hi: Fraction | None) -> list[Fraction]:
    """Short rationals to try for a dive: the middle half of ``[lo, hi]``, then near each end.

    Propagation is outer, so the middle of a domain can be a dead end; trying the
    ends' neighbourhoods too makes a dive succeed far more often, at most three
    propagations per variable.
    """
    if lo is None and hi is None:
        return [Fraction(0), Fraction(-1), Fraction(1)]
    if lo is None:
        assert hi is not None
        return [simplest_between(hi - 1 - abs(hi), hi)]
    if hi is None:
        return [simplest_between(lo, lo + 1 + abs(lo))]
    if lo == hi:
        return [lo]
    w = hi - lo
    return [simplest_between(lo + w / 4, hi - w / 4), simplest_between(hi - w / 8, hi),
            simplest_between(lo, lo + w / 8)]


@register("interval", default_rank=50)
class IntervalBackend:
    """Bounds propagation in numpy: exact on bound/difference rows, outer otherwise.

    Parameters
    ----------
    max_rounds:
        Rounds of float propagation over the non-difference rows (phase 2); the
        exact phase needs no limit of its own (at most ``V + 2`` rounds).
    dive_steps:
        Propagations ``feasible`` may spend on its propagate-and-fix dive.
    """

    name: ClassVar[str] = "interval"
    capabilities: ClassVar[Capabilities] = Capabilities(
        domain_kind=DomainKind.EXACT,
        exact_shapes=frozenset({Shape.BOUND, Shape.DIFFERENCE}),
        fallback_kind=DomainKind.OUTER,
        explains=True,
        tolerance=TOLERANCE,
        certifies=True,
    )

    def __init__(self, max_rounds: int = 100, dive_steps: int = 400) -> None:
        if max_rounds < 1 or dive_steps < 0:
            raise ValueError("max_rounds must be >= 1 and dive_steps >= 0")
        self.max_rounds = max_rounds
        self.dive_steps = dive_steps
        self.last_rounds = 0  # rounds of the last propagation (tests and benchmarks read it)

    def propagate(self, system: LinearSystem,
                  fixed: Mapping[str, Fraction] = NO_FIXED) -> Propagation:
        """The propagation itself (:func:`propagate`), keeping its round count."""
        prop = propagate(system, fixed, max_rounds=self.max_rounds)
        self.last_rounds = prop.rounds
        return prop

    def domains(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED, *,
                certify: bool = False) -> Domains:
        """Exact domains on bound/difference rows (with certificates when asked), else an
        outer box whose status is ``UNKNOWN``: propagation proves no solution exists."""
        kind = self.capabilities.kind_for(system)
        prop = self.propagate(system, fixed)
        if prop.infeasible:
            return Domains(Status.INFEASIBLE, self.name, kind, tolerance=TOLERANCE,
                           conflict=self._conflict(system, fixed, prop))
        assert prop.bounds is not None
        bounds = _Named(system.index, prop.bounds, fixed)
        if not prop.exact:
            if certify:
                raise UnsupportedConstraintError(
                    "interval certifies only bound and difference rows (the model has "
                    "others); use lp or exact for certified domains", backend=self.name)
            return Domains(Status.UNKNOWN, self.name, kind, bounds, tolerance=TOLERANCE)
        certs = None
        if certify:
            full = system.with_fixed(fixed) if fixed else system
            paths = shortest_paths(full)
            assert paths is not None  # propagation found the same rows feasible
            certs = path_certificates(paths, backend=self.name)
        return Domains(Status.FEASIBLE, self.name, kind, bounds, tolerance=Fraction(0),
                       certificates=certs)

    def feasible(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED) -> Result:
        """Infeasible with the negative cycle's constraints; feasible with an exact witness
        on difference systems; otherwise a witness searched for, or ``UNKNOWN``."""
        prop = self.propagate(system, fixed)
        if prop.infeasible:
            return Result(Status.INFEASIBLE, self.name,
                          conflict=self._conflict(system, fixed, prop))
        full = system.with_fixed(fixed) if fixed else system
        if prop.exact:
            witness = dict(zip(system.variables, prop.potential(), strict=True))
            return Result(Status.FEASIBLE, self.name,
                          certify(full, witness, backend=self.name, tolerance=Fraction(0)))
        found = self._dive(system, full, dict(fixed), prop)
        if found is None:
            return Result(Status.UNKNOWN, self.name)
        return Result(Status.FEASIBLE, self.name, found)

    def _conflict(self, system: LinearSystem, fixed: Mapping[str, Fraction],
                  prop: Propagation) -> tuple[str, ...]:
        """A negative cycle's rows, or — when the box emptied on other rows — the origins
        of the emptied variables' component, shrunk by a deletion filter whose test is
        propagation itself: every set it keeps is refuted (sound), and dropping any one
        origin leaves a set propagation cannot refute (irreducible only for propagation)."""
        if prop.conflict or not prop._crossed:
            return prop.conflict
        full = system.with_fixed(fixed) if fixed else system
        near = _component_rows(full, prop._crossed)
        candidates = list(dict.fromkeys(full.rows[k].origin for k in near))
        if len(candidates) > FILTER_LIMIT:  # one propagation per origin would not be quick:
            return tuple(candidates)        # the component itself is a (sound) conflict
        return deletion_filter(candidates, lambda trial: trial if propagate(
            full.only(trial), max_rounds=self.max_rounds).infeasible else None)

    def _dive(self, system: LinearSystem, full: LinearSystem, fixed: dict[str, Fraction],
              prop: Propagation) -> dict[str, Fraction] | None:
        """Fix the variables of non-difference rows inside their propagated domains, then
        complete with the difference part's exact potential and check it all exactly.

        Narrowest domains first, in batches that double after each success and
        halve after a dead end (a batch of one tries its variable's other values
        before giving up), so a large model needs few propagations. None: gave up.
        """
        names = system.variables
        in_linear = sorted({i for r in system.rows if r.shape is Shape.LINEAR
                            for i, _ in r.terms})
        steps = 0
        batch = 1

        def width(i: int) -> Fraction:
            assert prop.bounds is not None
            lo, hi = prop.bounds[i]
            return hi - lo if lo is not None and hi is not None else Fraction(10**18)

        while True:
            free = [i for i in in_linear if names[i] not in fixed]
            if not free:
                break
            if steps >= self.dive_steps:
                return None
            assert prop.bounds is not None
            chosen = sorted(free, key=width)[:batch]
            options = [_choices(*prop.bounds[i]) for i in chosen]
            trial_fixed = dict(fixed)
            trial_fixed.update({names[i]: vals[0] for i, vals in zip(chosen, options,
                                                                     strict=True)})
            steps += 1
            trial = self.propagate(system, trial_fixed)
            if not trial.infeasible:
                fixed, prop, batch = trial_fixed, trial, batch * 2
                continue
            if batch > 1:
                batch = max(1, batch // 4)
                continue
            for value in options[0][1:]:  # a single variable: its other values
                trial_fixed[names[chosen[0]]] = value
                steps += 1
                trial = self.propagate(system, trial_fixed)
                if not trial.infeasible:
                    break
            if trial.infeasible:
                return None
            fixed, prop = trial_fixed, trial
        witness = dict(zip(names, prop.potential(), strict=True))
        witness.update(fixed)
        try:
            return certify(full, witness, backend=self.name, tolerance=Fraction(0))
        except BackendFailedError:
            return None
