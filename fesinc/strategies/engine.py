"""The strategy engine: re-solve an animation variable by variable, through any backend.

The engine's meaning is the paper's: take the next unassigned variable in the
strategy's order, get its domain under the assignments made so far, choose a value
by the strategy's value choice, assign, repeat; frozen (and pinned) variables keep
their values. What it does to stay fast is invisible in the result:

* **shortcut** — with a value choice that keeps feasible previous values
  (``closest``), when the previous values of all remaining variables are feasible
  together with the assignment so far (checked exactly), they are all kept;
* **witness** — the engine keeps one exact solution ``W`` (``witness``; the values
  placed or tentative: ``tentative``, the known bounds: ``bounds``) of the assignment so far
  that differs from the previous animation only near the rows it broke (found by
  asking the backend about a small neighbourhood with the rest fixed, growing it
  until it answers). A choice made on a superset of the domain (the session's
  cached domains, or the rows' own bounds) is the true choice as soon as the points
  it depends on are attainable — and ``W`` proves that for most variables without a
  solver call;
* **local domains** — otherwise the domain is bracketed on a neighbourhood: its rows
  with the border fixed to ``W`` give attainable (inner) bounds, with the border free
  inside its known bounds they give valid (outer) bounds; when they agree the end is
  exact. The neighbourhood grows until they do (at worst: the whole component, which
  is exact by definition). The outer bounds may come from ``interval`` (bounds
  propagation, cheap; any superset serves); the backend itself is never asked about
  an infeasible system on this path (explaining infeasibility is what costs).

* **local simplex** — a drag (targets, ``closest``, a backend whose domains are exact,
  the previous animation a solution) asks no backend at all: each question is answered
  in rationals by :class:`~fesinc.strategies._tableau.LocalSimplex`, a simplex over the
  rows around the variables asked about, grown only where an optimum's proof leans on a
  variable still free.

A backend with *outer* domains cannot prove anything attainable: the engine
chooses on its (local) outer bounds and checks the choice with a witness; with no
witness to fall back on it may dead-end, which raises
:class:`~fesinc.errors.DeadEndError` naming the variable and the backend. Float
backends answer within a tolerance: a value they allow that fails the exact check
is nudged towards ``W`` (which is exact) until it passes. Every result is checked
exactly with :func:`~fesinc.model.linear.evaluate` before it is returned.
"""

from __future__ import annotations

import heapq
import random
import weakref
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
from typing import NoReturn

from fesinc.api import backend_for
from fesinc.backends._lowering import derived, row_bound
from fesinc.backends.base import Backend, DomainKind, Domains, Status
from fesinc.errors import BackendFailedError, DeadEndError, InconsistentError
from fesinc.model.animation import Model, Strategy
from fesinc.model.linear import LinearSystem, Row, Source, evaluate
from fesinc.model.numbers import fraction_text, simplest_between
from fesinc.strategies._tableau import LocalSimplex, QRow
from fesinc.strategies.orders import carry_order, order_keys
from fesinc.strategies.registry import ValueChoice, get_order, get_value
from fesinc.strategies.values import clamp

Bounds = tuple[Fraction, Fraction]
RADII: tuple[int | None, ...] = (1, 2, 4, 8, 16, None)  # neighbourhood growth; None: all
BOUNDER = "interval"  # the default outer bounder of neighbourhoods (bounds propagation)
OUTER_RADIUS = 3  # neighbourhood of an outer backend's local domains
SETTLE_ROUNDS = 4  # growth rounds of a group put back to its tentative values
SETTLE_SIZE = 24  # and its largest size
PUSH_SIZE = 32  # the most variables a push may move, and rows it may mend
INF = float("inf")
FLOAT_MARGIN = 1e-9  # relative: far beyond a row's rounding error in doubles
LOCAL_SIMPLEX = True  # drags on the local simplex (off: the neighbourhood walk, as tests compare)


@dataclass(frozen=True)
class Solution:
    """The engine's answer: the re-solved model and the variables it moved.

    ``changed`` lists the variables whose value differs from the input model's,
    pinned ones included.
    """

    model: Model
    changed: tuple[str, ...]


class _Graph:
    """Rows per variable and variables per row of one system (built once per system)."""

    def __init__(self, system: LinearSystem) -> None:
        self.row_vars: list[tuple[int, ...]] = [tuple(i for i, _ in r.terms) for r in system.rows]
        self.var_rows: list[list[int]] = [[] for _ in system.variables]
        for k, vs in enumerate(self.row_vars):
            for i in vs:
                self.var_rows[i].append(k)
        # bounds implied by single-variable rows: a superset of every domain
        lo: list[Fraction | None] = [None] * len(system.variables)
        hi: list[Fraction | None] = [None] * len(system.variables)
        for r in system.rows:
            if len(r.terms) != 1:
                continue
            i, c = r.terms[0]
            a, b = row_bound(c, r.lo, r.hi)
            if a is not None and (lo[i] is None or a > lo[i]):  # type: ignore[operator]
                lo[i] = a
            if b is not None and (hi[i] is None or b < hi[i]):  # type: ignore[operator]
                hi[i] = b
        self.lo = lo
        self.hi = hi
        self.start: tuple[Callable[[], object], list[Bounds]] | None = None
        # the rows in floats, for a first look at a row's value (exact only near an end)
        self.float_rows = [(tuple((i, float(c)) for i, c in r.terms),
                            -INF if r.lo is None else float(r.lo),
                            INF if r.hi is None else float(r.hi),
                            1.0 + sum(abs(float(e)) for e in (r.lo, r.hi) if e is not None))
                           for r in system.rows]
        self.qrows: dict[int, QRow] = {}  # rows in fmpq, as local simplexes read them
        # the rows in integers, for the exact look: coefficients as numerator/denominator
        self.int_rows = [(tuple((i, c.numerator, c.denominator) for i, c in r.terms),
                          None if r.lo is None else (r.lo.numerator, r.lo.denominator),
                          None if r.hi is None else (r.hi.numerator, r.hi.denominator))
                         for r in system.rows]


