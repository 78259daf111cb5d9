"""The exact linear form every backend consumes.

A :class:`LinearSystem` is a list of rows ``lo <= sum(c_k * x_k) <= hi`` over
named variables (``ID.t``, ``ID.v``) with ``Fraction`` coefficients; ``None`` is an
infinite end. Each row carries its *origin*: the user constraint's id, or a
readable name for an implicit row (``time:ly1``, ``order:ly0<ly1``,
``frozen:ly0.t``). A backend lowers this system to its own form; nothing in the
system knows any solver.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from enum import StrEnum
from fractions import Fraction
from functools import cached_property
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt


class Shape(StrEnum):
    """The shape of a row, which decides what a propagator can do with it exactly."""

    BOUND = "bound"  # one variable
    DIFFERENCE = "difference"  # c*(x - y): a shortest-path edge
    LINEAR = "linear"  # anything else


class Source(StrEnum):
    """What produced a row: a user constraint, an implicit rule, a freeze or a fixing."""

    CONSTRAINT = "constraint"
    IMPLICIT = "implicit"
    FROZEN = "frozen"
    FIXED = "fixed"


@dataclass(frozen=True, slots=True)
class Row:
    """``lo <= sum(c * x[i] for i, c in terms) <= hi``; ``terms`` sorted by variable index."""

    terms: tuple[tuple[int, Fraction], ...]
    lo: Fraction | None
    hi: Fraction | None
    origin: str
    source: Source = Source.CONSTRAINT
    kind: str = ""  # the constraint type that produced it ("speed", "relative_value", ...)
    #: ``BOUND`` (one variable), ``DIFFERENCE`` (``c*x - c*y``) or ``LINEAR``: read once,
    #: when the row is made (every edit asks each row of the system for it).
    shape: Shape = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "shape", _shape_of(self.terms))

    def value(self, x: Mapping[int, Fraction] | list[Fraction]) -> Fraction:
        """The row's sum ``sum(c * x[i])`` at the values ``x``, indexed by variable number."""
        return sum((c * x[i] for i, c in self.terms), Fraction(0))

    def violation(self, value: Fraction) -> Fraction:
        """How far ``value`` lies outside ``[lo, hi]`` (0 when inside)."""
        if self.lo is not None and value < self.lo:
            return self.lo - value
        if self.hi is not None and value > self.hi:
            return value - self.hi
        return Fraction(0)


def _shape_of(terms: tuple[tuple[int, Fraction], ...]) -> Shape:
    if len(terms) == 1:
        return Shape.BOUND
    if len(terms) == 2:
        a, b = terms[0][1], terms[1][1]  # a == -b, without making -b
        if a.numerator == -b.numerator and a.denominator == b.denominator:
            return Shape.DIFFERENCE
    return Shape.LINEAR


@dataclass(frozen=True, slots=True)
class RowSpec:
    """A row before variables are numbered: terms by variable name."""

    terms: tuple[tuple[str, Fraction], ...]
    lo: Fraction | None
    hi: Fraction | None


def make_row(terms: Mapping[str, Fraction] | Iterable[tuple[str, Fraction]],
             lo: Fraction | None, hi: Fraction | None) -> RowSpec:
    """Merge repeated variables and drop zero coefficients."""
    merged: dict[str, Fraction] = {}
    items = terms.items() if isinstance(terms, Mapping) else terms
    for name, c in items:
        merged[name] = merged.get(name, Fraction(0)) + c
    return RowSpec(tuple((n, c) for n, c in merged.items() if c != 0), lo, hi)


@dataclass(frozen=True)
class CSR:
    """Float lowering of a system: a sparse matrix in CSR form plus row bounds (±inf)."""

    indptr: npt.NDArray[np.int64]
    indices: npt.NDArray[np.int64]
    data: npt.NDArray[np.float64]
    lo: npt.NDArray[np.float64]
    hi: npt.NDArray[np.float64]


