"""An exact simplex over the part of a system a drag moves, grown where a proof needs it.

The engine's ``closest`` walk asks, variable by variable, for the point of a conditional
domain nearest to a value. :class:`LocalSimplex` answers that in rationals on a tableau
holding only the rows around the variables asked about (the *ball*); every other
variable in those rows (the *border*) is held at its value in a known solution ``W``.
An optimum over the tableau is attained by the whole system (``W`` outside the ball
solves every other row). It is the true end when its proof — the bounds the objective
row rests on — uses no border value of a variable that is still free; otherwise those
variables join the ball (with their rows) and the optimisation goes on from where it
stopped. No float solver is called, so no fixed cost is paid per question, and the
tableau stays warm from one question to the next.

The arithmetic is flint's ``fmpq`` (python-flint, a core dependency: several times
faster than ``Fraction``); values cross the boundary as ``Fraction``. The pivoting is
:class:`fesinc._pivoting.Tableau`'s, Bland's rule, the backend's exact simplex's too.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from fractions import Fraction
from typing import Any

from fesinc._pivoting import Num as Q
from fesinc._pivoting import Tableau
from fesinc.model.linear import LinearSystem

QRow = tuple[tuple[tuple[int, Q], ...], Q | None, Q | None]  # terms, lo, hi in fmpq


def _fmpq() -> Any:
    import flint

    return flint.fmpq


class LocalSimplex(Tableau):
    """The rows around a ball of a system's variables, the border held at ``values``.

    Variables of the tableau are numbered as they come: system variables (``glob`` maps
    them back) and one slack per row of two or more terms. ``rows[b]`` expresses basic
    ``b`` over non-basic variables, ``cols[j]`` lists the basic ones whose rows hold ``j``.

    Parameters
    ----------
    system
        The whole system.
    var_rows, row_vars
        Its rows per variable and variables per row.
    bounds
        Each variable's bounds from its single-variable rows (``None``: no end).
    values
        A solution of the whole system (read for each variable when it enters the
        tableau; a variable's value may change afterwards only once it is in).
    free
        Whether a variable is still free (its held value proves nothing).
    cache
        The system's rows in ``fmpq``, filled as rows are first read (pass the same dict
        to every tableau of one system: a drag then converts none of its rows again).
    """

    def __init__(self, system: LinearSystem, var_rows: Sequence[Sequence[int]],
                 row_vars: Sequence[Sequence[int]],
                 bounds: tuple[Sequence[Fraction | None], Sequence[Fraction | None]],
                 values: Sequence[Fraction], free: Callable[[int], bool],
                 cache: dict[int, QRow] | None = None) -> None:
        self.q = _fmpq()
        self.qrows: dict[int, QRow] = {} if cache is None else cache
        self.system = system
        self.var_rows, self.row_vars = var_rows, row_vars
        self.bounds = bounds
        self.values = values
        self.is_free = free
        self.rows: dict[int, dict[int, Q]] = {}
        self.cols: dict[int, set[int]] = {}
        self.lo: list[Q | None] = []
        self.hi: list[Q | None] = []
        self.beta: list[Q] = []
        self.start: list[Q] = []  # each variable's value when it entered
        self.local: dict[int, int] = {}  # system variable -> tableau variable
        self.glob: list[int] = []  # tableau variable -> system variable (-1: a slack)
        self.border: set[int] = set()  # tableau variables held at their value
        self.ball: set[int] = set()  # system variables whose rows are all in
        self.added: set[int] = set()  # rows in the tableau

    def _of(self, x: Fraction | None) -> Q | None:
        return None if x is None else self.q(x.numerator, x.denominator)

    def value(self, g: int) -> Fraction:
        """System variable ``g``'s value in the tableau's solution.

        Parameters
        ----------
        g
            A system variable.

        Returns
        -------
        Fraction
            Its value (outside the tableau: the value it was given).
        """
        j = self.local.get(g)
        if j is None:
            return self.values[g]
        x = self.beta[j]
        return Fraction(int(x.p), int(x.q))

    def moved(self, g: int) -> bool:
        """Whether ``g``'s value differs from the one it had when it entered.

        Parameters
        ----------
        g
            A system variable.

        Returns
        -------
        bool
            True when the tableau's solution moved it.
        """
        j = self.local.get(g)
        return j is not None and self.beta[j] != self.start[j]

    def _new(self, lo: Q | None, hi: Q | None, x: Q, g: int) -> int:
        j = len(self.beta)
        self.lo.append(lo)
        self.hi.append(hi)
        self.beta.append(x)
        self.start.append(x)
        self.glob.append(g)
        self.cols[j] = set()
        return j

    def _var(self, g: int) -> int:
        """``g``'s tableau variable; a new one is border, held at its value."""
        j = self.local.get(g)
        if j is None:
            x = self._of(self.values[g])
            j = self.local[g] = self._new(x, x, x, g)
            self.border.add(j)
        return j

    def _row(self, r: int) -> None:
        """Row ``r`` as a slack over the non-basic variables (basic ones substituted)."""
        qrow = self.qrows.get(r)
        if qrow is None:
            row = self.system.rows[r]
            qrow = self.qrows[r] = (tuple((g, self.q(c.numerator, c.denominator))
                                          for g, c in row.terms),
                                    self._of(row.lo), self._of(row.hi))
        terms, lo, hi = qrow
        expr: dict[int, Q] = {}
        value = self.q(0)
        local, rows, beta = self.local, self.rows, self.beta
        for g, qc in terms:
            j = local.get(g)
            if j is None:
                if not self.is_free(g):
                    x = self.values[g]
                    value += qc * self.q(x.numerator, x.denominator)
                    continue  # placed, never in the ball: a constant, no column
                j = self._var(g)
            value += qc * beta[j]
            basic = rows.get(j)
            if basic is None:
                if not self._dead(j):
                    expr[j] = expr.get(j, 0) + qc
                continue
            for k, a in basic.items():
                expr[k] = expr.get(k, 0) + qc * a
        s = self._new(lo, hi, value, -1)
        rows[s] = expr = {k: a for k, a in expr.items() if a}
        cols = self.cols
        for k in expr:
            cols[k].add(s)
        self.added.add(r)

    def grow(self, g: int) -> None:
        """Take ``g`` into the ball: its own bounds instead of its held value, and every
        row it is in.

        Parameters
        ----------
        g
            A system variable.

        Returns
        -------
        None
            The tableau grows in place.
        """
        if g in self.ball:
            return
        j = self._var(g)
        self.ball.add(g)
        self.border.discard(j)
        self.lo[j], self.hi[j] = self._of(self.bounds[0][g]), self._of(self.bounds[1][g])
        for r in self.var_rows[g]:
            if r not in self.added and len(self.row_vars[r]) > 1:
                self._row(r)

    def hold(self, g: int) -> None:
        """Fix ball variable ``g`` at its current value (it is placed).

        Parameters
        ----------
        g
            A system variable of the ball.

        Returns
        -------
        None
            Its bounds become its value.
        """
        j = self.local[g]
        self.lo[j] = self.hi[j] = self.beta[j]
        if j not in self.rows:
            self._drop(j)

    def _dead(self, j: int) -> bool:
        """Whether tableau variable ``j`` can never move again: fixed (an equality's slack,
        a held or placed variable) and not free, so no growth reopens it and no proof
        asks for it."""
        lo = self.lo[j]
        return lo is not None and lo == self.hi[j] and (self.glob[j] < 0 or
                                                        not self.is_free(self.glob[j]))

    def _drop(self, j: int) -> None:
        """Take non-basic ``j``'s column out of every row when it is dead: its value stays
        in the assignment, and no pivot updates its coefficients any more (about a
        quarter of a drag's pivoting work)."""
        if not self._dead(j):
            return
        rows = self.rows
        for r in self.cols[j]:
            del rows[r][j]
        self.cols[j] = set()

    def _pivot(self, b: int, j: int) -> None:
        """The shared pivot, then the leaving variable's column dropped when it is dead."""
        super()._pivot(b, j)
        self._drop(b)

    def closest(self, g: int, x: Fraction) -> Fraction:
        """The point nearest to ``x`` that ``g`` can take with every held variable that is
        no longer free at its value (the tableau's solution moves there).

        Parameters
        ----------
        g
            A free system variable.
        x
            The value wanted.

        Returns
        -------
        Fraction
            ``x`` when attainable, else the end of ``g``'s domain on ``x``'s side.
        """
        self.grow(g)
        j = self.local[g]
        want = self._of(x)
        sign = 1 if self.beta[j] < want else -1
        ends = self.hi if sign > 0 else self.lo
        own = ends[j]
        if own is None or (own - want) * sign > 0:  # the wanted value caps the optimisation
            ends[j] = want
        while self.beta[j] != want:
            self._climb(j, sign)
            if self.beta[j] == want:
                break
            loose = [self.glob[k] for k in self.rows.get(j, ())
                     if k in self.border and self.is_free(self.glob[k])]
            if not loose:
                break  # the optimum rests on real rows and placed values only: the end
            for u in loose:
                self.grow(u)
        ends[j] = own
        return self.value(g)