def _exactly_broken(row: tuple[tuple[tuple[int, int, int], ...], tuple[int, int] | None,
                               tuple[int, int] | None], x: list[Fraction]) -> bool:
    """Whether the values ``x`` break the row, in integers: its sum as one numerator over a
    positive denominator, compared with the ends by cross-multiplying (exact, and about
    ten times faster than summing ``Fraction`` objects)."""
    terms, lo, hi = row
    n, d = 0, 1
    for i, cn, cd in terms:
        xi = x[i]
        tn, td = cn * xi.numerator, cd * xi.denominator
        n, d = n * td + tn * d, d * td
    return (lo is not None and n * lo[1] < lo[0] * d) or \
        (hi is not None and n * hi[1] > hi[0] * d)


def _graph(system: LinearSystem) -> _Graph:
    return derived(system, "engine", lambda: _Graph(system))


def _bounder(bounder: str | Backend | None, backend: Backend) -> Backend:
    """The backend for outer bounds of neighbourhoods: ``bounder`` (a name or an instance)
    when registered and available, else ``backend`` itself (any superset serves)."""
    from fesinc.backends import registry

    if bounder is None or isinstance(bounder, Backend) or bounder == backend.name:
        return bounder if isinstance(bounder, Backend) else backend
    try:
        return registry.get(bounder)
    except (LookupError, ImportError):
        return backend


def exact_backends(system: LinearSystem) -> list[str]:
    """Available backends whose domains are exact (or lattice) on ``system``.

    Parameters
    ----------
    system
        A compiled linear system.

    Returns
    -------
    list of str
        Backend names, in registry order, that accept ``system`` and whose domains on
        it are not merely outer.
    """
    from fesinc.backends import registry

    accepting = set(registry.accepting(system))
    return [r.name for r in registry.registrations()
            if r.name in accepting and r.capabilities.kind_for(system) is not DomainKind.OUTER]


class _Placement:
    """The assignment being built: the previous animation, what is placed (frozen,
    pinned, the targets, the walk's choices) and the tentative values of the rest (their
    previous ones), with the rows the tentative values break.

    The walk over the order may place variables by passing them: every variable whose
    order key is below ``upto`` is placed at its tentative value.
    """

    def __init__(self, model: Model, pins: Mapping[str, Fraction]) -> None:
        self.system = system = model.system
        self.graph = _graph(system)
        self.names = system.variables
        self.index = system.index
        self.previous: list[Fraction] = derived(model, "values", lambda: [
            x for c in model.control_points for x in (c.t, c.v)])
        self.tentative = list(self.previous)
        self.placed: dict[int, Fraction] = {}
        for name in model.frozen_variables:
            i = self.index[name]
            self.placed[i] = self.previous[i]
        for name, x in pins.items():
            i = self.index[name]
            self.placed[i] = self.tentative[i] = x
        self.pins = {self.index[n] for n in pins}
        self.keys: list[tuple[object, ...]] = []
        self.upto: tuple[object, ...] | None = None
        self.violated: set[int] = set()

    def free(self, i: int) -> bool:
        """Not placed yet (neither fixed nor passed by the walk)."""
        return i not in self.placed and (self.upto is None or self.keys[i] >= self.upto)

    def broken(self, r: int, x: list[Fraction]) -> bool:
        """Row ``r`` is violated by the values ``x`` (exactly: in floats when the value
        lies clearly inside or outside, far beyond their rounding, else in rationals)."""
        terms, lo, hi, size = self.graph.float_rows[r]
        value = 0.0
        for i, c in terms:
            term = c * float(x[i])
            value += term
            size += abs(term)
        margin = FLOAT_MARGIN * size
        if value < lo - margin or value > hi + margin:
            return True
        if lo + margin < value < hi - margin:
            return False
        return _exactly_broken(self.graph.int_rows[r], x)

    def place(self, i: int, x: Fraction) -> None:
        """Place ``i`` at ``x``, keeping the broken rows up to date."""
        self.placed[i] = x
        T = self.tentative
        if T[i] != x:
            T[i] = x
            for r in self.graph.var_rows[i]:
                if self.broken(r, T):
                    self.violated.add(r)
                else:
                    self.violated.discard(r)

    def put(self, i: int, x: Fraction) -> None:
        """Place ``i`` at ``x`` without following the broken rows (a walk whose values
        are proven feasible; the final check reads the rows)."""
        self.placed[i] = self.tentative[i] = x

    def changed(self) -> list[int]:
        """The variables whose tentative value differs from the previous one (only a
        placed one's can)."""
        T, prev = self.tentative, self.previous
        return sorted(i for i in self.placed if T[i] is not prev[i] and T[i] != prev[i])


