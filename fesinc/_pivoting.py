"""Bland's-rule pivoting on a sparse bounded tableau, in any exact number type.

The package has two exact simplexes on the same tableau: the backend's
(:class:`fesinc.backends.exact.Simplex`, ``Fraction``) and the drags' local one
(:class:`fesinc.strategies._tableau.LocalSimplex`, flint ``fmpq``, several times faster).
:class:`Tableau` is their one definition of the choice of the entering variable, the
ratio test, the move along an edge and the pivot. The code only combines numbers of the
tableau with each other and with the integers 0, 1 and -1 (a zero is the difference of
two of its numbers, never the integer 0), so any exact field type mixes with it.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Tableau"]

Num = Any  # Fraction or flint.fmpq (python-flint ships no type information)


class Tableau:
    """The state both exact simplexes share, and the steps of their pivoting.

    ``rows[b]`` expresses basic ``b`` over non-basic variables (nonzero coefficients
    only); ``cols[j]`` lists the basic variables whose rows hold ``j``, and every
    non-basic variable has an entry. ``lo``/``hi`` are the bounds (None: no end),
    ``beta`` the assignment. Bland's rule (the smallest index enters and leaves) makes
    every loop over these steps terminate, degenerate steps included.
    """

    rows: dict[int, dict[int, Num]]
    cols: dict[int, set[int]]
    lo: list[Num | None]
    hi: list[Num | None]
    beta: list[Num]

    def _entering(self, v: int, sign: int) -> tuple[int, int]:
        """Bland's choice for raising ``sign * x_v``: the smallest non-basic variable of
        its row that can move that way, and its direction (``(-1, 0)``: none can).

        ``x_v`` non-basic stands for its own row ``x_v = 1 * x_v``.
        """
        lo, hi, beta = self.lo, self.hi, self.beta
        row = self.rows.get(v)
        entering, d, up = -1, 0, sign > 0
        for j, a in (row.items() if row is not None else ((v, 1),)):
            if entering >= 0 and j > entering:
                continue
            if (a > 0) == up:  # raising x_j raises sign * x_v (no negated copy of a)
                if hi[j] is None or beta[j] < hi[j]:
                    entering, d = j, 1
            elif lo[j] is None or beta[j] > lo[j]:
                entering, d = j, -1
        return entering, d

    def _ratio(self, j: int, d: int) -> tuple[Num | None, int]:
        """How far non-basic ``j`` can move in direction ``d`` (None: without end), and the
        basic variable that stops it (-1: its own bound; ties: the smallest index)."""
        lo, hi, beta, rows = self.lo, self.hi, self.beta, self.rows
        own = hi[j] if d > 0 else lo[j]
        step = None if own is None else abs(own - beta[j])
        leave, up = -1, d > 0
        for r in self.cols[j]:
            a = rows[r][j]
            bound = hi[r] if (a > 0) == up else lo[r]  # the end x_r moves towards
            if bound is None:
                continue
            gap = bound - beta[r]
            if not gap:  # degenerate: no step at all (no division)
                if step is None or step or (leave >= 0 and r < leave):
                    step, leave = gap, r
                continue
            if step is not None and not step:
                continue  # a step of zero is already found: only another zero ties it
            s = gap / a if up else gap / -a
            if step is None or s < step or (s == step and leave >= 0 and r < leave):
                step, leave = s, r
        return step, leave

    def _climb(self, v: int, sign: int) -> bool:
        """Maximise ``sign * x_v`` from a feasible assignment, which stays feasible.

        Returns False when it is unbounded that way (the assignment then stops where the
        last bounded step left it), True at the optimum.
        """
        while True:
            j, d = self._entering(v, sign)
            if j < 0:
                return True
            step, leave = self._ratio(j, d)
            if step is None:
                return False
            self._move(j, step * d)
            if leave >= 0:
                self._pivot(leave, j)

    def _move(self, j: int, delta: Num) -> None:
        """Change non-basic ``j`` by ``delta`` and every basic variable with it."""
        if not delta:
            return
        beta, rows = self.beta, self.rows
        beta[j] += delta
        for r in self.cols[j]:
            beta[r] += rows[r][j] * delta

    def _pivot(self, b: int, j: int) -> None:
        """Basic ``b`` leaves, non-basic ``j`` enters (the assignment unchanged)."""
        rows, cols = self.rows, self.cols
        row = rows.pop(b)
        a = row.pop(j)
        for k in row:
            cols[k].discard(b)
        cols[j].discard(b)
        inv = 1 / a
        minus = -inv
        new = {k: c * minus for k, c in row.items()}  # x_j = (x_b - sum a_k x_k) / a
        new[b] = inv
        users = cols.pop(j)
        cols[b] = {*users, j}
        for r in users:
            rrow = rows[r]
            f = rrow.pop(j)
            for k, c in new.items():
                y = rrow.get(k)
                if y is None:  # a new entry (a product of nonzeros: not zero)
                    rrow[k] = f * c
                    cols[k].add(r)
                    continue
                y += f * c
                if y:
                    rrow[k] = y
                else:
                    del rrow[k]
                    cols[k].discard(r)
        rows[j] = new
        for k in new:
            if k != b:
                cols[k].add(j)
