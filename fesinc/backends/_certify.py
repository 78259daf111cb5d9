"""Certified domains: every finite end computed by HiGHS and proven exactly.

Shared by ``lp`` (``certify=True``) and ``exact``. Each end gets a witness (an
exact point attaining it) and a proof (rows whose combination bounds it), and
only a certificate that the independent :class:`~fesinc.checker.Checker`
accepts is returned. The work, cheapest first:

1. **Shortest paths** over the bound and difference rows (the ``interval``
   backend's exact Bellman–Ford) give every variable proven outer bounds, which
   are also the column bounds of every LP here; an end a witness reaches at its
   outer bound has the path as its proof.
2. **Witnesses** are optima of the whole system, warm-started: the first is the
   base every other witness changes; then summed objectives over the ends still
   open, then spread-out sets of far-apart ends. Each is made exact where it
   changed (rationalised; a component whose rows that breaks is repaired by
   solving its tight rows exactly) and only the rows its changes touch are
   checked. Each end keeps the witness that reached furthest.
3. **Proofs** are duals of local relaxations (DESIGN.md: "border free within
   outer bounds gives a valid bound"): the rows inside a neighbourhood of the
   variable, its border within the proven bounds. All open ends'
   neighbourhoods are blocks of one LP (radius 1, then 2, then 4); a block's
   dual is made exact by rationalising, else by solving the signed multipliers
   exactly over its support (:func:`fesinc.linalg.solve`). Where the proof's
   value is the witness's, the end is certified.
4. An end still open is optimised by itself on the whole system (one end per
   component per run: the objective stays separable), whose dual restricted to
   the component is its proof; the exact rational simplex on the component is
   the last resort (its final tableau is the proof).
5. A variable tied to another by an equality ``x - y = c`` takes the other's
   certificates plus that row.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable, Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Any

import numpy as np

from fesinc.backends import _highs
from fesinc.backends._highs import INF, Floats, Ints
from fesinc.backends.base import DomainKind, Domains, Status
from fesinc.backends.lp import Incidence  # the neighbourhoods lp's relaxations use
from fesinc.certificates import Certificate, End, ProofStep, Witness, merged, step_for
from fesinc.checker import CertificateError, Checker
from fesinc.errors import BackendFailedError
from fesinc.linalg import solve, solve_qq
from fesinc.model.linear import LinearSystem, Shape
from fesinc.model.numbers import simplest_near

SNAP = Fraction(1, 10**9)  # rationalising tolerance for primal values and duals (relative)
_TIGHT = 1e-7  # a float row activity this close to a bound (relative) makes the row tight
_DUAL = 1e-9  # a dual this small is taken as zero
_NEAR = 1e-9  # a float value this close (relative) to a proven bound may attain it
_HOPS = (1, 2, 4)  # neighbourhood radii; an end no radius-4 relaxation proves goes global
# radii tried once, on the ends every witness round left open: none since a global end
# costs a warm LP and a local repair (chain 1000: radius 8 closed 50 of 244 ends for
# 2.6-3.4 CPU s, 16 none of the other 194 for 4.8 s; without them 1.5-2 s less in all,
# generated and recording scenes within noise)
_WIDE: tuple[int, ...] = ()
# columns per block LP of local relaxations: a few thousand solve faster in pieces than as
# one (chain 1000, radius 4: 2.8-3.0 CPU s as one LP, 1.4-1.5 s in LPs of 50 ends, ~2600
# columns; recording 1000: 0.32 -> 0.13 s)
_BLOCK_COLUMNS = 2500
_WITNESS_ROUNDS = 3  # summed-objective runs over the ends still short of a proof

Bounds = dict[str, tuple[Fraction | None, Fraction | None]]
Certs = dict[str, tuple[Certificate | None, Certificate | None]]
EndKey = tuple[int, int]  # (variable index, +1 upper / -1 lower)


@dataclass(frozen=True)
class Certified:
    """Exact ends and their certificates (``feasible`` False: the system has no solution)."""

    feasible: bool
    bounds: Bounds = field(default_factory=dict)
    certificates: Certs = field(default_factory=dict)
    local: int = 0  # ends closed by a local LP
    fallbacks: int = 0  # ends that needed the exact rational simplex
    checker: Checker | None = None  # the checker that verified them


def certify_domains(system: LinearSystem, *, backend: str,
                    only: Collection[str] | None = None) -> Certified:
    """The certified domain of every variable of ``system`` (freezes and fixings included),
    or of the variables ``only`` names (the others are absent from the answer)."""
    from fesinc.backends.interval import shortest_paths

    paths = shortest_paths(system)
    low = _highs.lower(system, {})
    if paths is None or low.crossed:
        return Certified(False)
    chosen = None if only is None else [system.index[name] for name in only]
    return _Certifier(system, backend, paths, low, chosen).run()


def exact_domains(full: LinearSystem, *, backend: str, certify: bool, kind: DomainKind,
                  conflict: Callable[[], tuple[str, ...]]) -> Domains:
    """Exact, certified domains of ``full`` (fixings included), shared by ``lp`` and ``exact``.

    Bound/difference systems take their shortest paths; others the certified LPs.
    ``conflict`` is asked only when the system is infeasible.
    """
    from fesinc.backends.interval import path_certificates, shortest_paths

    if full.is_difference_only:
        paths = shortest_paths(full)
        if paths is None:
            return Domains(Status.INFEASIBLE, backend, kind, conflict=conflict())
        bounds = {name: (paths.bound(j, -1), paths.bound(j, 1))
                  for j, name in enumerate(full.variables)}
        certs = path_certificates(paths, backend=backend) if certify else None
        return Domains(Status.FEASIBLE, backend, kind, bounds, certificates=certs)
    got = certify_domains(full, backend=backend)
    if not got.feasible:
        return Domains(Status.INFEASIBLE, backend, kind, conflict=conflict())
    return Domains(Status.FEASIBLE, backend, kind, got.bounds,
                   certificates=got.certificates if certify else None,
                   checker=got.checker if certify else None)


def dual_support(rows: Sequence[int], cols: Sequence[int], row_dual: Floats,
                 col_dual: Floats) -> list[tuple[Any, Fraction]]:
    """An LP's dual as signed multipliers: ``lambda = m * side = -dual`` (HiGHS's
    convention: cost = A^T y + z) on the rows (system row indices) and, for the
    columns, on their proven outer bounds (``("col", variable)``)."""
    support: list[tuple[Any, Fraction]] = []
    for r in np.flatnonzero(np.abs(row_dual) > _DUAL).tolist():
        support.append((rows[r], _simplest(-float(row_dual[r]))))
    for c in np.flatnonzero(np.abs(col_dual) > _DUAL).tolist():
        support.append((("col", cols[c]), _simplest(-float(col_dual[c]))))
    return support


def _simplest(x: float) -> Fraction:
    return simplest_near(x, SNAP * max(1, int(abs(x))))


def _rationalize(x: Floats) -> list[Fraction]:
    """Each value as the simplest rational within the snapping tolerance (``_simplest``),
    vectorised for short decimals: a decimal of denominator ``10**k`` inside a window of
    width ``w`` with ``10**(2k) * w < 1`` is the only fraction of denominator up to
    ``10**k`` there, so it *is* the simplest one (vertex coordinates of short-decimal
    data are mostly short decimals)."""
    out: list[Fraction | None] = [None] * len(x)
    width = 2 * float(SNAP) * np.maximum(1.0, np.floor(np.abs(x)))
    todo = np.arange(len(x))
    for k in range(7):
        p = 10.0 ** k
        scaled = x[todo] * p
        near = np.round(scaled)
        ok = (np.abs(scaled - near) <= width[todo] / 2 * p) & (p * p * width[todo] < 1)
        den = 10 ** k
        for i, num in zip(todo[ok].tolist(), near[ok].tolist(), strict=True):
            out[i] = Fraction(int(num), den)
        todo = todo[~ok]
        if len(todo) == 0:
            break
    for i in todo.tolist():
        out[i] = _simplest(float(x[i]))
    return out  # type: ignore[return-value]


def _close(x: float, y: Fraction) -> bool:
    return abs(x - float(y)) <= _NEAR * max(1.0, abs(float(y)))


def _equal_tree(system: LinearSystem, n: int) -> tuple[list[int], list[int]]:
    """A spanning forest of the equality differences ``x_p - x_q = c``: parent and row."""
    adjacent: dict[int, list[tuple[int, int]]] = {}
    for k, row in enumerate(system.rows):
        if row.shape is Shape.DIFFERENCE and row.lo is not None and row.lo == row.hi:
            (p, _), (q, _) = row.terms
            adjacent.setdefault(p, []).append((q, k))
            adjacent.setdefault(q, []).append((p, k))
    parent, via = [-1] * n, [-1] * n
    seen = [False] * n
    for root in adjacent:
        if seen[root]:
            continue
        seen[root] = True
        stack = [root]
        while stack:
            u = stack.pop()
            for v, k in adjacent[u]:
                if not seen[v]:
                    seen[v] = True
                    parent[v], via[v] = u, k
                    stack.append(v)
    return parent, via


class _Certifier:
    """One certified domains computation."""

    def __init__(self, system: LinearSystem, backend: str, paths: Any,
                 low: _highs.Lowered, only: list[int] | None = None) -> None:
        from fesinc.backends.interval import ShortestPaths

        self.system, self.backend, self.low = system, backend, low
        self.paths: ShortestPaths = paths
        self.n = n = len(system.variables)
        self.checker = Checker(system)
        self.exact = self.checker.exact
        self.parent, self.via = _equal_tree(system, n)
        self.only = range(n) if only is None else sorted(set(only))
        # proven outer bounds (floats for the LPs, exact for the proofs)
        self.outer = {s: [paths.bound(j, s) for j in range(n)] for s in (1, -1)}
        self.col_lo = np.array([-INF if b is None else float(b) for b in self.outer[-1]])
        self.col_hi = np.array([INF if b is None else float(b) for b in self.outer[1]])
        self.multi: list[int] = [k for k, r in enumerate(system.rows) if len(r.terms) >= 2]
        self.low_row = np.full(len(system.rows), -1, dtype=np.int64)  # system row -> low row
        self.low_row[low.rows] = np.arange(len(low.rows))
        self.row_vars = {k: frozenset(i for i, _ in system.rows[k].terms) for k in
                         range(len(system.rows)) if len(system.rows[k].terms) >= 2}
        self.adjacent: list[set[int]] = [set() for _ in range(n)]  # sharing a multi-term row
        for vs in self.row_vars.values():
            for i in vs:
                self.adjacent[i] |= vs
        self.rows_of: list[list[int]] = [[] for _ in range(n)]  # multi-term rows per variable
        for k in self.multi:
            for i, _ in system.rows[k].terms:
                self.rows_of[i].append(k)
        self._incidence = Incidence(low.indptr, low.indices, n)  # the low rows' neighbourhoods
        self.labels = _highs.components(n, low.indptr, low.indices)
        self.comp_cols: dict[int, list[int]] = {}
        for j, lab in enumerate(self.labels.tolist()):
            self.comp_cols.setdefault(lab, []).append(j)
        self.base = Witness({})
        self.base_values: list[Fraction] = []
        self.best: dict[EndKey, tuple[Fraction, Witness]] = {}
        self.best_x: dict[EndKey, Floats] = {}
        # the best value and radii each end was last tried with: the same would fail again
        self.tried: dict[EndKey, tuple[Fraction, tuple[int, ...]]] = {}
        self.last: tuple[Floats, list[Fraction], Any] = (np.zeros(0), [], None)
        self.last_witness = self.base
        self.local = 0
        self.fallbacks = 0

    # --- the computation -------------------------------------------------------------------

    def run(self) -> Certified:
        h = self._global_model()
        if h is None:
            return Certified(False)
        self.h = h
        x = self._solve(np.zeros(self.n))
        if x is None:
            return Certified(False)
        self._set_base(x)
        h.setOptionValue("simplex_strategy", 4)  # primal simplex after objective changes
        roots = sorted({self._root(j) for j in self.only})
        keys = [(j, s) for j in roots for s in (1, -1)]
        self.best = {key: (self.base_values[key[0]], self.base) for key in keys}
        self.best_x = {key: x for key in keys}  # the float point behind each best witness
        for sign in (1, -1):  # witnesses that reach many ends at once
            cost = np.zeros(self.n)
            cost[[j for j, s in keys if s == sign]] = -sign
            y = self._solve(cost)
            if y is not None:
                self._absorb(y, keys)
        ends: dict[EndKey, Certificate | None] = {}
        todo = keys
        weights = np.random.default_rng(0)  # deterministic: the same model, the same run
        for round_ in range(_WITNESS_ROUNDS):  # ends short of their proof: push them again
            todo = self._prove_best(todo, ends, _HOPS)
            if not todo:
                break
            for sign in (1, -1):
                cost = np.zeros(self.n)
                picked = [j for j, s in todo if s == sign]
                # later rounds weigh the ends at random: a sum that traded one end for
                # another last time trades differently now
                cost[picked] = -sign * (1.0 if round_ == 0 else weights.uniform(0.2, 1.0,
                                                                                len(picked)))
                if cost.any():
                    y = self._solve(cost)
                    if y is not None:
                        self._absorb(y, todo)
        todo = self._spread_rounds(todo, ends)
        todo = self._prove_best(todo, ends, _WIDE)
        ends.update(self._global_rounds(todo))
        return self._assemble(ends)

    def _root(self, j: int) -> int:
        while self.parent[j] >= 0:
            j = self.parent[j]
        return j

    def _global_model(self) -> Any:
        low = self.low
        lo, hi = np.maximum(low.col_lo, self.col_lo), np.minimum(low.col_hi, self.col_hi)
        if np.any(lo > hi):
            return None
        h = _highs.new_highs()
        _highs.pass_model(h, lo, hi, low.indptr, low.indices, low.data, low.row_lo, low.row_hi)
        return h

    def _solve(self, cost: Floats) -> Floats | None:
        """The whole system's float optimum for ``cost``; a doubtful status is retried cold.

        None: infeasible, or no optimum even afresh (the caller proves what it needs
        another way). A status is evidence, not proof (issue 17).
        """
        h = self.h
        h.changeColsCost(self.n, np.arange(self.n, dtype=np.int32), cost)
        status = _highs.run(h, doubt=("unbounded",))
        return _highs.values(h) if status == "optimal" else None

    # --- witnesses -------------------------------------------------------------------------

    def _set_base(self, x: Floats) -> None:
        """One exact point of the whole system: the first witness, and every other's base."""
        names = self.system.variables
        values = _rationalize(x)
        q = self.exact.values(values)
        for cols in self.comp_cols.values():
            rows = self.exact.rows_touching(cols).tolist()
            if not self.exact.violated(q, rows):
                continue
            point = self._exact_point(cols, x, None, values, q)  # (q updated with it)
            if point is None:
                point = self._simplex_point(cols)
                for j in cols:
                    q[j] = self.exact.q(point[j])
            for j in cols:
                values[j] = point[j]
        self.base_values = values
        self.base = Witness(dict(zip(names, values, strict=True)))
        err = self.checker.witness_problem(self.base)
        if err:
            raise BackendFailedError(f"{self.backend}: no exact point of the system: {err}")
        self.last = (x.copy(), list(values), q)
        self.last_witness = self.base

    def _witness_of(self, values: list[Fraction]) -> Witness:
        names = self.system.variables
        base = self.base_values
        return Witness({names[j]: v for j, v in enumerate(values) if v != base[j]}, self.base)

    def _exactify(self, x: Floats, pin: tuple[int, Fraction] | None,
                  ) -> tuple[list[Fraction], Witness] | None:
        """The float point ``x`` of the whole system made exact (``pin`` held), or None.

        Consecutive warm-started optima differ in few variables, so only those are
        rationalised and only the rows they touch are checked; the components whose
        rows that breaks are repaired by solving their tight rows exactly. The
        witness is the previous exact point plus the values that changed.
        """
        last_x, last_values, last_q = self.last
        changed = np.flatnonzero(x != last_x)
        if pin is not None and pin[0] not in set(changed.tolist()):
            changed = np.append(changed, pin[0])
        values = list(last_values)
        for j, v in zip(changed.tolist(), _rationalize(x[changed]), strict=True):
            values[j] = v
        if pin is not None:
            values[pin[0]] = pin[1]
        q = last_q.copy()
        for j in changed.tolist():
            q[j] = self.exact.q(values[j])
        rows = self.exact.rows_touching(changed.tolist())
        bad = self.exact.violated(q, rows)
        if bad:
            comps = {int(self.labels[self.system.rows[k].terms[0][0]]) for k in bad}
            moved = self.labels[changed]
            repaired: list[int] = []
            for comp in comps:
                inner = pin if pin is not None and int(self.labels[pin[0]]) == comp else None
                # first the changed variables alone, the others held at the last exact
                # point (on a chain: half the component's tight rows); else all of it
                cols = changed[moved == comp].tolist()
                point = self._exact_point(cols, x, inner, values, q)  # (q updated with it)
                if point is None:
                    cols = self.comp_cols[comp]
                    point = self._exact_point(cols, x, inner, values, q)
                if point is None:
                    return None
                for j, v in point.items():
                    values[j] = v
                repaired += cols
            changed = np.union1d(changed, np.asarray(repaired, dtype=np.int64))
        names = self.system.variables
        w = Witness({names[j]: values[j] for j in changed.tolist()
                     if values[j] != last_values[j]}, self.last_witness)
        self.last = (x.copy(), values, q)
        self.last_witness = w
        return values, w

    def _absorb(self, x: Floats, keys: list[EndKey]) -> None:
        """Record, for every end the float point ``x`` pushes further, its exact witness."""
        better = [(j, s) for j, s in keys
                  if s * float(x[j]) > s * float(self.best[(j, s)][0])
                  + _NEAR * max(1.0, abs(float(x[j])))]
        if not better:
            return
        got = self._exactify(x, None)
        if got is None:
            return
        values, w = got
        for j, s in better:
            if s * values[j] > s * self.best[(j, s)][0]:
                self.best[(j, s)] = (values[j], w)
                self.best_x[(j, s)] = x

    def _exact_point(self, cols: list[int], x: Floats, pin: tuple[int, Fraction] | None,
                     outside: Sequence[Fraction], q: Any = None) -> dict[int, Fraction] | None:
        """``x`` on ``cols`` made exact by its tight rows (``pin`` held; ``outside``: an
        exact point whose values on ``cols`` are ``x``'s rationalised or already exact, and
        whose values in ``QQ`` are ``q`` when the caller has them: the point found is
        written into ``q`` too).

        Which rows are tight is a float question (the row activities in numpy); the
        solve and the final check are exact.
        """
        ex = self.exact
        # the starting values: ``outside`` holds ``x`` rationalised where it changed and the
        # last exact point elsewhere (callers' contract), which the solve keeps where free
        point = {j: outside[j] for j in cols}
        if pin is not None:
            point[pin[0]] = pin[1]
        rows_arr = ex.rows_touching(cols)
        rows = rows_arr.tolist()
        inside_mask = np.zeros(self.n, dtype=bool)
        inside_mask[cols] = True
        csr = self.system.csr
        ptr, pos = _highs.row_positions(csr.indptr, rows_arr)
        idx = csr.indices[pos]
        held = ~inside_mask[idx]  # entries of variables outside ``cols`` (held at ``outside``)
        vals = np.asarray(x, dtype=np.float64).copy()
        for i in set(idx[held].tolist()):
            vals[i] = float(outside[i])
        prod = csr.data[pos] * vals[idx]
        act = np.add.reduceat(prod, ptr[:-1]) if len(prod) else np.zeros(len(rows))
        lo, hi = csr.lo[rows_arr], csr.hi[rows_arr]
        with np.errstate(invalid="ignore"):
            tight_lo = np.isfinite(lo) & (np.abs(act - lo) <= _TIGHT * np.maximum(1.0, np.abs(lo)))
            tight_hi = ~tight_lo & np.isfinite(hi) & (np.abs(act - hi)
                                                      <= _TIGHT * np.maximum(1.0, np.abs(hi)))
        has_held = np.add.reduceat(held.astype(np.int64), ptr[:-1]) > 0 if len(prod) else \
            np.zeros(len(rows), dtype=bool)
        eqs: list[dict[int, Any]] = []  # in QQ: the checker's rows, converted once
        rhs: list[Any] = []
        for r in np.flatnonzero(tight_lo | tight_hi).tolist():
            k = rows[r]
            end = ex.lo[k] if tight_lo[r] else ex.hi[k]
            terms = ex.terms(k)
            if has_held[r]:
                shift = ex.q(Fraction(0))
                for i, c in terms:
                    if not inside_mask[i]:
                        shift += c * (ex.q(outside[i]) if q is None else q[i])
                eqs.append({i: c for i, c in terms if inside_mask[i]})
                rhs.append(end - shift)
            else:
                eqs.append(dict(terms))
                rhs.append(end)
        if pin is not None:
            eqs.append({pin[0]: ex.q(Fraction(1))})
            rhs.append(ex.q(pin[1]))
        solved = solve_qq(eqs, rhs, point)
        if solved is None:
            return None
        # the values not solved for are ``outside``'s (the pin is an equation: solved)
        trial_q = ex.values(outside) if q is None else q.copy()
        for j, v in solved.items():
            trial_q[j] = v
            point[j] = Fraction(int(v.numerator), int(v.denominator))
        if ex.violated(trial_q, rows_arr):
            return None
        if q is not None:
            q[cols] = trial_q[cols]
        return point

    def _rows_touching(self, cols: Iterable[int]) -> list[int]:
        """The multi-term rows with a variable in ``cols`` (what relaxations are made of)."""
        rows: set[int] = set()
        for j in cols:
            rows.update(self.rows_of[j])
        return sorted(rows)

    def _verified(self, cert: Certificate) -> bool:
        try:
            self.checker.verify(cert)
        except CertificateError:
            return False
        return True

    # --- proofs for the best witnesses ------------------------------------------------------

    def _prove_best(self, keys: list[EndKey], ends: dict[EndKey, Certificate | None],
                    radii: tuple[int, ...]) -> list[EndKey]:
        """Certify the ends whose best witness a path or a local relaxation proves.

        Returns the ends left open: their witness falls short of what the largest
        neighbourhood proves, or no neighbourhood proves it.
        """
        names = self.system.variables

        def attempt(key: EndKey, proof: tuple[ProofStep, ...], value: Fraction) -> bool:
            """The proven ``value`` with the best witness, or — when that witness's exact
            value only rounds to it — with the same float point made exact at it."""
            j, s = key
            best, w = self.best[key]
            if best != value:
                x = self.best_x.get(key)
                if x is None or not _close(float(x[j]), value):
                    return False
                got = self._exactify(x, (j, value))
                if got is None:
                    return False
                w = got[1]
            cert = Certificate(names[j], "hi" if s > 0 else "lo", value, w, proof)
            if self._verified(cert):
                ends[key] = cert
                return True
            return False

        # an end whose best witness has not moved since its last attempt would fail again
        stale = [key for key in keys if self.tried.get(key) == (self.best[key][0], radii)]
        fresh = [key for key in keys if self.tried.get(key) != (self.best[key][0], radii)]
        for key in fresh:
            self.tried[key] = (self.best[key][0], radii)
        todo = [key for key in fresh if not (self.outer[key[1]][key[0]] == self.best[key][0]
                                             and attempt(key, self.paths.proof(*key),
                                                         self.best[key][0]))]
        for hops in radii:
            if not todo:
                break
            proved = self._relax_batch(todo, hops)
            left = []
            for key in todo:
                proof, _ = proved.get(key, (None, None))
                if proof is not None and attempt(key, proof[0], proof[1]):
                    self.local += 1
                else:
                    left.append(key)
            todo = left
        return stale + todo

    def _spread_rounds(self, keys: list[EndKey], ends: dict[EndKey, Certificate | None],
                       ) -> list[EndKey]:
        """Witnesses for ends that summed objectives never reach: far-apart ones at once.

        Ends whose neighbourhoods do not meet hardly trade off against each other,
        so one run pushing a spread-out set of them reaches each, and local
        relaxations prove them; returns the ends that still fail.
        """
        failed: list[EndKey] = []
        pending = list(keys)
        while pending:
            blocked: set[int] = set()
            picks: list[EndKey] = []
            for key in pending:
                if key[0] not in blocked:
                    picks.append(key)
                    blocked.update(self._hood(key[0], 2))
            chosen = set(picks)
            pending = [key for key in pending if key not in chosen]
            cost = np.zeros(self.n)
            for j, s in picks:
                cost[j] = -s
            y = self._solve(cost)
            if y is not None:
                self._absorb(y, picks)
            failed += self._prove_best(picks, ends, _HOPS)
        return failed

    def _global_rounds(self, keys: list[EndKey]) -> dict[EndKey, Certificate | None]:
        """The remaining ends by LPs of the whole system, one end per component per run.

        The objective is separable across components, so each run's dual, restricted
        to a component, proves that component's end, and its point is the witness.
        """
        out: dict[EndKey, Certificate | None] = {}
        pending: dict[int, list[EndKey]] = {}
        for key in keys:
            pending.setdefault(int(self.labels[key[0]]), []).append(key)
        while pending:
            picks = [todo.pop() for todo in pending.values()]
            pending = {c: t for c, t in pending.items() if t}
            cost = np.zeros(self.n)
            for j, s in picks:
                cost[j] = -s
            x = self._solve(cost)
            duals = None
            if x is not None:
                sol = self.h.getSolution()
                duals = (np.asarray(sol.row_dual), np.asarray(sol.col_dual))
            for key in picks:
                out[key] = self._global_end(key, x, duals)
        return out

    def _global_end(self, key: EndKey, x: Floats | None,
                    duals: tuple[Floats, Floats] | None) -> Certificate | None:
        j, s = key
        comp = int(self.labels[j])
        if x is not None and duals is not None:
            proof = self._proof(self._support(comp, *duals), j, s)
            if proof is not None:
                steps, value = proof
                name = self.system.variables[j]
                end: End = "hi" if s > 0 else "lo"
                best, w = self.best[key]
                # the best witness often attains it already (only its proof was missing:
                # 401 of 415 such ends on the recording scene): no new exact point then
                if best == value:
                    cert = Certificate(name, end, value, w, steps)
                    if self._verified(cert):
                        return cert
                got = self._exactify(x, (j, value))
                if got is not None:
                    cert = Certificate(name, end, value, got[1], steps)
                    if self._verified(cert):
                        return cert
        return self._simplex_end(key, self.comp_cols[comp])

    def _support(self, comp: int, row_dual: Floats, col_dual: Floats,
                 ) -> list[tuple[Any, Fraction]]:
        """A global LP's dual restricted to one component, as signed multipliers."""
        rows = [int(k) for k in self.low.rows]
        row_dual = np.where(self.labels[self.low.indices[self.low.indptr[:-1]]] == comp,
                            row_dual, 0.0)
        col_dual = np.where(self.labels == comp, col_dual, 0.0)
        return dual_support(rows, range(self.n), row_dual, col_dual)

    # --- local LPs -------------------------------------------------------------------------

    def _hood(self, j: int, hops: int) -> list[int]:
        """The variables within ``hops`` rows of ``j`` (sorted)."""
        hood = {j}
        frontier = {j}
        for _ in range(hops):
            nxt = set().union(*(self.adjacent[u] for u in frontier)) - hood
            if not nxt:
                break
            hood |= nxt
            frontier = nxt
        return sorted(hood)

    def _lp(self, cols: list[int], rows: list[int], col_lo: Floats, col_hi: Floats,
            shift: Floats | None = None, cost: Floats | None = None) -> Any:
        """A HiGHS model of ``rows`` over ``cols`` (other columns' parts: ``shift``)."""
        low = self.low
        local = np.full(self.n, -1, dtype=np.int64)
        local[cols] = np.arange(len(cols))
        picked = self.low_row[np.asarray(rows, dtype=np.int64)]
        ptr, idx, val = _highs.take_rows(low.indptr, low.indices, low.data, picked)
        keep = local[idx] >= 0
        counts = np.add.reduceat(keep.astype(np.int64), ptr[:-1]) if len(idx) else \
            np.zeros(len(rows), dtype=np.int64)
        new_ptr = np.zeros(len(rows) + 1, dtype=np.int64)
        np.cumsum(counts, out=new_ptr[1:])
        d = np.zeros(len(rows)) if shift is None else shift
        h = _highs.new_highs()
        _highs.pass_model(h, col_lo, col_hi, new_ptr, local[idx[keep]], val[keep],
                          low.row_lo[picked] - d, low.row_hi[picked] - d, cost)
        return h

    def _relax_batch(self, keys: list[EndKey], hops: int,
                     ) -> dict[EndKey, tuple[tuple[tuple[ProofStep, ...], Fraction] | None,
                                             float | None]]:
        """Local relaxations of many ends in one LP: each a block over its neighbourhood.

        The objective is separable over the blocks, so one run optimises every end
        and each block's dual proves its own: returns each end's exact proof (None
        when its dual did not make one) and its float optimum. Blocks whose columns
        are not all bounded (an unbounded block would spoil the run) go one by one.

        The blocks are built for all ends at once, as sorted ``(end, column)`` and
        ``(end, row)`` pairs (each block: its neighbourhood's columns in increasing
        order, the rows wholly inside it in system order), and the duals are read
        back the same way: the LP is the one block-by-block construction would make.
        """
        out: dict[EndKey, tuple[tuple[tuple[ProofStep, ...], Fraction] | None, float | None]] = {}
        if not keys:
            return out
        seeds = np.fromiter((j for j, _ in keys), dtype=np.int64, count=len(keys))
        owner, col = self._incidence.grow(seeds, hops)
        # consecutive ends in LPs of about _BLOCK_COLUMNS columns each
        cuts = [0]
        filled = 0
        for e, size in enumerate(np.bincount(owner, minlength=len(keys)).tolist()):
            if e > cuts[-1] and filled + size > _BLOCK_COLUMNS:
                cuts.append(e)
                filled = 0
            filled += size
        cuts.append(len(keys))
        at = np.searchsorted(owner, cuts).tolist()
        for a, b, p, r in zip(cuts[:-1], cuts[1:], at[:-1], at[1:], strict=True):
            out.update(self._relax_blocks(keys[a:b], seeds[a:b], owner[p:r] - a, col[p:r]))
        return out

    def _relax_blocks(self, keys: list[EndKey], seeds: Ints, owner: Ints, col: Ints,
                      ) -> dict[EndKey, tuple[tuple[tuple[ProofStep, ...], Fraction] | None,
                                              float | None]]:
        """:meth:`_relax_batch` for ends whose neighbourhoods are the sorted pairs
        ``(owner, col)`` (``owner`` indexes ``keys``): one LP."""
        out: dict[EndKey, tuple[tuple[tuple[ProofStep, ...], Fraction] | None, float | None]] = {}
        low = self.low
        lo, hi = self.col_lo[col], self.col_hi[col]
        unbounded = np.bincount(owner[~(np.isfinite(lo) & np.isfinite(hi))],
                                minlength=len(keys)) > 0
        for e in np.flatnonzero(unbounded).tolist():  # one by one, as before
            cols_e = col[owner == e].tolist()
            got = self._relaxation(keys[e], cols_e)
            if isinstance(got, tuple):
                out[keys[e]] = ((got[0], got[1]), None)
        if unbounded.all():
            return out
        keep_col = ~unbounded[owner]
        owner, col, lo, hi = owner[keep_col], col[keep_col], lo[keep_col], hi[keep_col]
        blocks = self._incidence.blocks(owner, col)
        row_owner, row_low = blocks.owner, blocks.rows
        cost = np.zeros(len(col))
        live = np.flatnonzero(~unbounded)
        seed_at = blocks.column_of(live, seeds[live])
        cost[seed_at] = -np.fromiter((keys[e][1] for e in live.tolist()), dtype=np.float64,
                                     count=len(live))
        h = _highs.new_highs()
        _highs.pass_model(h, lo, hi, blocks.ptr, blocks.index, low.data[blocks.entry],
                          low.row_lo[row_low], low.row_hi[row_low], cost)
        if _highs.run(h) != "optimal":  # cannot happen with bounded blocks; never trust it
            for e in live.tolist():
                got = self._relaxation(keys[e], col[owner == e].tolist())
                if isinstance(got, tuple):
                    out[keys[e]] = ((got[0], got[1]), None)
            return out
        sol = h.getSolution()
        row_dual = np.asarray(sol.row_dual)
        col_dual = np.asarray(sol.col_dual)
        col_value = np.asarray(sol.col_value)
        # the duals as signed multipliers (dual_support, for all blocks at once)
        r_nz = np.flatnonzero(np.abs(row_dual) > _DUAL)
        c_nz = np.flatnonzero(np.abs(col_dual) > _DUAL)
        r_lam = _rationalize(-row_dual[r_nz])
        c_lam = _rationalize(-col_dual[c_nz])
        r_items = low.rows[row_low[r_nz]].tolist()
        c_items = col[c_nz].tolist()
        r_cut = [*np.searchsorted(row_owner[r_nz], live).tolist(), len(r_nz)]
        c_cut = [*np.searchsorted(owner[c_nz], live).tolist(), len(c_nz)]
        values = col_value[seed_at].tolist()
        for b, e in enumerate(live.tolist()):
            support: list[tuple[Any, Fraction]] = [
                (int(r_items[t]), r_lam[t]) for t in range(r_cut[b], r_cut[b + 1])]
            support += [(("col", c_items[t]), c_lam[t]) for t in range(c_cut[b], c_cut[b + 1])]
            out[keys[e]] = (self._proof(support, *keys[e]), float(values[b]))
        return out

    def _relaxation(self, key: EndKey, cols: list[int],
                    ) -> tuple[tuple[ProofStep, ...], Fraction, Floats] | str | None:
        """Optimise the end over the rows inside ``cols``, the border within proven bounds.

        Returns the exact proof, its value and the float point (on the whole
        index range), ``"unbounded"``, or None when no exact proof came out.
        """
        j, s = key
        inside = set(cols)
        rows = [k for k in self._rows_touching(cols)
                if all(i in inside for i, _ in self.system.rows[k].terms)]
        idx = np.asarray(cols)
        cost = np.zeros(len(cols))
        cost[cols.index(j)] = -s
        h = self._lp(cols, rows, self.col_lo[idx], self.col_hi[idx], cost=cost)
        status = _highs.run(h)
        if status == "unbounded":
            return "unbounded"
        if status != "optimal":
            return None
        sol = h.getSolution()
        x = np.zeros(self.n)
        x[idx] = sol.col_value
        support = dual_support(rows, cols, np.asarray(sol.row_dual), np.asarray(sol.col_dual))
        proof = self._proof(support, j, s)
        if proof is None:
            return None
        return proof[0], proof[1], x

    # --- proofs ----------------------------------------------------------------------------

    def _pseudo(self, item: Any) -> tuple[dict[int, Fraction], Fraction | None, Fraction | None]:
        """Terms and bounds of a support item: a row index, or ``("col", i)`` (its outer box)."""
        if isinstance(item, tuple):
            i = item[1]
            return {i: Fraction(1)}, self.outer[-1][i], self.outer[1][i]
        row = self.system.rows[item]
        return dict(row.terms), row.lo, row.hi

    def _proof(self, support: list[tuple[Any, Fraction]], j: int, s: int,
               ) -> tuple[tuple[ProofStep, ...], Fraction] | None:
        """A proof from signed multipliers (``lambda = m * side``) over support items.

        The rationalised float duals are tried first; when they do not combine to
        ``s * x_j`` exactly, the multipliers are solved exactly over the same items.
        """
        found = self._combine(support, j, s)
        if found is not None:
            return found
        eqs: dict[int, dict[int, Fraction]] = {}
        for n_item, (item, _) in enumerate(support):
            for i, c in self._pseudo(item)[0].items():
                eqs.setdefault(i, {})[n_item] = c
        order = sorted(set(eqs) | {j})
        lam = solve([eqs.get(i, {}) for i in order],
                    [Fraction(s) if i == j else Fraction(0) for i in order],
                    {k: v for k, (_, v) in enumerate(support)})
        if lam is None:
            return None
        return self._combine([(item, lam.get(k, Fraction(0)))
                              for k, (item, _) in enumerate(support)], j, s)

    def _combine(self, support: list[tuple[Any, Fraction]], j: int, s: int,
                 ) -> tuple[tuple[ProofStep, ...], Fraction] | None:
        """The proof of signed multipliers over support items, if they combine to ``s*x_j``
        exactly (outer bounds expanded into their shortest paths only then).

        The combination is computed in ``QQ`` (flint's ``fmpq``) over the checker's
        converted rows: the same exact sums as in ``Fraction``, a few times faster.
        """
        ex = self.exact
        make = ex.QQ.dtype
        rows = self.system.rows
        combo: dict[int, Any] = {}
        total = make(0)
        used = [(item, lam) for item, lam in support if lam]
        for item, lam in used:
            m = make(lam.numerator, lam.denominator)
            up = lam > 0
            if isinstance(item, tuple):  # an outer bound of one variable
                i = item[1]
                bound = self.outer[1 if up else -1][i]
                if bound is None:
                    return None
                total += m * make(bound.numerator, bound.denominator)
                got = combo.get(i)
                combo[i] = m if got is None else got + m
                continue
            row = rows[item]
            if (row.hi if up else row.lo) is None:
                return None
            total += m * (ex.hi[item] if up else ex.lo[item])
            for i, c in ex.terms(item):
                got = combo.get(i)
                combo[i] = m * c if got is None else got + m * c
        if any(c != 0 for i, c in combo.items() if i != j) or combo.get(j) != s:
            return None
        steps: list[ProofStep] = []
        for item, lam in used:
            if isinstance(item, tuple):  # an outer bound: its shortest path, scaled
                m = abs(lam)
                path = self.paths.proof(item[1], 1 if lam > 0 else -1)
                steps += path if m == 1 else [ProofStep(st.row, st.side, st.multiplier * m)
                                              for st in path]
            else:
                steps.append(ProofStep(rows[item], 1 if lam > 0 else -1, abs(lam)))
        value = total * s
        return merged(steps), Fraction(int(value.numerator), int(value.denominator))

    # --- the last resort: the exact rational simplex on one component ---------------------

    def _subsystem(self, cols: list[int]) -> tuple[LinearSystem, list[int]]:
        local = {j: i for i, j in enumerate(cols)}
        keep = sorted({k for j in cols for k in self.rows_of[j]}
                      | {k for k, r in enumerate(self.system.rows)
                         if len(r.terms) == 1 and r.terms[0][0] in local})
        rows = tuple(replace(self.system.rows[k],
                             terms=tuple((local[i], c) for i, c in self.system.rows[k].terms))
                     for k in keep)
        return LinearSystem(tuple(self.system.variables[j] for j in cols), rows), keep

    def _simplex(self, cols: list[int]) -> tuple[Any, list[int]]:
        from fesinc.backends.exact import Simplex, _Conflict

        sub, keep = self._subsystem(cols)
        simplex = Simplex(sub)
        try:
            simplex.feasible()
        except _Conflict:
            raise BackendFailedError(f"{self.backend}: HiGHS found a solution that the exact "
                                     "simplex refutes") from None
        return simplex, keep

    def _simplex_point(self, cols: list[int]) -> dict[int, Fraction]:
        simplex, _ = self._simplex(cols)
        return {j: simplex.beta[i] for i, j in enumerate(cols)}

    def _simplex_end(self, key: EndKey, cols: list[int]) -> Certificate | None:
        from fesinc.backends.exact import tableau_steps

        j, s = key
        self.fallbacks += 1
        simplex, keep = self._simplex(cols)
        v = cols.index(j)
        value = simplex.optimise(v, s)
        if value is None:
            return None
        steps = tableau_steps(self.system.rows, [(keep[k], c) for k, c in simplex.proof(v, s)])
        values = list(self.base_values)
        for i, col in enumerate(cols):
            values[col] = simplex.beta[i]
        cert = Certificate(self.system.variables[j], "hi" if s > 0 else "lo", value,
                           self._witness_of(values), steps)
        if not self._verified(cert):
            raise BackendFailedError(f"{self.backend}: the exact simplex's certificate of "
                                     f"{cert.variable} does not verify")
        return cert

    # --- the answer ------------------------------------------------------------------------

    def _assemble(self, ends: dict[EndKey, Certificate | None]) -> Certified:
        names = self.system.variables
        done = dict(ends)

        def cert_of(j: int, s: int) -> Certificate | None:
            if (j, s) in done:
                return done[(j, s)]
            p, k = self.parent[j], self.via[j]
            up = cert_of(p, s)
            cert = None
            if up is not None:
                row = self.system.rows[k]
                step = step_for(row, j, Fraction(s))
                assert step is not None and row.lo is not None  # an equality row
                # x_j - x_p = c on every solution: the parent's end shifted by c
                c = row.lo / next(a for i, a in row.terms if i == j)
                cert = Certificate(names[j], up.end, up.value + c, up.witness,
                                   merged((*up.proof, step)))
                if not self._verified(cert):
                    raise BackendFailedError(f"{self.backend}: the end of {names[j]} derived "
                                             f"from {names[p]} does not verify")
            done[(j, s)] = cert
            return cert

        bounds: Bounds = {}
        certs: Certs = {}
        for j in self.only:
            name = names[j]
            lo, hi = cert_of(j, -1), cert_of(j, 1)
            bounds[name] = (None if lo is None else lo.value, None if hi is None else hi.value)
            certs[name] = (lo, hi)
        return Certified(True, bounds, certs, self.local, self.fallbacks, self.checker)