class _Neighbourhood:
    """Balls of free variables (row hops in the constraint graph) and their local systems:
    the rows touching a ball, with its border fixed (inner) or bounded (outer)."""

    def __init__(self, placement: _Placement) -> None:
        self.placement = placement
        self.graph = placement.graph

    def ball(self, seeds: Iterable[int], radius: int | None) -> tuple[set[int], bool]:
        """Free variables within ``radius`` row-hops of ``seeds``; True when that is all
        that is reachable (the neighbourhood is the seeds' whole component)."""
        free = self.placement.free
        var_rows, row_vars = self.graph.var_rows, self.graph.row_vars
        ball = {i for i in seeds if free(i)}
        frontier = list(ball)
        hops = 0
        while frontier:
            if radius is not None and hops >= radius:
                return ball, False
            hops += 1
            nxt = []
            for v in frontier:
                for r in var_rows[v]:
                    for u in row_vars[r]:
                        if u not in ball and free(u):
                            ball.add(u)
                            nxt.append(u)
            frontier = nxt
        return ball, True

    def inner(self, ball: set[int], values: list[Fraction]
              ) -> tuple[LinearSystem, dict[str, Fraction]]:
        """The rows touching ``ball``, the other variables in them fixed to ``values``."""
        rows, _, border = self._rows(ball)
        names = self.placement.names
        return rows, {names[i]: values[i] for i in border}

    def outer(self, ball: set[int], bounds: list[Bounds]) -> LinearSystem:
        """The rows touching ``ball``, the other variables in them bounded by ``bounds``
        (placed ones: at their values)."""
        rows, used, border = self._rows(ball)
        p = self.placement
        local = {old: new for new, old in enumerate(used)}
        one = Fraction(1)
        extra = []
        for i in border:
            lo, hi = bounds[i] if p.free(i) else (p.tentative[i], p.tentative[i])
            extra.append(Row(((local[i], one),), lo, hi, f"bound:{p.names[i]}", Source.FIXED))
        return LinearSystem(rows.variables, (*rows.rows, *extra))

    def _rows(self, ball: set[int]) -> tuple[LinearSystem, list[int], list[int]]:
        graph, system = self.graph, self.placement.system
        rows = sorted({r for v in ball for r in graph.var_rows[v]})
        used = sorted({i for r in rows for i in graph.row_vars[r]} | ball)
        local = {old: new for new, old in enumerate(used)}
        out = []
        for r in rows:
            row = system.rows[r]
            out.append(Row(tuple((local[i], c) for i, c in row.terms), row.lo, row.hi,
                           row.origin, row.source, row.kind))
        names = self.placement.names
        return (LinearSystem(tuple(names[i] for i in used), tuple(out)), used,
                [i for i in used if i not in ball])


