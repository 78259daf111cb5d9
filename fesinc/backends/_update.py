"""Certified domains after an edit, from the certificates before it (DESIGN.md, "reuse").

An edit that keeps the variables changes rows: some are *added*, the rows of some
origins are *removed* (a modified constraint is both). For every end before it:

* its **proof** stays valid unless it uses a removed origin — every other row it
  combines is still in the model, unchanged;
* its **witness** stays valid when it satisfies the added rows (it satisfied all
  the others). One that breaks them is *repaired* around the rows it breaks: the
  variables near them re-solved with the rest held at the witness and the ends it
  attains pinned; an end the repair cannot keep is open.

An end with both is unchanged. The open ones are certified on neighbourhoods of
the constraint graph: with the border held at a feasible base point the local
optimum is attained (*inner*); with the border inside its proven bounds it is a
valid bound (*outer*); where the two meet, the inner optimum's point is the
witness and the outer one's proof, its border bounds replaced by the border's own
proofs, is the proof. A neighbourhood that reaches the whole component has no
border, and inner and outer are one system. The same neighbourhoods show an edit
infeasible: the outer relaxation around the added rows has no solution (its Farkas
certificate names the candidate constraints, reduced by a deletion filter), or at
the whole component the component has none.

Every new or changed certificate is verified by the independent
:class:`~fesinc.checker.Checker` before it is returned.
"""

from __future__ import annotations

import gc
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, replace
from fractions import Fraction
from functools import partial

import numpy as np

from fesinc.backends import _highs
from fesinc.backends._certify import Certified, certify_domains
from fesinc.backends._highs import Bools, Floats, Ints
from fesinc.backends._lowering import derived
from fesinc.backends.base import Domains, deletion_filter
from fesinc.certificates import Certificate, ProofStep, Witness, merged
from fesinc.checker import Checker
from fesinc.errors import BackendFailedError
from fesinc.model.linear import LinearSystem, Row, Source

RADII: tuple[int | None, ...] = (1, 2, 4, 8, None)  # neighbourhood growth; None: the component
OPEN_RADII: tuple[int | None, ...] = (1, 8, None)  # the same, for the ends certified again
SNAPPED = (1e-6, 1e-9)  # a row this close (per unit of its coefficients) to an end is tight
EXACT_REFUTATION = 400  # rows up to which a conflict's Farkas certificate is found exactly
SMALL_COMPONENT = 1000  # variables: open ends in components this small are certified on them
NEAR_GROUPS = 4  # open ends' own witnesses tried as the inner border, up to this many

EndKey = tuple[int, int]  # (variable index, +1 upper / -1 lower)
Certs = dict[str, tuple[Certificate | None, Certificate | None]]


class _NoWitness(Exception):
    """The old domains have no certificate to start from (every end infinite)."""


class Refused(Exception):
    """The edited rows have no solution; ``conflict`` names an irreducible set of origins."""

    def __init__(self, conflict: tuple[str, ...]) -> None:
        super().__init__(", ".join(conflict))
        self.conflict = conflict


@dataclass(frozen=True)
class Edit:
    """What changed between two systems over the same variables."""

    added: tuple[Row, ...]
    removed: frozenset[str]  # origins with a row that is gone


def edit_between(old: LinearSystem, new: LinearSystem) -> Edit | None:
    """The rows ``new`` adds and the origins it drops (None: the variables differ).

    Rows are matched by identity first (a system edited in place keeps the row
    objects it did not change, :func:`fesinc.model.animation.recompile`), then by
    value within the origins that differ."""
    if old.variables != new.variables:
        return None
    old_ids = {id(r) for r in old.rows}
    new_ids = {id(r) for r in new.rows}
    gone = [r for r in old.rows if id(r) not in new_ids]
    fresh = [r for r in new.rows if id(r) not in old_ids]
    if not gone and not fresh:
        return Edit((), frozenset())
    origins = {r.origin for r in gone} | {r.origin for r in fresh}
    before = _by_origin(old, origins)
    after = _by_origin(new, origins)
    added: list[Row] = []
    removed: set[str] = set()
    for origin in origins:
        a, b = before.get(origin, []), after.get(origin, [])
        if any(r not in b for r in a):
            removed.add(origin)
        added += [r for r in b if r not in a]
    return Edit(tuple(added), frozenset(removed))


def _by_origin(system: LinearSystem, origins: set[str]) -> dict[str, list[Row]]:
    out: dict[str, list[Row]] = {}
    for row in system.rows:
        if row.origin in origins:
            out.setdefault(row.origin, []).append(row)
    return out


