"""``exact``: exact rational domains at any size, and the rational simplex behind them.

Domain kind: exact, tolerance 0, on every row shape, at any size: HiGHS finds
each end, the certificate machinery (:mod:`fesinc.backends._certify`) makes it
exact and proves it, and the rational simplex below is the last resort for a
component whose float answer cannot be repaired. Conflicts are irreducible.
:func:`check` is the exact evaluator at zero tolerance.

The rational simplex is the *general simplex* of Dutertre & de Moura (2006), the
one SMT solvers use: every non-bound row gets a slack variable equal to its
linear form, bounds live on variables, and Bland's rule (smallest index) makes
both the feasibility search and the optimisation terminate. An infeasible basic
row names the bounds that make it so — a Farkas explanation — which the deletion
filter shrinks to an irreducible set; an optimum's objective row over the
non-basic variables is the proof of its value (:meth:`Simplex.proof`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from fractions import Fraction
from typing import ClassVar

from fesinc._pivoting import Tableau
from fesinc.backends.base import (
    NO_FIXED,
    Capabilities,
    DomainKind,
    Domains,
    Result,
    Status,
    deletion_filter,
)
from fesinc.backends.registry import register
from fesinc.certificates import ProofStep, Refutation, merged, step_for
from fesinc.errors import BackendFailedError
from fesinc.model.linear import LinearSystem, Row, Violation, evaluate

__all__ = ["ExactBackend", "Simplex", "check", "irreducible_conflict", "is_feasible",
           "refutation"]

ZERO = Fraction(0)


def check(system: LinearSystem, assignment: Mapping[str, Fraction]) -> list[Violation]:
    """Every origin whose rows ``assignment`` violates, exactly (tolerance 0).

    The package's one evaluator (:func:`fesinc.model.linear.evaluate`) at zero
    tolerance: what "checked exactly" means everywhere.
    """
    return evaluate(system, assignment)


class _Conflict(Exception):
    """Infeasible: the origins, and the Farkas combination that shows it.

    ``farkas`` lists ``(row index, c)``: ``c`` times the row's variable (a slack
    stands for its row), bounded on the side ``c`` pushes against; the terms cancel
    and the bounds add to a negative number.
    """

    def __init__(self, origins: Iterable[str], farkas: list[tuple[int, Fraction]]) -> None:
        self.origins = tuple(dict.fromkeys(origins))
        self.farkas = farkas
        super().__init__(", ".join(self.origins))


class Simplex(Tableau):
    """The general simplex over one system (built once; bounds fixed at construction).

    Variables ``0..n-1`` are the system's; ``n..`` are slacks, one per row with two
    or more terms. ``rows[b]`` expresses basic ``b`` over non-basic variables;
    ``cols[j]`` lists the basic variables whose rows contain ``j``. The pivoting (Bland's
    choice, ratio test, pivot) is :class:`fesinc._pivoting.Tableau`'s, in ``Fraction``.
    """

    def __init__(self, system: LinearSystem) -> None:
        n = len(system.variables)
        self.n = n
        lo: list[Fraction | None] = [None] * n
        hi: list[Fraction | None] = [None] * n
        lo_why: list[str] = [""] * n
        hi_why: list[str] = [""] * n
        lo_row: list[int] = [-1] * n  # the row (index in ``system.rows``) giving each bound
        hi_row: list[int] = [-1] * n
        self.rows: dict[int, dict[int, Fraction]] = {}
        self.cols: dict[int, set[int]] = {j: set() for j in range(n)}
        for k, row in enumerate(system.rows):
            a, b = row.lo, row.hi
            if not row.terms:
                if (a is not None and a > 0) or (b is not None and b < 0):
                    raise _Conflict([row.origin], [(k, Fraction(-1 if a is not None and a > 0
                                                                else 1))])
                continue
            if len(row.terms) == 1:
                (j, c), = row.terms
                a, b = (None if a is None else a / c), (None if b is None else b / c)
                if c < 0:
                    a, b = b, a
                v = j
            else:
                v = len(lo)
                lo.append(None)
                hi.append(None)
                lo_why.append("")
                hi_why.append("")
                lo_row.append(-1)
                hi_row.append(-1)
                self.rows[v] = {j: c for j, c in row.terms}
                for j, _ in row.terms:
                    self.cols[j].add(v)
            lv, hv = lo[v], hi[v]
            if a is not None and (lv is None or a > lv):
                lo[v] = lv = a
                lo_why[v] = row.origin
                lo_row[v] = k
            if b is not None and (hv is None or b < hv):
                hi[v] = hv = b
                hi_why[v] = row.origin
                hi_row[v] = k
            if lv is not None and hv is not None and lv > hv:
                raise _Conflict([lo_why[v], hi_why[v]],
                                [(hi_row[v], Fraction(1)), (lo_row[v], Fraction(-1))])
        self.lo, self.hi, self.lo_why, self.hi_why = lo, hi, lo_why, hi_why
        self.lo_row, self.hi_row = lo_row, hi_row
        beta = [ZERO] * len(lo)
        for j in range(n):
            lj, hj = lo[j], hi[j]
            beta[j] = lj if lj is not None else (hj if hj is not None else ZERO)
        for v, terms in self.rows.items():
            beta[v] = sum((c * beta[j] for j, c in terms.items()), ZERO)
        self.beta = beta

    def feasible(self) -> None:
        """Make the assignment satisfy every bound, or raise :class:`_Conflict`."""
        lo, hi, beta = self.lo, self.hi, self.beta
        while True:
            bad = None
            for b in sorted(self.rows):
                lb, hb = lo[b], hi[b]
                if (lb is not None and beta[b] < lb) or (hb is not None and beta[b] > hb):
                    bad = b
                    break
            if bad is None:
                return
            b = bad
            row = self.rows[b]
            lb = lo[b]
            up = lb is not None and beta[b] < lb
            target = lb if up else hi[b]
            assert target is not None
            entering, _ = self._entering(b, 1 if up else -1)
            if entering < 0:
                why = [self.lo_why[b] if up else self.hi_why[b]]
                for j, a in row.items():
                    why.append(self.hi_why[j] if (a > 0) == up else self.lo_why[j])
                # x_b = sum(a_j x_j) with every x_j at the bound that keeps x_b out of range:
                # sigma * (x_b - sum(a_j x_j)) = 0 <= a negative sum of bounds
                sigma = -1 if up else 1
                farkas = [(self.lo_row[b] if up else self.hi_row[b], Fraction(sigma))]
                for j, a in row.items():
                    c = -sigma * a
                    farkas.append((self.hi_row[j] if c > 0 else self.lo_row[j], c))
                raise _Conflict(why, farkas)
            j = entering
            self._move(j, (target - beta[b]) / row[j])
            self._pivot(b, j)

    def optimise(self, v: int, sign: int) -> Fraction | None:
        """Maximise ``sign * x_v`` from a feasible assignment; the optimum of ``x_v``.

        None: unbounded in that direction. The assignment stays feasible.
        """
        return self.beta[v] if self._climb(v, sign) else None

    def proof(self, v: int, sign: int) -> list[tuple[int, Fraction]]:
        """After :meth:`optimise` found a finite optimum: why ``sign * x_v`` cannot go further.

        At the optimum ``sign * x_v = sum(c_j * x_j)`` over non-basic ``x_j``, each at
        the bound its coefficient pushes against: the rows behind those bounds, with
        ``c_j`` as the coefficient of their variable (a slack stands for its row), are
        an exact proof. Returns ``(row index, c_j)`` pairs.
        """
        obj = {k: sign * c for k, c in self.rows[v].items()} if v in self.rows \
            else {v: Fraction(sign)}
        out = []
        for j, c in obj.items():
            row = self.hi_row[j] if c > 0 else self.lo_row[j]
            if row < 0:
                raise BackendFailedError("exact: an optimum rests on an infinite bound")
            out.append((row, c))
        return out


def _solve(system: LinearSystem) -> Simplex:
    """A simplex with a feasible assignment, or raises :class:`_Conflict`."""
    s = Simplex(system)
    s.feasible()
    return s


def is_feasible(system: LinearSystem) -> bool:
    """Whether ``system`` has a solution, decided exactly (the deletion filter's oracle)."""
    try:
        _solve(system)
    except _Conflict:
        return False
    return True


def irreducible_conflict(system: LinearSystem, candidates: Iterable[str]) -> tuple[str, ...]:
    """An irreducible infeasible subset of ``candidates`` (origins), by a deletion filter.

    ``system.only(candidates)`` must be infeasible. Each origin is dropped when
    the rest stays infeasible, so every origin kept is necessary.
    """
    keep = list(dict.fromkeys(candidates))
    if is_feasible(system.only(keep)):
        raise BackendFailedError("exact: the conflict explanation is not infeasible "
                                 f"({', '.join(keep)})")
    return deletion_filter(keep, lambda trial: None if is_feasible(system.only(trial))
                           else trial)


def refutation(system: LinearSystem) -> Refutation | None:
    """A Farkas certificate that ``system`` has no solution (None: it has one).

    The rational simplex's infeasible row, with the bounds that pin its other
    variables, combines to ``0 <= negative``: rows of the model with multipliers
    that :meth:`fesinc.checker.Checker.verify_refutation` checks from the file alone.
    Meant for conflicts (a handful of origins, ``system.only(conflict)``).

    Parameters
    ----------
    system
        The rows to refute.

    Returns
    -------
    Refutation or None
        The certificate, or None when the rows are feasible.
    """
    try:
        _solve(system)
    except _Conflict as c:
        proof = tableau_steps(system.rows, c.farkas)
        return Refutation(proof, sum((st.multiplier * st.side * st.bound for st in proof),
                                     Fraction(0)))
    return None


def tableau_steps(rows: Sequence[Row], pairs: Iterable[tuple[int, Fraction]],
                  ) -> tuple[ProofStep, ...]:
    """Proof steps from the simplex's ``(row index, c)`` pairs (:meth:`Simplex.proof`, a
    conflict's Farkas row): ``c`` times the row's variable, whose bound row it is, or ``c``
    times a slack, which stands for its row (a row without terms: for its own bound).

    Parameters
    ----------
    rows
        The rows the indices point into.
    pairs
        ``(row index, c)``.

    Returns
    -------
    tuple of ProofStep
        The steps, merged.

    Raises
    ------
    BackendFailedError
        A step would need an infinite bound (a bug: the simplex only rests on finite ones).
    """
    steps = []
    for k, c in pairs:
        row = rows[k]
        step = (step_for(row, row.terms[0][0], c) if len(row.terms) == 1
                else ProofStep(row, 1 if c > 0 else -1, abs(c)))
        if step is None:
            raise BackendFailedError("exact: a simplex proof rests on an infinite bound")
        steps.append(step)
    return merged(steps)


def _witness(system: LinearSystem, s: Simplex) -> dict[str, Fraction]:
    witness = dict(zip(system.variables, s.beta[:s.n], strict=True))
    bad = check(system, witness)
    if bad:  # exact arithmetic cannot do this; a bug, never a float issue
        raise BackendFailedError(f"exact: witness violates {[v.origin for v in bad]}")
    return witness


@register("exact", default_rank=90)
class ExactBackend:
    """Exact rational domains at any size: float LPs made exact and proven end by end.

    Every end is the value of a certificate the checker accepted (tolerance 0);
    witnesses are exact. HiGHS does the searching, :mod:`fesinc.linalg` makes
    its answers exact, and this module's rational simplex is the last resort
    for a component whose float answer cannot be repaired. Conflicts: HiGHS's
    IIS and a deletion filter, confirmed infeasible in rationals.
    """

    name: ClassVar[str] = "exact"
    capabilities: ClassVar[Capabilities] = Capabilities(
        domain_kind=DomainKind.EXACT,
        fallback_kind=DomainKind.EXACT,
        explains=True,
        irreducible=True,
        optimises=True,
        certifies=True,
    )

    def check(self, system: LinearSystem, assignment: Mapping[str, Fraction]) -> list[Violation]:
        """The exact checker (:func:`check`): every origin ``assignment`` violates."""
        return check(system, assignment)

    def feasible(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED) -> Result:
        """An exact witness (HiGHS's point made exact, else the rational simplex's), or an
        irreducible conflict confirmed in rationals (see :meth:`Backend.feasible`)."""
        from fesinc.backends import _highs
        from fesinc.backends.lp import exact_witness

        full = system.with_fixed(fixed) if fixed else system
        x = _highs.feasible_point(system, fixed)
        if x is not None:
            try:
                return Result(Status.FEASIBLE, self.name,
                              exact_witness(system, fixed, x, backend=self.name))
            except BackendFailedError:
                pass  # the float point cannot be made exact: the rational simplex decides
        try:
            s = _solve(full)
        except _Conflict as c:
            return Result(Status.INFEASIBLE, self.name, conflict=self._conflict(full, c.origins))
        return Result(Status.FEASIBLE, self.name, _witness(full, s))

    def _conflict(self, full: LinearSystem, why: Iterable[str] = ()) -> tuple[str, ...]:
        """HiGHS's irreducible conflict, confirmed (and if need be, redone) in rationals."""
        from fesinc.backends.lp import conflict as lp_conflict

        try:
            found = lp_conflict(full)
        except BackendFailedError:
            found = ()
        if found and not is_feasible(full.only(found)):
            return found
        return irreducible_conflict(full, why or full.origins)

    def domains(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED, *,
                certify: bool = False) -> Domains:
        """Exact rational domains; with ``certify``, each finite end with its certificate.

        Parameters
        ----------
        system
            A compiled linear system.
        fixed
            Variables pinned at values.
        certify
            Attach a checked certificate (witness and proof) to every finite end.

        Returns
        -------
        Domains
            Of kind ``EXACT`` (tolerance 0), or ``INFEASIBLE`` with an irreducible
            conflict.
        """
        from fesinc.backends._certify import exact_domains

        full = system.with_fixed(fixed) if fixed else system
        return exact_domains(full, backend=self.name, certify=certify, kind=DomainKind.EXACT,
                             conflict=lambda: self._conflict(full))