class _DomainOracle:
    """Bounds of each variable under the assignment so far: a known superset to start
    from (the given domains, the rows' own bounds), narrowed on neighbourhoods (inner
    bounds attainable, outer ones valid) until a value choice on them is exact."""

    def __init__(self, placement: _Placement, hood: _Neighbourhood, backend: Backend,
                 bounder: str | Backend | None, domains: Domains | None) -> None:
        self.placement = placement
        self.hood = hood
        self.backend = backend
        self.bounder_spec = bounder
        self.tol = backend.capabilities.tolerance
        self.bounds = self._start(domains)
        self.fresh: set[int] = set()  # whose bounds the backend gave under the assignment
        # the given domains are exact for the assignment as it starts (frozen values only)
        self.exact = (not placement.pins and domains is not None and domains.feasible
                      and domains.kind is DomainKind.EXACT)

    def _start(self, domains: Domains | None) -> list[Bounds]:
        """Bounds to start from: the rows' own single-variable bounds, narrowed by known
        exact or outer domains (cached: a session passes the same domains every drag)."""
        p = self.placement
        use = (domains is not None and not domains.refuted
               and domains.kind is not DomainKind.LATTICE)
        key = domains if use else None
        cached = p.graph.start
        if cached is not None and cached[0]() is key:
            out = list(cached[1])
        else:
            out = []
            bounds = domains.bounds if use and domains is not None else {}
            for i, name in enumerate(p.names):
                glo, ghi = p.graph.lo[i], p.graph.hi[i]
                # every variable has finite single-variable rows (time, value range)
                lo = glo if glo is not None else Fraction(0)
                hi = ghi if ghi is not None else lo
                if name in bounds:
                    dlo, dhi = bounds[name]
                    lo = lo if dlo is None else max(lo, dlo)
                    hi = hi if dhi is None else min(hi, dhi)
                out.append((lo, hi) if lo <= hi else (hi, hi))
            p.graph.start = (weakref.ref(key) if key is not None else lambda: None, list(out))
        for i, x in p.placed.items():
            out[i] = (x, x)
        return out

    def place(self, i: int, x: Fraction) -> None:
        """``i`` is placed at ``x``: its bounds are the point, the others' no longer fresh."""
        self.bounds[i] = (x, x)
        self.fresh = set()
        self.exact = False

    def ask(self, system: LinearSystem, fixed: Mapping[str, Fraction],
            backend: Backend | None = None) -> Domains | None:
        """The backend's domains of a local system (None when it failed)."""
        try:
            return (backend or self.backend).domains(system, fixed)
        except BackendFailedError:
            return None

    @cached_property
    def bounder(self) -> Backend:
        """The outer bounder, looked up when first asked for (a drag may never ask)."""
        return _bounder(self.bounder_spec, self.backend)

    def ask_outer(self, system: LinearSystem) -> Domains | None:
        """Outer bounds of a local system: any superset serves, so the bounder answers
        (bounds propagation: a fraction of an LP's cost)."""
        return self.ask(system, {}, self.bounder)

    def ends(self, d: Domains, i: int) -> Bounds:
        """``i``'s ends in ``d``, its known bounds where ``d`` has none."""
        lo, hi = d.bounds[self.placement.names[i]]
        dlo, dhi = self.bounds[i]
        return (dlo if lo is None else lo, dhi if hi is None else hi)

    def tighten(self, ball: Iterable[int], d: Domains, *, outer: bool = False) -> None:
        """Narrow the ball's bounds by valid (``outer``, or exact) domains ``d``; outer
        ends widened by their tolerance (a float propagation's end may fall just inside)."""
        slack = d.tolerance if outer else Fraction(0)
        for v in ball:
            lo, hi = self.ends(d, v)
            dlo, dhi = self.bounds[v]
            nlo, nhi = max(lo - slack, dlo), min(hi + slack, dhi)
            if nlo <= nhi:
                self.bounds[v] = (nlo, nhi)

    def narrowed(self, i: int) -> Bounds:
        """``i``'s bounds narrowed by each of its rows, the row's other variables in
        their bounds (placed ones at their values): one exact step of propagation."""
        p = self.placement
        lo, hi = self.bounds[i]
        for r in p.graph.var_rows[i]:
            row = p.system.rows[r]
            low = high = Fraction(0)  # the range of the row's other terms
            c = Fraction(0)
            for j, cj in row.terms:
                if j == i:
                    c = cj
                    continue
                a, b = self.bounds[j] if p.free(j) else (p.tentative[j], p.tentative[j])
                low, high = (low + cj * a, high + cj * b) if cj > 0 else \
                    (low + cj * b, high + cj * a)
            below, above = row_bound(c, None if row.lo is None else row.lo - high,
                                     None if row.hi is None else row.hi - low)
            lo = lo if below is None else max(lo, below)
            hi = hi if above is None else min(hi, above)
        if lo > hi:
            return self.bounds[i]  # known bounds a float backend gave, crossed: as they were
        self.bounds[i] = (lo, hi)
        return lo, hi

    def refine(self, i: int, prev: Fraction, choice: ValueChoice,
               witnesses: _Witnesses) -> tuple[Bounds, int | None]:
        """Bounds of ``i`` on which ``choice`` is exact (exact backends), from inner/outer
        neighbourhood domains grown until they agree; and the radius that settled it."""
        W = witnesses.current
        assert W is not None
        for radius in RADII:
            ball, whole = self.hood.ball((i,), radius)
            if not whole:
                outer = self.ask_outer(self.hood.outer(ball, self.bounds))
                if outer is not None and not outer.refuted:
                    self.tighten(ball, outer, outer=True)
                lo, hi = self.bounds[i]
                if all(witnesses.cheap(i, x) for x in choice.needs(lo, hi, prev)):
                    return (lo, hi), radius  # attainable points of a superset: exact
            inner_sys, fixed = self.hood.inner(ball, W)
            if self.backend.capabilities.kind_for(inner_sys) is DomainKind.OUTER:
                break
            inner = self.ask(inner_sys, fixed)
            if inner is None or not inner.feasible:
                # W solves this system exactly: a float backend lost it (a degenerate
                # point domain, crossed bounds). The witness's value is attainable.
                return (W[i], W[i]), None
            ilo, ihi = self.ends(inner, i)
            if whole:
                self.tighten(ball, inner)
                return (ilo, ihi), radius
            for ask in (False, True):
                if ask:  # the same ball's LP relaxation: tighter than propagation
                    outer = self.ask(self.hood.outer(ball, self.bounds), {})
                    if outer is None or outer.refuted:
                        break
                    self.tighten(ball, outer, outer=True)
                lo, hi = self.bounds[i]
                needs = choice.needs(lo, hi, prev)
                if all(ilo - self.tol <= x <= ihi + self.tol for x in needs):
                    return (max(lo, ilo), min(hi, ihi)), radius
        return self.component(i, W), None

    def outer_local(self, i: int) -> Bounds:
        """Outer bounds of ``i`` from its neighbourhood with the border inside its known
        bounds (an outer backend: any superset is as good a domain as it gives; the
        witness then decides what is attainable)."""
        ball, _ = self.hood.ball((i,), OUTER_RADIUS)
        d = self.ask_outer(self.hood.outer(ball, self.bounds))
        if d is not None and not d.refuted:
            self.tighten(ball, d)
        return self.bounds[i]

    def component(self, i: int, W: list[Fraction] | None) -> Bounds:
        """The backend's domains of ``i``'s whole component under the assignment so far."""
        if i not in self.fresh:
            ball, _ = self.hood.ball((i,), None)
            system, fixed = self.hood.inner(ball, self.placement.tentative)
            d = self.ask(system, fixed)
            if (d is None or d.refuted) and W is not None:
                return (W[i], W[i])  # the backend lost what W proves feasible
            if d is None or d.refuted:
                _dead_end(self.backend, self.placement.system, self.placement.names[i],
                          "its domain is empty given the values chosen so far")
            for v in ball:
                self.bounds[v] = self.ends(d, v)
            self.fresh = ball
        return self.bounds[i]