# --- the constraint graph ------------------------------------------------------------------------

def _gather(ptr: Ints, data: Ints, keys: Ints) -> Ints:
    """The entries ``data[ptr[k]:ptr[k + 1]]`` of every key, each once (sorted)."""
    lengths = ptr[keys + 1] - ptr[keys]
    starts = np.repeat(ptr[keys] - (np.cumsum(lengths) - lengths), lengths)
    return np.unique(data[starts + np.arange(int(lengths.sum()))])


class Graph:
    """Rows per variable and variables per row of one system, as index arrays (from its
    float lowering: built once per system, vectorised)."""

    def __init__(self, system: LinearSystem) -> None:
        csr = system.csr
        self.system = system
        self.row_ptr, self.row_vars = csr.indptr, csr.indices
        lengths = np.diff(csr.indptr)
        self.single = lengths == 1
        order = np.argsort(csr.indices, kind="stable")
        self.var_rows = np.repeat(np.arange(len(lengths), dtype=np.int64), lengths)[order]
        self.var_ptr = np.searchsorted(csr.indices[order],
                                       np.arange(len(system.variables) + 1))

    def rows_of(self, variables: Iterable[int]) -> Ints:
        """The rows with a variable in ``variables`` (sorted, each once)."""
        keys = np.fromiter(variables, dtype=np.int64)
        return _gather(self.var_ptr, self.var_rows, keys)

    def vars_of(self, rows: Ints) -> Ints:
        """The variables of ``rows`` (sorted, each once)."""
        return _gather(self.row_ptr, self.row_vars, rows)

    def hood(self, seeds: Iterable[int], radius: int | None) -> tuple[set[int], bool]:
        """Variables within ``radius`` row-hops of ``seeds``; True when that is their whole
        component (no row leaves it)."""
        inside = np.zeros(len(self.var_ptr) - 1, dtype=bool)
        frontier = np.unique(np.fromiter(seeds, dtype=np.int64))
        inside[frontier] = True
        hops = 0
        while len(frontier):
            reached = self.vars_of(_gather(self.var_ptr, self.var_rows, frontier))
            new = reached[~inside[reached]]
            if radius is not None and hops >= radius:
                return set(np.flatnonzero(inside).tolist()), not len(new)
            hops += 1
            inside[new] = True
            frontier = new
        return set(np.flatnonzero(inside).tolist()), True


def graph(system: LinearSystem) -> Graph:
    """The constraint graph of ``system`` (built once per system)."""
    return derived(system, "update-graph", lambda: Graph(system))


# --- neighbourhood systems -----------------------------------------------------------------------

@dataclass
class Local:
    """The rows around a ball of variables, renumbered, and where each came from.

    ``source[id(row)]``: the model row it renumbers, or — for a border bound of the
    outer system — the certificate that proves the bound.
    """

    system: LinearSystem
    source: dict[int, Row | Certificate]
    ball: set[int]
    border: list[int]


def local(g: Graph, ball: set[int], *, fixed: Mapping[int, Fraction] | None = None,
          proven: Mapping[EndKey, Certificate] | None = None) -> Local:
    """The rows touching ``ball``. Inner (``fixed``): the variables in ``fixed`` — the
    whole border and any pinned inside — held at those values. Outer (``proven``): the
    border bounded by its own bound rows and its proven ends."""
    system = g.system
    touching = g.rows_of(ball)
    border = sorted(set(g.vars_of(touching).tolist()) - ball)
    rows = touching.tolist()
    if proven is not None and border:
        around = g.rows_of(border)
        rows += around[g.single[around]].tolist()
    used = sorted(ball | set(border))
    at = {old: new for new, old in enumerate(used)}
    out: list[Row] = []
    source: dict[int, Row | Certificate] = {}
    for k in rows:
        row = system.rows[k]
        sub = Row(tuple((at[i], c) for i, c in row.terms), row.lo, row.hi, row.origin,
                  row.source, row.kind)
        out.append(sub)
        source[id(sub)] = row
    names = system.variables
    one = Fraction(1)
    for i in used if fixed is not None else ():
        if i in fixed:  # type: ignore[operator]
            x = fixed[i]  # type: ignore[index]
            out.append(Row(((at[i], one),), x, x, f"fixed:{names[i]}", Source.FIXED))
    for b in border if proven is not None else ():
        for s in (1, -1):
            cert = proven.get((b, s))  # type: ignore[union-attr]
            if cert is None:
                continue
            lo, hi = (None, cert.value) if s > 0 else (cert.value, None)
            bound = Row(((at[b], one),), lo, hi, f"bound:{names[b]}", Source.FIXED)
            out.append(bound)
            source[id(bound)] = cert
    return Local(LinearSystem(tuple(names[i] for i in used), tuple(out)), source, ball, border)