@dataclass(frozen=True)
class LinearSystem:
    """Rows over numbered variables; ``variables[i]`` is the name of variable ``i``.

    ``resolution`` and ``frame`` are hints for lattice backends, carried along by
    :meth:`with_fixed`, :meth:`without` and :meth:`only`: the declared value step
    of variables whose parameter sets one (``("ID.v", step)``, from
    ``Parameter.resolution``) and the animation's frame duration (``1/fps``).
    """

    variables: tuple[str, ...]
    rows: tuple[Row, ...]
    resolution: tuple[tuple[str, Fraction], ...] = ()
    frame: Fraction | None = None

    @cached_property
    def index(self) -> dict[str, int]:
        return {name: i for i, name in enumerate(self.variables)}

    @cached_property
    def shapes(self) -> frozenset[Shape]:
        """The row shapes present: what a backend must accept to take this system."""
        return frozenset(r.shape for r in self.rows)

    @cached_property
    def kinds(self) -> frozenset[str]:
        return frozenset(r.kind for r in self.rows if r.kind)

    @property
    def is_difference_only(self) -> bool:
        """Whether every row is a bound or a difference (no general linear row)."""
        return Shape.LINEAR not in self.shapes

    def with_fixed(self, fixed: Mapping[str, Fraction]) -> LinearSystem:
        """This system plus ``x = value`` rows (origin ``fixed:NAME``) for the assignment.

        Parameters
        ----------
        fixed
            Variable name to the value it is pinned at.

        Returns
        -------
        LinearSystem
            A new system; this one is unchanged.
        """
        extra = []
        for name, value in fixed.items():
            i = self.index[name]
            extra.append(Row(((i, Fraction(1)),), value, value, f"fixed:{name}", Source.FIXED))
        return replace(self, rows=self.rows + tuple(extra))

    def without(self, origins: Iterable[str]) -> LinearSystem:
        """This system with every row of the given origins dropped.

        Parameters
        ----------
        origins
            Constraint ids or implicit origins (``time:ID``, ``order:A<B``, …).

        Returns
        -------
        LinearSystem
            A new system over the same variables.
        """
        drop = set(origins)
        return replace(self, rows=tuple(r for r in self.rows if r.origin not in drop))

    def only(self, origins: Iterable[str]) -> LinearSystem:
        """Just the rows of the given origins (for conflict re-checks).

        Parameters
        ----------
        origins
            Constraint ids or implicit origins.

        Returns
        -------
        LinearSystem
            A new system over the same variables.
        """
        keep = set(origins)
        return replace(self, rows=tuple(r for r in self.rows if r.origin in keep))

    @cached_property
    def origins(self) -> tuple[str, ...]:
        """Every origin once, in row order."""
        return tuple(dict.fromkeys(r.origin for r in self.rows))

    @cached_property
    def csr(self) -> CSR:
        """The float lowering shared by the numeric backends (built once per system)."""
        return self._csr(None)

    def carry_csr(self, previous: LinearSystem) -> None:
        """Build :attr:`csr` from ``previous``'s where the rows are the same objects (a
        system edited in place): only the other rows are converted to floats.

        Parameters
        ----------
        previous
            The system this one was edited from (its ``csr`` is used if built).

        Returns
        -------
        None
            ``csr`` is set (unless already built).
        """
        if "csr" not in self.__dict__ and "csr" in previous.__dict__:
            self.__dict__["csr"] = self._csr(previous)

    def _csr(self, previous: LinearSystem | None) -> CSR:
        import numpy as np

        if previous is not None:
            return _carried_csr(self, previous, previous.csr)
        n = len(self.rows)
        indptr = np.zeros(n + 1, dtype=np.int64)
        lengths = np.fromiter((len(r.terms) for r in self.rows), dtype=np.int64, count=n)
        np.cumsum(lengths, out=indptr[1:])
        total = int(indptr[-1])
        indices = np.fromiter((i for r in self.rows for i, _ in r.terms), dtype=np.int64,
                              count=total)
        data = np.fromiter((float(c) for r in self.rows for _, c in r.terms), dtype=np.float64,
                           count=total)
        lo = np.fromiter((-np.inf if r.lo is None else float(r.lo) for r in self.rows),
                         dtype=np.float64, count=n)
        hi = np.fromiter((np.inf if r.hi is None else float(r.hi) for r in self.rows),
                         dtype=np.float64, count=n)
        return CSR(indptr, indices, data, lo, hi)