class _Witnesses:
    """One exact solution ``current`` (W) of the assignment so far, kept near the
    tentative values: it proves values attainable without a solver call where it can
    (W itself, or W with a small group moved back), and asks the backend about a
    neighbourhood (the rest fixed to W) where it cannot.

    ``moved`` is told the variables where W changed (the walk follows them).
    """

    def __init__(self, placement: _Placement, hood: _Neighbourhood, oracle: _DomainOracle,
                 backend: Backend) -> None:
        self.placement = placement
        self.hood = hood
        self.oracle = oracle
        self.backend = backend
        self.tol = backend.capabilities.tolerance
        self.exact_kind = backend.capabilities.kind_for(placement.system) is not DomainKind.OUTER
        self.current: list[Fraction] | None = None
        self.written: set[int] = set()  # where W may differ from the tentative values
        self.on_move: Callable[[Iterable[int]], None] = lambda where: None

    def solved(self, system: LinearSystem, fixed: Mapping[str, Fraction], ball: set[int],
               base: list[Fraction]) -> list[Fraction] | None:
        """``base`` with the ball's values from a backend witness, exactly checked."""
        try:
            res = self.backend.feasible(system, fixed)
        except BackendFailedError:
            return None
        if res.status is not Status.FEASIBLE or res.witness is None:
            return None
        p = self.placement
        W = list(base)
        for i in ball:
            W[i] = Fraction(res.witness[p.names[i]])
        for name, x in fixed.items():
            W[p.index[name]] = x
        if evaluate(system, {n: W[p.index[n]] for n in system.variables}):
            return None
        return W

    def initial(self) -> list[Fraction] | None:
        """An exact solution of the assignment so far near the tentative values."""
        p = self.placement
        if not p.violated:
            return list(p.tentative)
        seeds: set[int] = set()
        for r in p.violated:
            seeds.update(i for i in p.graph.row_vars[r] if p.free(i))
        for radius in (2, 8, None):
            ball, whole = self.hood.ball(seeds, radius)
            system, fixed = self.hood.inner(ball, p.tentative)
            W = self.solved(system, fixed, ball, p.tentative)
            if W is not None or whole:
                self.written.update(ball)
                return W
        return None

    def cheap(self, i: int, x: Fraction) -> bool:
        """Is ``x`` attainable for ``i`` by what is known, without a solver call?

        ``W`` with ``i = x``, and the variables of the rows that breaks put back to their
        tentative values (a group: synchronised times move together), or else pushed
        just far enough to mend them (a chain: an order row's neighbour), checked exactly.
        """
        W = self.current
        if W is None:
            return False
        return W[i] == x or self._settle(W, i, x) or self._push(W, i, x)

    def _settle(self, W: list[Fraction], i: int, x: Fraction) -> bool:
        """Set ``W[i] = x`` and pull the free variables of the rows that breaks back to
        their tentative values, growing the group while that helps; keep the change
        when every row holds (exactly), undo it otherwise."""
        p = self.placement
        T, broken_by, graph = p.tentative, p.broken, p.graph
        old = {i: W[i]}
        W[i] = x
        broken = {r for r in graph.var_rows[i] if broken_by(r, W)}
        for _ in range(SETTLE_ROUNDS):
            if not broken:
                break
            grow = {u for r in broken for u in graph.row_vars[r]
                    if u not in old and p.free(u) and W[u] != T[u]}
            if not grow or len(old) + len(grow) > SETTLE_SIZE:
                break
            for u in grow:
                old[u] = W[u]
                W[u] = T[u]
            touched = broken | {r for u in grow for r in graph.var_rows[u]}
            broken = {r for r in touched if broken_by(r, W)}
        if not broken:
            self.moved(old)
            return True
        for v, y in old.items():
            W[v] = y
        return False

    def _push(self, W: list[Fraction], i: int, x: Fraction) -> bool:
        """Set ``W[i] = x`` and mend every row that breaks by moving one of its other free
        variables (not the one whose move broke it; one not moved yet if it can) just
        onto the row's violated end, as a drag pushes its neighbours; keep the change when
        every row of the moved ones holds (exactly), then put back what can go back; undo
        it otherwise (a push of more than ``PUSH_SIZE`` variables or steps)."""
        p = self.placement
        graph, rows = p.graph, p.system.rows
        old = {i: W[i]}
        W[i] = x
        queue = deque((r, i) for r in graph.var_rows[i])
        steps = 0
        while queue:
            r, cause = queue.popleft()
            if not p.broken(r, W):
                continue
            row = rows[r]
            movable = [u for u in graph.row_vars[r] if u not in (i, cause) and p.free(u)]
            u = next((u for u in movable if u not in old), movable[0] if movable else None)
            steps += 1
            if u is None or steps > PUSH_SIZE or (u not in old and len(old) >= PUSH_SIZE):
                break
            value = row.value(W)
            end = row.lo if row.lo is not None and value < row.lo else row.hi
            assert end is not None
            old.setdefault(u, W[u])
            W[u] += (end - value) / dict(row.terms)[u]
            queue.extend((q, u) for q in graph.var_rows[u] if q != r)
        else:
            if not any(p.broken(r, W) for v in old for r in graph.var_rows[v]):
                self._pull_back(W, old, i)
                self.moved(old)
                return True
        for v, y in old.items():
            W[v] = y
        return False

    def attain(self, i: int, x: Fraction, radius: int | None = None,
               inside: bool = False) -> bool:
        """Prove ``x`` attainable for ``i`` under the assignment so far, updating ``W``.

        The backend sees the rows around ``i`` and those ``x`` breaks, the rest fixed
        to ``W``: first their domains (the system is feasible, so no infeasibility — and
        no costly explanation — is ever asked for), then, when ``x`` lies inside, a
        witness with ``i = x``. ``inside``: a caller's ``refine`` showed ``x`` inside at
        ``radius`` already.
        """
        if self.cheap(i, x):
            return True
        W = self.current
        if W is None:
            return False
        p = self.placement
        seeds = {i}
        if not inside:
            old, W[i] = W[i], x
            for r in p.graph.var_rows[i]:
                if p.broken(r, W):
                    seeds.update(v for v in p.graph.row_vars[r] if p.free(v))
            W[i] = old
        radii = RADII[RADII.index(radius):] if inside else (0, *RADII)
        for rad in radii:
            ball, whole = self.hood.ball(seeds, rad)
            system, fixed = self.hood.inner(ball, W)
            if self.exact_kind and not inside:
                d = self.oracle.ask(system, fixed)
                if d is None or not d.feasible:
                    return False
                lo, hi = self.oracle.ends(d, i)
                if not lo - self.tol <= x <= hi + self.tol:
                    if whole:
                        return False
                    continue
            fixed[p.names[i]] = x
            ball.discard(i)
            found = self.solved(system, fixed, ball, W)
            if found is not None:
                self._pull_back(found, ball, i)
                self.current = found
                self.moved((*ball, i))
                return True
            if whole or (self.exact_kind and not inside):
                return False
            inside = False  # a float end: let the domains decide on a larger neighbourhood
        return False

    def _pull_back(self, W: list[Fraction], ball: Iterable[int], hold: int) -> None:
        """Put the witness's variables back to their tentative values where that keeps
        every row (a solver's vertex moves more than it must); ``hold`` stays.

        All at once, then the variables of every row that breaks go back to the
        witness's values, until no row breaks (at worst: the witness itself).
        """
        p = self.placement
        T, graph = p.tentative, p.graph
        mine = {v: W[v] for v in ball if v != hold and W[v] != T[v]}
        for v in mine:
            W[v] = T[v]
        touched = {r for v in mine for r in graph.var_rows[v]}
        while touched:
            broken = {r for r in touched if p.broken(r, W)}
            back = {u for r in broken for u in graph.row_vars[r]
                    if u in mine and W[u] != mine[u]}
            for u in back:
                W[u] = mine[u]
            touched = broken | {r for u in back for r in graph.var_rows[u]}
            if not back:
                break

    def moved(self, where: Iterable[int]) -> None:
        """``W`` changed at ``where`` (the walk is told)."""
        where = tuple(where)
        self.written.update(where)
        self.on_move(where)

    def nudge(self, i: int, x: Fraction) -> Fraction:
        """A value the backend allowed that does not check exactly (a float end, an outer
        domain): move it towards ``W[i]``, which is exact, until it checks."""
        assert self.current is not None
        w = self.current[i]
        for frac in (Fraction(1, 10**6), Fraction(1, 1000), Fraction(1, 2)):
            a, b = sorted((x + (w - x) * frac / 2, x + (w - x) * frac))
            y = simplest_between(a, b)
            if self.attain(i, y):
                return y
        return w