def global_proof(loc: Local, steps: Iterable[ProofStep]) -> tuple[ProofStep, ...]:
    """A local proof in the model's rows: renumbered rows back, border bounds replaced
    by their certificates' proofs, scaled."""
    out: list[ProofStep] = []
    for st in steps:
        src = loc.source[id(st.row)]
        if isinstance(src, Row):
            out.append(ProofStep(src, st.side, st.multiplier))
        else:
            out += [ProofStep(p.row, p.side, p.multiplier * st.multiplier) for p in src.proof]
    return merged(out)


# --- the update ----------------------------------------------------------------------------------

class _Update:
    """One update of certified domains across an edit (see the module docstring)."""

    def __init__(self, old: Domains, new: LinearSystem, edit: Edit, backend: str) -> None:
        assert old.certificates is not None
        self.old, self.new, self.edit, self.backend = old, new, edit, backend
        self.certs = old.certificates
        self.g = graph(new)
        self.index = new.index
        self.names = new.variables
        # the judge of every witness here: carried over, it re-reads the added rows only
        self.checker = old.checker.carried(new) if isinstance(old.checker, Checker) \
            else Checker(new)
        self.opened = 0  # ends recomputed (the rest carried over)
        self._lifts: dict[int, tuple[Witness, Witness]] = {}  # local witness id -> lifted
        self._start = 0  # the index in RADII where repairs start
        self._low: tuple[_highs.Lowered, Ints] | None = None
        self._witnesses: dict[int, tuple[Witness, list[EndKey]]] | None = None
        self._near: dict[EndKey, Witness] = {}  # an open end's witness, repaired
        self._full: dict[int, tuple[Witness, dict[str, Fraction]]] = {}
        # (ball, border values, pushes in the ball) -> the ball's repaired values (None:
        # no solution there)
        self._solved: dict[tuple[tuple[int, ...], tuple[Fraction, ...],
                                 tuple[tuple[int, int], ...]], dict[str, Fraction] | None] = {}

    # --- which ends still hold ---------------------------------------------------------------

    def proof_holds(self, cert: Certificate) -> bool:
        removed = self.edit.removed
        return not removed or all(st.row.origin not in removed for st in cert.proof)

    def old_ends(self) -> Iterator[tuple[EndKey, Certificate]]:
        """Every finite old end and its certificate."""
        for name, pair in self.certs.items():
            for s, cert in ((-1, pair[0]), (1, pair[1])):
                if cert is not None:
                    yield (self.index[name], s), cert

    def proven(self) -> dict[EndKey, Certificate]:
        """Every old end whose proof is still valid (a bound, if no longer the end)."""
        return {key: cert for key, cert in self.old_ends() if self.proof_holds(cert)}

    def holds(self, w: Witness) -> bool:
        """Is ``w`` a solution of the new system (by the checker)?"""
        return not self.checker.violations(w)

    # --- the base point ------------------------------------------------------------------------

    def base(self, proven: Mapping[EndKey, Certificate]) -> Witness:
        """An exact solution of the new system: a witness of the old certificates that
        still is one, else the first repaired around the rows it breaks;
        :class:`Refused` when the neighbourhoods show there is none."""
        first = None
        for w, _ in self._distinct().values():
            if self.holds(w):
                return w
            first = first or w
        if first is None:  # no finite end anywhere: any point of the rows will do
            raise _NoWitness
        repaired = self._repair(first, {}, proven)
        assert repaired is not None  # with ``proven``, _repair refuses or finds a point
        return repaired

    def _distinct(self) -> dict[int, tuple[Witness, list[EndKey]]]:
        """The old certificates' witnesses, each once in the certificates' order, with the
        ends each attains (read once per update)."""
        if self._witnesses is None:
            out: dict[int, tuple[Witness, list[EndKey]]] = {}
            for key, cert in self.old_ends():
                out.setdefault(id(cert.witness), (cert.witness, []))[1].append(key)
            self._witnesses = out
        return self._witnesses

    def _values(self, w: Witness) -> dict[str, Fraction]:
        """Every value of ``w`` (``w.full()``, its base's built once per update: the old
        witnesses are mostly derived from a few, and ``full`` rebuilds the chain)."""
        memo = self._full
        hit = memo.get(id(w))
        if hit is not None and hit[0] is w:
            return hit[1]
        out = dict(w.changes)
        if w.base is not None:  # the base kept too: the witnesses mostly share a few
            below = memo.get(id(w.base))
            if below is None or below[0] is not w.base:
                below = (w.base, w.base.full())
                memo[id(w.base)] = below
            out = {**below[1], **out}
        memo[id(w)] = (w, out)
        return out

    def _repair(self, w: Witness, keep: Mapping[int, int],
                proven: Mapping[EndKey, Certificate] | None) -> Witness | None:
        """``w`` re-solved on the smallest neighbourhood of the added rows it breaks that
        has a solution with its border held, pushing each variable of ``keep`` towards
        its side (+1 up, -1 down: where its end was); a witness derived from ``w``,
        verified. None: no neighbourhood has one. With ``proven``, an infeasible outer
        relaxation or component raises :class:`Refused` instead. The witnesses' repairs
        start at the radius the last of them needed (one edit's repairs need alike), one
        below it after a repair that needed no more than where it started (most need
        less than the few that reach far); the base point's starts at the smallest."""
        values = self._values(w)
        broken = np.array(sorted(self.checker.violations(w)), dtype=np.int64)
        seeds = self.g.vars_of(broken).tolist()
        first = self._start if proven is None else 0
        for at in range(first, len(RADII)):
            ball, whole = self.g.hood(seeds, RADII[at])
            found = self._solution(ball, keep, w, values)
            if found is not None:
                if proven is None:
                    self._start = max(0, at - 1) if at == first else at
                return found
            if proven is None:
                if whole:
                    return None
                continue
            if whole:
                raise Refused(self._conflict(local(self.g, ball, proven=proven)))
            outer = local(self.g, ball, proven=proven)
            if _highs.feasible_point(outer.system, {}) is None:
                raise Refused(self._conflict(outer))
        return None

    def _border(self, ball: set[int]) -> set[int]:
        return set(self.g.vars_of(self.g.rows_of(ball)).tolist()) - ball

    # --- refusals ------------------------------------------------------------------------------

    def _conflict(self, outer: Local) -> tuple[str, ...]:
        """An irreducible conflict: the origins of the relaxation's Farkas certificate (or
        HiGHS's IIS on a large one), border bounds standing for their proofs' origins,
        reduced by a deletion filter on the new system."""
        from fesinc.backends.lp import conflict as iis_conflict

        candidates: list[str] = []
        steps: Iterable[ProofStep] | None = None
        if len(outer.system.rows) <= EXACT_REFUTATION:
            from fesinc.backends.exact import refutation

            ref = refutation(outer.system)
            steps = ref.proof if ref is not None else None
        if steps is not None:
            candidates = [st.row.origin for st in global_proof(outer, steps)]
        else:
            origins = iis_conflict(outer.system)
            by_origin: dict[str, Row] = {}
            for row in outer.system.rows:
                by_origin.setdefault(row.origin, row)
            for o in origins:
                src = outer.source[id(by_origin[o])]
                candidates += [o] if isinstance(src, Row) else [p.row.origin for p in src.proof]
        pool = self.new.only(candidates)  # the trials' rows, cut from the model once

        def infeasible(trial: list[str]) -> list[str] | None:
            return trial if trial and _highs.feasible_point(pool.only(trial), {}) is None \
                else None

        found = deletion_filter(dict.fromkeys(candidates), infeasible)
        if not found or infeasible(list(found)) is None:
            raise BackendFailedError(f"{self.backend}: a refused edit's conflict is feasible")
        return found

    # --- witnesses -----------------------------------------------------------------------------

    def witnesses(self) -> dict[int, tuple[Witness, set[int]]]:
        """Each old witness made a solution of the new system (id -> the witness, the
        variables whose ends it no longer attains): kept when it still is one, else
        repaired around the added rows it breaks, keeping as many of its ends as one LP
        does (a witness derived from it: only the changed values are new)."""
        out: dict[int, tuple[Witness, set[int]]] = {}
        for key, (w, keys) in self._distinct().items():
            if self.holds(w):
                out[key] = (w, set())
                continue
            repaired = self._repair(w, dict(keys), None)
            assert repaired is not None  # the base repair found the system feasible
            lost = {j for j, _ in keys if self.names[j] in repaired.changes}
            out[key] = (repaired, lost)
        return out

    # --- the open ends -------------------------------------------------------------------------

    def certify_open(self, todo: set[EndKey], base: Witness,
                     proven: Mapping[EndKey, Certificate]) -> dict[EndKey, Certificate | None]:
        """Certificates (None: an infinite end) for the open ends: each end's proof from
        the outer relaxation of a neighbourhood, its witness from the same neighbourhood
        with the border held at the end's own repaired witness or ``base`` — grown until
        the two meet (at the component they are one system); ends in small components
        are certified on them at once."""
        done: dict[EndKey, Certificate | None] = {}
        radii = (None,) if todo and self._small_component(todo) else OPEN_RADII
        for radius in radii:
            if not todo:
                break
            self._round(todo, done, radius, base, proven)
        if todo:
            raise BackendFailedError(f"{self.backend}: open ends left after the component")
        return done

    def _small_component(self, todo: set[EndKey]) -> bool:
        """Are the open ends' components small enough (:data:`SMALL_COMPONENT`) to be
        certified whole at once? (Generated scene, 1000 CPs: an add's 38 open ends 0.12 s
        on their component of 810 variables against 0.08 s at radius 1 and 0.07 s on the
        component for the 2 it left, radius 8 settling none; an unfreeze's 82 ends 0.08
        against 0.10-0.13. On a long chain's component of 1450 variables radius 1 and 8
        settle them for about 0.8 of the component's cost.)"""
        return len(self.g.hood({j for j, _ in todo}, None)[0]) <= SMALL_COMPONENT

    def _round(self, todo: set[EndKey], done: dict[EndKey, Certificate | None],
               radius: int | None, base: Witness, proven: Mapping[EndKey, Certificate],
               ) -> None:
        """One neighbourhood radius: the outer relaxation's certificates where its witness
        is a solution, then those the inner systems' witnesses attain — the border held
        at each end's own witness, repaired (a point near its old optimum: where the end
        moved, it moved little), or at ``base`` for ends without one (or too many of
        them)."""
        ball, whole = self.g.hood({j for j, _ in todo}, radius)
        outer = local(self.g, ball, proven=proven)
        got_out = self._certified(outer.system, todo)
        self._close(todo, done, lambda key: self._from_outer(key, got_out.certificates,
                                                             outer, base))
        if not todo:
            return
        if whole:  # no border: the inner system is the outer one
            self._close(todo, done, lambda key: self._meet(key, got_out.certificates,
                                                           got_out.certificates, outer, base))
            return
        for point, keys in self._by_point(todo, base):
            at = self._values(point)
            inner = local(self.g, ball, fixed={b: at[self.names[b]] for b in outer.border})
            inner_certs = self._certified(inner.system, keys).certificates
            self._close(keys, done, partial(self._meet, inner=inner_certs,
                                            outer=got_out.certificates, loc=outer, base=point))
        todo.difference_update(done)

    def _by_point(self, todo: set[EndKey], base: Witness) -> list[tuple[Witness, set[EndKey]]]:
        """The open ends grouped by the point their inner system holds the border at:
        their own repaired witness, ``base`` for the others; all at ``base`` when that
        makes more than :data:`NEAR_GROUPS` groups (each group is one more system)."""
        groups: dict[int, tuple[Witness, set[EndKey]]] = {}
        for key in sorted(todo):
            point = self._near.get(key, base)
            groups.setdefault(id(point), (point, set()))[1].add(key)
        if len(groups) > NEAR_GROUPS:
            return [(base, set(todo))]
        return list(groups.values())

    def _certified(self, system: LinearSystem, todo: set[EndKey]) -> Certified:
        got = certify_domains(system, backend=self.backend,
                              only=sorted({self.names[j] for j, _ in todo}))
        if not got.feasible:
            raise BackendFailedError(f"{self.backend}: a neighbourhood of a feasible system "
                                     "has no solution")
        return got

    @staticmethod
    def _close(todo: set[EndKey], done: dict[EndKey, Certificate | None],
               attempt: Callable[[EndKey], Certificate | bool | None]) -> None:
        """Try every open end; those ``attempt`` settles (a certificate, or None for an
        infinite end) leave ``todo`` for ``done``."""
        for key in sorted(todo):
            cert = attempt(key)
            if cert is not False:
                done[key] = cert if isinstance(cert, Certificate) else None
                todo.discard(key)

    def _from_outer(self, key: EndKey, outer: Certs, loc: Local, base: Witness,
                    ) -> Certificate | bool:
        """The relaxation's own certificate when its witness, border included, is a
        solution of the whole system (then no inner system is needed)."""
        j, s = key
        name = self.names[j]
        cert = outer[name][1 if s > 0 else 0]
        if cert is None:
            return False
        w = self._lifted(cert.witness, loc, base, border=True)
        if not self.holds(w):
            return False
        return Certificate(name, "hi" if s > 0 else "lo", cert.value, w,
                           global_proof(loc, cert.proof))

    def _meet(self, key: EndKey, inner: Certs, outer: Certs, loc: Local, base: Witness,
              ) -> Certificate | bool | None:
        """The end's certificate when the inner and the outer end agree; None: infinite
        (unbounded with the border held, so unbounded); False: not yet."""
        j, s = key
        name = self.names[j]
        pick = 1 if s > 0 else 0
        a, b = inner[name][pick], outer[name][pick]
        if a is None:
            return None
        if b is None or a.value != b.value:
            return False
        return Certificate(name, "hi" if s > 0 else "lo", a.value,
                           self._lifted(a.witness, loc, base), global_proof(loc, b.proof))

    def _lifted(self, local_witness: Witness, loc: Local, base: Witness, *,
                border: bool = False) -> Witness:
        """A neighbourhood's witness as a witness of the system: ``base`` with the ball's
        values (and the border's, with ``border``); one per local witness (ends that
        share one share the lifted one)."""
        hit = self._lifts.get(id(local_witness))
        if hit is not None and hit[0] is local_witness:
            return hit[1]
        wit = local_witness.full()
        names = loc.system.variables if border else [self.names[i] for i in loc.ball]
        changes = {n: wit[n] for n in names if base[n] != wit[n]}
        lifted = Witness(changes, base)
        self._lifts[id(local_witness)] = (local_witness, lifted)
        return lifted

    def _solution(self, ball: set[int], push: Mapping[int, int], w: Witness,
                  values: Mapping[str, Fraction]) -> Witness | None:
        """:meth:`_solved_ball`, shared: the ball's values depend only on the ball, the
        border's values and the pushes inside the ball, and one edit's witnesses mostly
        agree on those (they differ elsewhere), so a repair found for one is reused for
        the others — each such witness still judged by the checker."""
        inside = tuple(sorted(ball))
        border = tuple(values[self.names[j]] for j in sorted(self._border(ball)))
        key = (inside, border, tuple(sorted((j, s) for j, s in push.items() if j in ball)))
        if key in self._solved:
            point = self._solved[key]
            if point is None:
                return None
            shared = _derived(w, values, point)
            if self.holds(shared):
                return shared
        found = self._solved_ball(ball, push, w, values)
        self._solved[key] = None if found is None else \
            {self.names[j]: found[self.names[j]] for j in inside}
        return found

    def _solved_ball(self, ball: set[int], push: Mapping[int, int], w: Witness,
                     values: Mapping[str, Fraction]) -> Witness | None:
        """``w`` with the ball's values from an optimum of its neighbourhood (the border
        held at ``values``, maximising ``sum(s * x)`` over ``push``): the simplest
        rationals near the float point when the checker accepts them, else the exact
        vertex; None when the neighbourhood has no solution."""
        from fesinc.backends._certify import _rationalize
        from fesinc.backends.lp import exact_witness

        found = self._float_optimum(ball, push, values)
        if found is None:
            return None
        cols, x = found
        names = [self.names[j] for j in cols]
        point = dict(zip(names, _rationalize(x), strict=True))
        quick = _derived(w, values, point)
        if self.holds(quick):
            return quick
        vertex = self._vertex(ball, cols, x, point, w, values)
        if vertex is not None:
            return vertex
        inner = local(self.g, ball, fixed={b: values[self.names[b]] for b in self._border(ball)})
        try:
            exact = exact_witness(inner.system, {}, x, backend=self.backend)
        except BackendFailedError:  # the vertex does not snap: the rational simplex's point
            from fesinc.backends.registry import get

            res = get("exact").feasible(inner.system)
            if res.witness is None:
                raise BackendFailedError(f"{self.backend}: HiGHS solved a neighbourhood that "
                                         "the exact simplex finds infeasible") from None
            exact = {n: Fraction(v) for n, v in res.witness.items()}
        return _derived(w, values, exact)

    def _vertex(self, ball: set[int], cols: Ints, x: Floats, point: dict[str, Fraction],
                w: Witness, values: Mapping[str, Fraction]) -> Witness | None:
        """The exact vertex behind the float optimum ``x`` (over ``cols``), found on the
        neighbourhood's rows alone: the rows touching ``ball`` that ``x`` nearly meets as
        equalities (and the border's held values) solved in rationals, the other
        unknowns kept at ``point``; the result as a witness derived from ``w`` when the
        checker accepts it (it checks the rows its changes touch), else None. Rows are
        tight within each of :data:`SNAPPED` in turn (a wide window can take a row that
        is only near its end: 7 of 971 repairs of a 4000-CP chain's add, which then fell
        to the exact simplex, 36 of 50 profiled s)."""
        csr = self.new.csr
        rows = self.g.rows_of(ball)
        at = np.full(len(self.names), -1, dtype=np.int64)
        at[cols] = np.arange(len(cols))
        ptr, idx, data = _highs.take_rows(csr.indptr, csr.indices, csr.data, rows)
        where = at[idx]
        if np.any(where < 0):  # a row reaching past the optimum's columns: not this system
            return None
        owner = np.repeat(np.arange(len(rows)), np.diff(ptr))
        act = np.bincount(owner, weights=data * x[where], minlength=len(rows))
        size = np.maximum(1.0, np.bincount(owner, weights=np.abs(data), minlength=len(rows)))
        lo, hi = csr.lo[rows], csr.hi[rows]
        for snapped in SNAPPED:
            near = snapped * size
            tight_lo = np.abs(act - lo) <= near
            tight_hi = ~tight_lo & (np.abs(act - hi) <= near)
            found = self._tight_solved(ball, cols, rows, tight_lo, tight_hi, point, w, values)
            if found is not None:
                return found
        return None

    def _tight_solved(self, ball: set[int], cols: Ints, rows: Ints, tight_lo: Bools,
                      tight_hi: Bools, point: dict[str, Fraction], w: Witness,
                      values: Mapping[str, Fraction]) -> Witness | None:
        """The rows marked tight (at their lower or upper end) and the border's held
        values solved in rationals, the other unknowns at ``point``; a witness derived
        from ``w`` when the checker accepts it, else None."""
        from fesinc.linalg import solve

        system_rows = self.new.rows
        eqs: list[dict[int, Fraction]] = []
        rhs: list[Fraction] = []
        for k, low_end in zip(rows[tight_lo | tight_hi].tolist(),
                              tight_lo[tight_lo | tight_hi].tolist(), strict=True):
            row = system_rows[k]
            end = row.lo if low_end else row.hi
            assert end is not None
            eqs.append(dict(row.terms))
            rhs.append(end)
        one = Fraction(1)
        for j in cols.tolist():
            if j not in ball:  # the border, held
                eqs.append({j: one})
                rhs.append(values[self.names[j]])
        default = {j: point[self.names[j]] for j in cols.tolist()}
        solved = solve(eqs, rhs, default)
        if solved is None:
            return None
        exact = {self.names[j]: v for j, v in solved.items() if j in ball}
        found = _derived(w, values, {**{self.names[j]: point[self.names[j]]
                                        for j in cols.tolist() if j in ball}, **exact})
        return found if self.holds(found) else None

    def _float_optimum(self, ball: set[int], push: Mapping[int, int],
                       values: Mapping[str, Fraction]) -> tuple[Ints, Floats] | None:
        """The float optimum of the rows around ``ball`` with the border held (columns
        and the point, sorted by variable), cut straight from the system's float
        lowering; None when HiGHS finds no solution."""
        low, lowered_row = self._lowered()
        inside = np.array(sorted(ball), dtype=np.int64)
        rows = lowered_row[self.g.rows_of(inside.tolist())]
        rows = rows[rows >= 0]  # the rows of two or more terms (the others: column bounds)
        ptr, idx, data = _highs.take_rows(low.indptr, low.indices, low.data, rows)
        cols = np.union1d(idx, inside)
        lo, hi = low.col_lo[cols].copy(), low.col_hi[cols].copy()
        border = ~np.isin(cols, inside)
        held = np.array([float(values[self.names[j]]) for j in cols[border].tolist()])
        lo[border], hi[border] = held, held
        if np.any(lo > hi + _highs.FEASIBILITY_TOLERANCE):
            return None
        cost = np.zeros(len(cols))
        for j, side in push.items():
            if j in ball:
                cost[int(np.searchsorted(cols, j))] = -side
        h = _highs.new_highs()
        _highs.pass_model(h, lo, hi, ptr, np.searchsorted(cols, idx), data, low.row_lo[rows],
                          low.row_hi[rows], cost)
        if _highs.run(h, doubt=("unbounded",)) != "optimal":
            return None
        return cols, _highs.values(h)

    def _lowered(self) -> tuple[_highs.Lowered, Ints]:
        """The new system in floats (built once per update), and each system row's row in
        it (-1: a one-term row, read as column bounds)."""
        if self._low is None:
            low = _highs.lower(self.new, {})
            at = np.full(len(self.new.rows), -1, dtype=np.int64)
            at[low.rows] = np.arange(len(low.rows))
            self._low = (low, at)
        return self._low

    # --- the whole ---------------------------------------------------------------------------

    def run(self) -> Domains:
        proven = self.proven()
        base = self.base(proven)
        kept = self.witnesses()
        todo: set[EndKey] = set()
        certs: Certs = {}
        fresh: list[Certificate] = []  # new proofs: verified whole
        rebased: list[Certificate] = []  # the same proof, another witness: the witness verified
        for name, (lo, hi) in self.old.bounds.items():
            j = self.index[name]
            pair: list[Certificate | None] = [None, None]
            for pick, s, value in ((0, -1, lo), (1, 1, hi)):
                cert = self.certs.get(name, (None, None))[pick]
                if cert is None:
                    if value is not None or self.edit.added:
                        todo.add((j, s))
                    continue
                w, lost = kept[id(cert.witness)]
                if j in lost or (j, s) not in proven:
                    todo.add((j, s))
                    self._near[(j, s)] = w
                    continue
                if w is not cert.witness:
                    cert = Certificate(cert.variable, cert.end, cert.value, w, cert.proof)
                    rebased.append(cert)
                pair[pick] = cert
            certs[name] = (pair[0], pair[1])
        self.opened = len(todo)
        for (j, s), cert in self.certify_open(todo, base, proven).items():
            name = self.names[j]
            lo_c, hi_c = certs[name]
            certs[name] = (cert, hi_c) if s < 0 else (lo_c, cert)
            if cert is not None:
                fresh.append(cert)
        for cert in fresh:
            self.checker.verify(cert)
        for cert in rebased:
            problem = self.checker.witness_problem(cert.witness)
            if problem is None and cert.witness[cert.variable] != cert.value:
                problem = f"it has {cert.variable} = {cert.witness[cert.variable]}"
            if problem is not None:
                raise BackendFailedError(f"{self.backend}: the carried-over witness of "
                                         f"{cert.variable} {cert.end} fails: {problem}")
        bounds = {name: (None if lo is None else lo.value, None if hi is None else hi.value)
                  for name, (lo, hi) in certs.items()}
        return replace(self.old, bounds=bounds, certificates=certs, checker=self.checker)