def carried_entries(src: npt.NDArray[np.int64], indptr: npt.NDArray[np.int64],
                    old_indptr: npt.NDArray[np.int64],
                    ) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.int64]]:
    """Where each stored entry of a CSR matrix comes from in a previous one: for rows with
    ``src[k] >= 0`` (the row they were), ``mask`` marks their entries and ``pos[mask]``
    are the entries' positions in the old matrix (``indptr`` / ``old_indptr``).

    Parameters
    ----------
    src
        Each row's row in the old matrix, or -1 for a new row.
    indptr, old_indptr
        The row pointers of the new and the old matrix.

    Returns
    -------
    tuple
        ``(mask, pos)``, both one per stored entry of the new matrix.
    """
    import numpy as np

    lengths = np.diff(indptr)
    kept = src >= 0
    pos = np.repeat(np.where(kept, old_indptr[np.maximum(src, 0)], 0) - indptr[:-1], lengths) \
        + np.arange(int(indptr[-1]))
    return np.repeat(kept, lengths), pos


def _carried_csr(system: LinearSystem, previous: LinearSystem, old: CSR) -> CSR:
    """:attr:`LinearSystem.csr` of ``system`` gathered from ``old`` (``previous``'s) for the
    rows both share by identity; the rest converted."""
    import numpy as np

    at = {id(r): k for k, r in enumerate(previous.rows)}
    rows = system.rows
    src = np.fromiter((at.get(id(r), -1) for r in rows), dtype=np.int64, count=len(rows))
    lengths = np.fromiter((len(r.terms) for r in rows), dtype=np.int64, count=len(rows))
    indptr = np.zeros(len(rows) + 1, dtype=np.int64)
    np.cumsum(lengths, out=indptr[1:])
    kept = src >= 0
    total = int(indptr[-1])
    mask, pos = carried_entries(src, indptr, old.indptr)
    indices = np.zeros(total, dtype=np.int64)
    data = np.zeros(total, dtype=np.float64)
    indices[mask], data[mask] = old.indices[pos[mask]], old.data[pos[mask]]
    lo = np.where(kept, old.lo[np.maximum(src, 0)], 0.0)
    hi = np.where(kept, old.hi[np.maximum(src, 0)], 0.0)
    for k in np.flatnonzero(~kept).tolist():
        r, start = rows[k], int(indptr[k])
        for n, (i, c) in enumerate(r.terms):
            indices[start + n], data[start + n] = i, float(c)
        lo[k] = -np.inf if r.lo is None else float(r.lo)
        hi[k] = np.inf if r.hi is None else float(r.hi)
    return CSR(indptr, indices, data, lo, hi)


@dataclass(frozen=True, slots=True)
class Violation:
    """One origin (constraint id or implicit row) that an assignment breaks, and by how much."""

    origin: str
    amount: Fraction
    source: Source


def evaluate(system: LinearSystem, assignment: Mapping[str, Fraction],
             tolerance: Fraction = Fraction(0)) -> list[Violation]:
    """Every origin whose rows ``assignment`` violates by more than ``tolerance``, exactly.

    This is the single evaluator of the package: the exact checker, ``check`` and
    the session all call it. The amount is the largest violation over the
    origin's rows, in the row's own units.

    Parameters
    ----------
    system
        The compiled system.
    assignment
        A value for every variable of ``system``.
    tolerance
        Violations up to this amount count as satisfied.

    Returns
    -------
    list of Violation
        One per violated origin, with its largest violation; empty when every row holds.

    Examples
    --------
    >>> import fesinc
    >>> from fractions import Fraction
    >>> m = fesinc.load("examples/smile.json")
    >>> fesinc.evaluate(m.system, m.assignment())
    []
    >>> late = m.with_assignment({"ly1.t": Fraction(3, 2), "ry1.t": Fraction(3, 2)})
    >>> [(v.origin, v.amount) for v in fesinc.evaluate(late.system, late.assignment())][:2]
    [('apply', Fraction(2, 5)), ('hold', Fraction(1, 10))]
    """
    x = [assignment[name] for name in system.variables]
    worst: dict[str, Violation] = {}
    for row in system.rows:
        amount = row.violation(row.value(x))
        if amount > tolerance:
            prev = worst.get(row.origin)
            if prev is None or amount > prev.amount:
                worst[row.origin] = Violation(row.origin, amount, row.source)
    return list(worst.values())
