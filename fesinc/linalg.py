"""Exact linear algebra: the one place that solves rational linear systems.

Backends use it to turn a float answer into an exact one: a vertex from the
rows it makes tight, a dual from the rows it uses. The systems are small (a
proof's support, a component's tight rows) or nearly triangular (a vertex's
tight rows: bounds, and differences chaining off them), so an equation with a
single unknown left is solved first, its value substituted into the others,
again and again (*peeling*: exact ``QQ`` arithmetic, each equation touched once);
what remains, the coupled core, is solved by sympy's ``DomainMatrix`` rref over
``QQ``, which is backed by python-flint's ``fmpq_mat`` when python-flint is
installed (DESIGN.md measured 0.01 s for a 200 x 200 system this way against
0.9 s in the sparse rational format).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from fractions import Fraction
from typing import Any

__all__ = ["solve", "solve_qq"]

_DENSE_FROM = 4000  # unknowns: tight rows of animation models are nearly triangular (chains), so
# sparse rref meets little fill-in: measured faster than flint dense up to whole components


def solve(equations: Sequence[Mapping[int, Fraction]], rhs: Sequence[Fraction],
          default: Mapping[int, Fraction] | None = None) -> dict[int, Fraction] | None:
    """A solution of ``sum(c * x[j]) = rhs[k]`` for every equation ``k``, or ``None``.

    The unknowns are the indices that appear in the equations; those the
    equations leave free keep their ``default`` (0 when absent), so the answer
    is the solution nearest to the given point in that sense. ``None`` when the
    equations are inconsistent.
    """
    from sympy.polys.domains import QQ

    make = QQ.dtype  # flint's fmpq (or sympy's PythonMPQ), built directly
    got = solve_qq([{j: make(c.numerator, c.denominator) for j, c in eq.items() if c}
                    for eq in equations],
                   [make(r.numerator, r.denominator) for r in rhs], default,
                   {j for eq in equations for j in eq})
    return None if got is None else {j: _fraction(v) for j, v in got.items()}


def solve_qq(equations: list[dict[int, Any]], rhs: list[Any],
             default: Mapping[int, Fraction] | None = None,
             unknowns: set[int] | None = None) -> dict[int, Any] | None:
    """:func:`solve` with coefficients, right-hand sides and the answer in ``QQ`` (for a
    caller whose rows are converted already; no coefficient may be zero).

    An unknown that an equation alone fixes (once the unknowns fixed before are
    substituted) is fixed in every solution, so peeling such equations first
    changes nothing but the cost: only the rest goes to the rref. ``unknowns``: more
    unknowns than the equations name (each free, at its default).
    """
    from sympy.polys.domains import QQ

    make = QQ.dtype
    default = default or {}
    eqs = list(equations)
    known = _peel(eqs, rhs)
    rest: list[tuple[dict[int, Any], Any]] = []
    for eq, r in zip(eqs, rhs, strict=True):
        if eq is _DONE:
            continue
        left = {}
        acc = r
        for j, c in eq.items():
            v = known.get(j)
            if v is None:
                left[j] = c
            else:
                acc -= c * v
        if left:
            rest.append((left, acc))
        elif acc != 0:
            return None  # 0 = acc with acc != 0
    out = dict(known)
    if rest:
        core = _rref_solve(rest, default)
        if core is None:
            return None
        out.update({j: make(v.numerator, v.denominator) for j, v in core.items()})
    for j in unknowns or ():  # unknowns in no equation (zero coefficients only): free
        if j not in out:
            v = default.get(j, Fraction(0))
            out[j] = make(v.numerator, v.denominator)
    return out


_DONE: dict[int, Any] = {}  # marks a peeled equation


def _peel(eqs: list[dict[int, Any]], b: list[Any]) -> dict[int, Any]:
    """Solve every equation with one unknown left, repeatedly; return the values found.

    ``eqs`` is the caller's own list: a peeled equation is replaced in it by ``_DONE``;
    the others are left as they were
    (the caller substitutes the values found). Equations left with no unknown are
    not checked here.
    """
    where: dict[int, list[int]] = {}
    count = [len(eq) for eq in eqs]
    for r, eq in enumerate(eqs):
        for j in eq:
            where.setdefault(j, []).append(r)
    known: dict[int, Any] = {}
    queue = [r for r, k in enumerate(count) if k == 1]
    while queue:
        r = queue.pop()
        eq = eqs[r]
        if eq is _DONE or count[r] != 1:
            continue
        acc = b[r]
        unknown = None
        for j, c in eq.items():
            v = known.get(j)
            if v is None:
                unknown = (j, c)
            else:
                acc -= c * v
        assert unknown is not None
        j, c = unknown
        known[j] = acc / c
        eqs[r] = _DONE
        for other in where[j]:
            if eqs[other] is not _DONE:
                count[other] -= 1
                if count[other] == 1:
                    queue.append(other)
    return known


def _rref_solve(rest: list[tuple[dict[int, Any], Any]], default: Mapping[int, Fraction],
                ) -> dict[int, Fraction] | None:
    """The coupled equations (``QQ`` coefficients) by a sparse rref; free unknowns keep
    their ``default``."""
    from sympy.polys.domains import QQ
    from sympy.polys.matrices import DomainMatrix

    unknowns = sorted({j for eq, _ in rest for j in eq})
    col = {j: k for k, j in enumerate(unknowns)}
    width = len(unknowns)
    entries: dict[int, dict[int, object]] = {}
    for r, (eq, rhs) in enumerate(rest):
        row: dict[int, object] = {col[j]: c for j, c in eq.items()}
        if rhs:
            row[width] = rhs
        entries[r] = row
    matrix = DomainMatrix(entries, (len(rest), width + 1), QQ)
    if width > _DENSE_FROM:  # flint's dense rref beats fill-in of growing rationals
        matrix = matrix.to_dense()
    reduced, pivots = matrix.rref()
    if width in pivots:
        return None  # a row 0 = b with b != 0
    rows = reduced.to_sparse().to_dod()
    pivot_set = set(pivots)
    free = {k: default.get(j, Fraction(0)) for k, j in enumerate(unknowns) if k not in pivot_set}
    out = {unknowns[k]: v for k, v in free.items()}
    for r, p in enumerate(pivots):
        line = rows.get(r, {})
        acc = _fraction(line[width]) if width in line else Fraction(0)
        for k, c in line.items():
            if k != p and k != width:
                acc -= _fraction(c) * free[k]
        out[unknowns[p]] = acc
    return out


def _fraction(x: object) -> Fraction:
    """A ``QQ`` element (``fmpq`` or sympy's ``PythonMPQ``) as a ``Fraction``."""
    return Fraction(int(x.numerator), int(x.denominator))  # type: ignore[attr-defined]