def _derived(w: Witness, values: Mapping[str, Fraction], point: Mapping[str, Fraction],
             ) -> Witness:
    """``point`` as a witness derived from ``w`` (whose values are ``values``)."""
    return Witness({n: x for n, x in point.items() if values[n] != x}, w)


def updated_domains(old: Domains, new: LinearSystem, edit: Edit, *,
                    backend: str) -> Domains | None:
    """The certified domains of ``new``, carried over from ``old`` (certified domains of
    the system before ``edit``, see the module docstring); None when they cannot be
    (no certificates). Raises :class:`Refused` when ``new`` has no solution.

    Parameters
    ----------
    old
        Certified domains of the system before the edit.
    new
        The system after it (the same variables).
    edit
        What changed (:func:`edit_between`).
    backend
        The backend's name, for the domains and the errors.

    Returns
    -------
    Domains or None
        Certified domains of ``new``, every new certificate verified.
    """
    if old.certificates is None or not old.feasible:
        return None
    if not edit.added and not edit.removed:
        return old
    collecting = gc.isenabled()
    gc.disable()  # an update makes many small objects and frees few: a full collection over
    # the model's Fractions (certificates, checker) came every few hundred repairs
    try:
        return _Update(old, new, edit, backend).run()
    except _NoWitness:
        return None
    finally:
        if collecting:
            gc.enable()


__all__ = ["Edit", "Refused", "edit_between", "updated_domains"]