def _dead_end(backend: Backend, system: LinearSystem, name: str, why: str) -> NoReturn:
    """Raise for a variable left without a value: the backend's fault when its domains
    are exact, else the dead end an outer backend can lead to."""
    b = backend.name
    if backend.capabilities.kind_for(system) is not DomainKind.OUTER:
        raise BackendFailedError(f"backend '{b}' allowed values that leave no solution at "
                                 f"{name} ({why}); its answers do not check exactly")
    exact = ", ".join(exact_backends(system)) or "an exact backend"
    raise DeadEndError(f"dead end at {name}: {why}; backend '{b}' gives outer domains "
                       f"here, which do not promise a solution — use {exact}",
                       variable=name, backend=b)


class _Walk:
    """One re-solve: the targets placed first, then the strategy's order walked (each
    variable at its value choice on bounds the oracle makes exact, proven attainable by
    the witnesses), then the exact check of every row that changed."""

    def __init__(self, model: Model, strategy: Strategy, backend: Backend,
                 bounder: str | Backend | None,
                 pins: Mapping[str, Fraction], targets: Mapping[str, Fraction],
                 domains: Domains | None, suspects: Iterable[str] | None) -> None:
        self.model = model
        self.strategy = strategy
        self.choice: ValueChoice = get_value(strategy.value)
        if isinstance(strategy.order, str):
            get_order(strategy.order)  # unknown names fail before any work
        self.backend = backend
        self.placement = p = _Placement(model, pins)
        self.hood = _Neighbourhood(p)
        self.oracle = _DomainOracle(p, self.hood, backend, bounder, domains)
        self.witnesses = _Witnesses(p, self.hood, self.oracle, backend)
        self.targets = {p.index[n]: x for n, x in targets.items() if p.index[n] not in p.placed}
        if suspects is None:
            rows: Iterable[int] = range(len(p.system.rows))
        else:
            rows = {r for n in (*suspects, *pins, *targets) for r in p.graph.var_rows[p.index[n]]}
        p.violated = {r for r in rows if p.broken(r, p.tentative)}
        self.checked = set(p.violated)
        self.heap: list[tuple[tuple[object, ...], int]] | None = None

    def run(self) -> Solution:
        p = self.placement
        for r in p.violated:
            if all(not p.free(i) for i in p.graph.row_vars[r]):
                row = p.system.rows[r]
                pinned = [f"fixed:{p.names[i]}" for i in p.graph.row_vars[r] if i in p.pins]
                raise InconsistentError(f"the fixed and frozen values break {row.origin}",
                                        conflict=[row.origin, *pinned])
        keeps = self.choice.keeps_previous
        if LOCAL_SIMPLEX and keeps and not p.violated and self.targets and \
                self.backend.capabilities.kind_for(p.system) is DomainKind.EXACT:
            self._walk_tableau()
        elif self.targets or not (keeps and not p.violated):
            self.witnesses.current = self.witnesses.initial()
            if self.witnesses.current is None and self.witnesses.exact_kind:
                self._no_witness()
            rng = random.Random(self.strategy.seed)
            closest = get_value("closest")
            for i, x in self.targets.items():
                self.assign(i, self.pick(i, rng, closest, x))
            p.keys = order_keys(self.model, self.strategy.order)
            if keeps and self.witnesses.current is not None:
                self._walk_changes(rng)
            else:
                self._walk_all(rng)
        return self.finish()

    def assign(self, i: int, x: Fraction) -> None:
        self.placement.place(i, x)
        self.oracle.place(i, x)

    def pick(self, i: int, rng: random.Random, choice: ValueChoice,
             prev: Fraction) -> Fraction:
        """``i``'s value by ``choice`` on bounds that make it exact, proven attainable."""
        oracle, witnesses = self.oracle, self.witnesses
        lo, hi = oracle.bounds[i] if oracle.exact else oracle.narrowed(i)
        W = witnesses.current
        radius: int | None = None
        if not oracle.exact and not all(witnesses.cheap(i, x)
                                        for x in choice.needs(lo, hi, prev)):
            if witnesses.exact_kind and W is not None:
                (lo, hi), radius = oracle.refine(i, prev, choice, witnesses)
            elif W is not None:
                lo, hi = oracle.outer_local(i)
            else:
                lo, hi = oracle.component(i, W)
        x = choice.choose(lo, hi, prev, rng)
        W = witnesses.current
        if W is not None and witnesses.tol and x in (lo, hi) and abs(x - W[i]) <= witnesses.tol:
            x = W[i]  # a float end: the same value to the backend, and exact
        if W is None:
            return x  # no witness (an outer backend): carry on unproven, the final check decides
        if witnesses.attain(i, x, radius, inside=radius is not None and witnesses.exact_kind):
            return x
        return witnesses.nudge(i, x)

    def _walk_all(self, rng: random.Random) -> None:
        """Every free variable in the strategy's order gets its value by the choice."""
        p = self.placement
        keeps = self.choice.keeps_previous
        for i in sorted(range(len(p.names)), key=p.keys.__getitem__):
            if not p.free(i):
                continue
            if keeps and not p.violated:
                break  # the shortcut: every remaining previous value is kept
            self.assign(i, self.pick(i, rng, self.choice, p.previous[i]))

    def _walk_changes(self, rng: random.Random) -> None:
        """The walk of a choice that keeps a feasible previous value (``closest``), visiting
        only the variables where ``W`` differs from the previous animation, in order.

        Any other free variable ``i`` has ``W[i] == prev[i]`` when its turn comes: its
        previous value is attainable, so the choice keeps it and nothing changes (``W``
        only changes at free variables, after the ones placed). Such a variable is placed
        by the walk passing it (``upto``): it is fixed for the neighbourhoods after it.
        """
        p, oracle = self.placement, self.oracle
        W = self.witnesses.current
        assert W is not None
        prev, keys = p.previous, p.keys
        self.heap = [(keys[i], i) for i in self.witnesses.written
                     if W[i] is not prev[i] and W[i] != prev[i] and p.free(i)]
        heapq.heapify(self.heap)
        self.witnesses.on_move = self._witness_moved
        if oracle.exact:  # exact for the assignment so far: until the walk places one
            first = min((keys[i] for i in range(len(keys)) if p.free(i)), default=None)
        while self.heap and p.violated:
            key, i = heapq.heappop(self.heap)
            W = self.witnesses.current
            assert W is not None
            if not p.free(i) or W[i] == prev[i]:
                continue
            if oracle.exact and key != first:
                oracle.exact = False  # the walk placed the variables before it
            p.upto = key
            self.assign(i, self.pick(i, rng, self.choice, prev[i]))
        self.heap = None

    def _walk_tableau(self) -> None:
        """The ``closest`` walk from a solution (the previous animation) on an exact local
        simplex: each target, then each variable where the simplex's solution differs
        from the previous animation, in order, at the point of its domain (under the ones
        placed and passed) nearest to its wanted value; the rest keep theirs."""
        p = self.placement
        graph, prev = p.graph, p.previous
        tab = LocalSimplex(p.system, graph.var_rows, graph.row_vars, (graph.lo, graph.hi),
                           p.tentative, p.free, graph.qrows)
        exact = self.oracle.exact  # the given domains: exact for the first target only
        T = p.tentative
        for i, x in self.targets.items():
            if exact:
                x = clamp(x, *self.oracle.bounds[i])
                exact = False
            old, T[i] = T[i], x
            if i in tab.local or any(p.broken(r, T) for r in graph.var_rows[i]):
                T[i] = old  # the rest must move: the simplex finds how far it can go
                x = tab.closest(i, x)
                p.put(i, x)
                tab.hold(i)  # placed, then held: its column leaves the tableau
            else:
                p.put(i, x)
        p.keys = keys = order_keys(self.model, self.strategy.order)
        loose = {g for g in tab.ball if p.free(g)}
        queued = {g for g in loose if tab.moved(g)}
        heap = [(keys[g], g) for g in queued]
        heapq.heapify(heap)
        while heap:
            key, i = heapq.heappop(heap)
            queued.discard(i)
            if not p.free(i) or not tab.moved(i):
                continue
            p.upto = key
            for g in [g for g in loose if not p.free(g)]:  # passed at their previous values
                tab.hold(g)
                loose.discard(g)
            p.put(i, tab.closest(i, prev[i]))
            tab.hold(i)
            loose.discard(i)
            loose.update(g for g in tab.ball if g not in loose and p.free(g))
            for g in loose:
                if g not in queued and tab.moved(g):
                    queued.add(g)
                    heapq.heappush(heap, (keys[g], g))

    def _witness_moved(self, where: Iterable[int]) -> None:
        """``W`` changed at ``where``: the walk visits the free ones that now differ."""
        W, p = self.witnesses.current, self.placement
        if self.heap is None or W is None:
            return
        for v in where:
            if W[v] != p.previous[v] and p.free(v):
                heapq.heappush(self.heap, (p.keys[v], v))

    def _no_witness(self) -> None:
        p = self.placement
        fixed = {p.names[i]: x for i, x in p.placed.items()}
        res = self.backend.feasible(p.system, fixed)
        if res.status is Status.INFEASIBLE:
            raise InconsistentError("the constraints with the frozen and fixed values are "
                                    "inconsistent", conflict=res.conflict)
        if res.witness is not None:
            W = [Fraction(res.witness[n]) for n in p.names]
            if not evaluate(p.system, dict(zip(p.names, W, strict=True))):
                self.witnesses.current = W
                self.witnesses.written.update(range(len(W)))

    def finish(self) -> Solution:
        """The exact check of every row a changed variable is in; the new model."""
        p = self.placement
        changed = p.changed()
        rows = set(self.checked)
        for i in changed:
            rows.update(p.graph.var_rows[i])
        if any(p.broken(r, p.tentative) for r in rows):
            self._broken_result(sorted(rows))
        names = [p.names[i] for i in changed]
        new = self.model.with_assignment({p.names[i]: p.tentative[i] for i in changed},
                                         keep_system=True)
        if new is not self.model:
            carry_order(self.model, new, self.strategy.order,
                        {n.rpartition(".")[0] for n in names})
            values = list(p.previous)
            for i in changed:
                values[i] = p.tentative[i]
            derived(new, "values", lambda: values)
        return Solution(new, tuple(names))

    def _broken_result(self, rows: list[int]) -> NoReturn:
        p = self.placement
        sub = LinearSystem(p.system.variables, tuple(p.system.rows[r] for r in rows))
        worst = evaluate(sub, dict(zip(p.names, p.tentative, strict=True)))[0]
        row = next(r for r in rows if p.system.rows[r].origin == worst.origin)
        culprits = [i for i in p.graph.row_vars[row] if i not in p.pins] or \
            list(p.graph.row_vars[row])
        _dead_end(self.backend, p.system, p.names[culprits[-1]],
                  f"{worst.origin} is broken by {fraction_text(worst.amount)}")


def resolve(model: Model, strategy: Strategy | None = None,
            backend: str | Backend | None = None, *, fixed: Mapping[str, Fraction] | None = None,
            targets: Mapping[str, Fraction] | None = None, domains: Domains | None = None,
            suspects: Iterable[str] | None = None,
            bounder: str | Backend | None = BOUNDER) -> Solution:
    """Re-solve ``model`` by ``strategy`` (default: the model's own) with ``fixed`` pinned.

    ``targets``: variables to place first, in the given order, each at the point of
    its domain (under the ones placed before) closest to the value given — a drag:
    a value outside its domain is clamped to the nearest end. They then stay fixed
    while the rest is re-solved.

    ``domains``: known domains of ``model`` (with its freezes, without ``fixed``) from
    an exact or outer backend, which the engine uses as bounds to start from.
    ``suspects``: the caller's promise that the previous animation satisfies every row
    not touching these variables (the session passes the moved ones), so only those
    rows need checking up front.

    Parameters
    ----------
    model
        The model; its freezes hold.
    strategy
        The order and value choice (``None``: the model's own).
    backend
        A backend name, an instance, or ``None`` for the configured one.
    fixed
        Variables pinned at values for this re-solve.
    targets
        Variables to place first, as near as their domains allow to these values.
    domains
        Known domains of ``model`` to start from.
    suspects
        The only variables whose rows may be violated by the input animation.
    bounder
        The backend (a name or an instance) that gives outer bounds of neighbourhoods;
        ``interval`` by default (bounds propagation); ``None`` or an unavailable one:
        ``backend`` itself.

    Returns
    -------
    Solution
        The re-solved model (checked exactly) and the variables whose values changed.

    Raises
    ------
    InconsistentError
        The frozen and fixed values admit no solution (with the conflicting ids).
    DeadEndError
        An outer backend led the engine to a dead end (the variable is named).
    UnknownBackendError, BackendUnavailableError, UnsupportedConstraintError
        The backend cannot be used for this model.
    """
    b = backend_for(backend, model)
    run = _Walk(model, strategy or model.strategy, b, bounder, dict(fixed or {}),
                dict(targets or {}), domains, suspects)
    return run.run()


def solve(model: Model, strategy: Strategy | None = None,
          backend: str | Backend | None = None) -> Model:
    """The animation re-solved by ``strategy`` (default: the model's own), checked exactly.

    Frozen variables keep their values; with ``closest`` an animation that already
    satisfies every constraint comes back unchanged.

    Parameters
    ----------
    model
        The model.
    strategy
        The order and value choice (``None``: the model's own).
    backend
        A backend name, an instance, or ``None`` for the configured one.

    Returns
    -------
    Model
        A copy whose animation satisfies every constraint, checked exactly.

    Raises
    ------
    InconsistentError
        The constraints with the freezes admit no solution.
    DeadEndError
        An outer backend led the engine to a dead end.

    Examples
    --------
    >>> import fesinc
    >>> from fesinc import Strategy
    >>> m = fesinc.load("examples/smile.json")
    >>> wide = fesinc.solve(m, Strategy(order="left_to_right", value="max"), backend="lp")
    >>> m.cp["ly1"].v, wide.cp["ly1"].v
    (Fraction(3, 5), Fraction(4, 5))
    >>> fesinc.check(wide).satisfied
    True
    """
    return resolve(model, strategy, backend).model
