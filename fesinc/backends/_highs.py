"""HiGHS plumbing shared by the float backends: lowering to arrays, bound propagation, models.

Everything here works on numpy arrays built from ``system.csr`` (the cached float
lowering), never row by row in Python: the prototype of DESIGN.md lost most of its
time to Python-side model building. ``highspy`` is imported only inside
:func:`new_highs`, so importing this module imports no solver.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
import numpy.typing as npt

from fesinc.backends._lowering import tighten_by_rows
from fesinc.errors import BackendFailedError
from fesinc.model.linear import LinearSystem

Floats = npt.NDArray[np.float64]
Ints = npt.NDArray[np.int64]
Bools = npt.NDArray[np.bool_]

INF = float("inf")
FEASIBILITY_TOLERANCE = 1e-10  # HiGHS primal/dual tolerances: well below the stated 1e-9


@dataclass(frozen=True)
class Lowered:
    """A system with ``fixed`` as float arrays: column bounds plus the rows of 2+ terms.

    One-term rows (ranges, freezes, fixings) become column bounds; ``rows`` maps each
    matrix row back to its index in ``system.rows`` (for conflicts). ``empty_bad``
    tells that a row without terms is violated (``0`` outside its bounds).
    """

    n: int
    col_lo: Floats
    col_hi: Floats
    indptr: Ints
    indices: Ints
    data: Floats
    row_lo: Floats
    row_hi: Floats
    rows: Ints
    empty_bad: bool

    @property
    def crossed(self) -> bool:
        """Some column's bounds are empty: infeasible without any LP."""
        return bool(np.any(self.col_lo > self.col_hi + FEASIBILITY_TOLERANCE)) or self.empty_bad


def row_ids(indptr: Ints) -> Ints:
    """The row of every stored entry of a CSR matrix."""
    return np.repeat(np.arange(len(indptr) - 1, dtype=np.int64), np.diff(indptr))


def lower(system: LinearSystem, fixed: Mapping[str, Fraction]) -> Lowered:
    """Column bounds and the multi-term rows of ``system`` with ``fixed``, vectorised."""
    csr = system.csr
    n = len(system.variables)
    lengths = np.diff(csr.indptr)
    col_lo = np.full(n, -INF)
    col_hi = np.full(n, INF)
    tighten_by_rows(csr.indptr, csr.indices, csr.data, csr.lo, csr.hi, col_lo, col_hi)
    if fixed:
        index = system.index
        cols = np.fromiter((index[k] for k in fixed), dtype=np.int64, count=len(fixed))
        vals = np.fromiter((float(v) for v in fixed.values()), dtype=np.float64, count=len(fixed))
        np.maximum.at(col_lo, cols, vals)
        np.minimum.at(col_hi, cols, vals)
    empty = lengths == 0
    empty_bad = bool(np.any(empty & ((csr.lo > 0) | (csr.hi < 0))))
    multi = np.flatnonzero(lengths >= 2)
    indptr, indices, data = take_rows(csr.indptr, csr.indices, csr.data, multi)
    return Lowered(n, col_lo, col_hi, indptr, indices, data, csr.lo[multi], csr.hi[multi],
                   multi, empty_bad)


def take_rows(indptr: Ints, indices: Ints, data: Floats, rows: Ints) -> tuple[Ints, Ints, Floats]:
    """The CSR matrix of the given rows (in that order)."""
    new_ptr, pos = row_positions(indptr, rows)
    return new_ptr, indices[pos], data[pos]


def row_positions(indptr: Ints, rows: Ints) -> tuple[Ints, Ints]:
    """The row pointers of the given rows (in that order, repeats allowed) taken out of a
    CSR matrix, and where each of their entries is stored in it."""
    lengths = np.diff(indptr)[rows]
    new_ptr = np.zeros(len(rows) + 1, dtype=np.int64)
    np.cumsum(lengths, out=new_ptr[1:])
    starts = np.repeat(indptr[rows] - new_ptr[:-1], lengths)
    return new_ptr, starts + np.arange(int(new_ptr[-1]), dtype=np.int64)


def propagate(low: Lowered, rounds: int = 40) -> tuple[Floats, Floats]:
    """Outer bounds by vectorised bound propagation over the multi-term rows.

    Sound (every solution lies inside, up to float rounding) but not exact on
    ratio or general linear rows (DESIGN.md); ``rounds`` guards against the slow
    convergence of nearly-infeasible cycles. Infeasibility shows as ``lo > hi``.
    """
    lo, hi = low.col_lo.copy(), low.col_hi.copy()
    if len(low.indices) == 0:
        return lo, hi
    rid = row_ids(low.indptr)
    a, j = low.data, low.indices
    pos = a > 0
    nrow = len(low.row_lo)
    starts = low.indptr[:-1]
    has = np.diff(low.indptr) > 0
    for _ in range(rounds):
        cmin = np.where(pos, a * lo[j], a * hi[j])  # smallest contribution of each term
        cmax = np.where(pos, a * hi[j], a * lo[j])
        fin_min, fin_max = np.isfinite(cmin), np.isfinite(cmax)
        sum_min = np.zeros(nrow)
        sum_max = np.zeros(nrow)
        sum_min[has] = np.add.reduceat(np.where(fin_min, cmin, 0.0), starts[has])
        sum_max[has] = np.add.reduceat(np.where(fin_max, cmax, 0.0), starts[has])
        inf_min = np.bincount(rid, weights=~fin_min, minlength=nrow)
        inf_max = np.bincount(rid, weights=~fin_max, minlength=nrow)
        # activity of the other terms of the row, per term
        rest_min = np.where(inf_min[rid] - ~fin_min > 0, -INF,
                            sum_min[rid] - np.where(fin_min, cmin, 0.0))
        rest_max = np.where(inf_max[rid] - ~fin_max > 0, INF,
                            sum_max[rid] - np.where(fin_max, cmax, 0.0))
        with np.errstate(invalid="ignore"):
            top = low.row_hi[rid] - rest_min  # a*x <= top
            bot = low.row_lo[rid] - rest_max  # a*x >= bot
        top = np.where(np.isnan(top), INF, top)
        bot = np.where(np.isnan(bot), -INF, bot)
        new_hi = np.where(pos, top / a, bot / a)
        new_lo = np.where(pos, bot / a, top / a)
        nlo, nhi = lo.copy(), hi.copy()
        np.maximum.at(nlo, j, new_lo)
        np.minimum.at(nhi, j, new_hi)
        scale = np.maximum(1.0, np.abs(np.where(np.isfinite(nlo), nlo, 0.0)))
        with np.errstate(invalid="ignore"):  # inf - inf: an end that stays infinite
            changed = (nlo - lo > 1e-12 * scale) | (hi - nhi > 1e-12 * scale)
        lo, hi = nlo, nhi
        if not np.any(changed) or np.any(lo > hi + FEASIBILITY_TOLERANCE):
            break
    return lo, hi


def components(n: int, indptr: Ints, indices: Ints) -> Ints:
    """A component label per column: columns sharing a row share a label (min-label hooking).

    Rows must list only the columns that link (fixed columns removed beforehand).
    """
    labels = np.arange(n, dtype=np.int64)
    if len(indices) == 0:
        return labels
    lengths = np.diff(indptr)
    keep = lengths > 0
    starts = indptr[:-1][keep]
    reps = lengths[keep]
    while True:
        row_min = np.minimum.reduceat(labels[indices], starts)
        new = labels.copy()
        np.minimum.at(new, indices, np.repeat(row_min, reps))
        np.minimum.at(new, labels, new)  # hook roots too
        new = new[new]
        while True:  # pointer jumping to the roots
            nxt = new[new]
            if np.array_equal(nxt, new):
                break
            new = nxt
        if np.array_equal(new, labels):
            return labels
        labels = new


_banner_silenced = False


def new_highs(*, primal: bool = False) -> Any:
    """A silent HiGHS instance with tight tolerances (threads are never touched after a run)."""
    import highspy

    from fesinc.native import native_stdout_silenced

    global _banner_silenced
    if _banner_silenced:
        h = highspy.Highs()  # type: ignore[no-untyped-call]
    else:  # only the first instance prints the banner: send it to /dev/null
        with native_stdout_silenced():
            h = highspy.Highs()  # type: ignore[no-untyped-call]
        _banner_silenced = True
    h.setOptionValue("output_flag", False)
    h.setOptionValue("presolve", "off")
    h.setOptionValue("primal_feasibility_tolerance", FEASIBILITY_TOLERANCE)
    h.setOptionValue("dual_feasibility_tolerance", FEASIBILITY_TOLERANCE)
    if primal:
        h.setOptionValue("simplex_strategy", 4)
    return h


def pass_model(h: Any, col_lo: Floats, col_hi: Floats, indptr: Ints, indices: Ints,
               data: Floats, row_lo: Floats, row_hi: Floats,
               cost: Floats | None = None) -> None:
    """Load a whole LP in one call (rowwise CSR)."""
    import highspy

    ncol, nrow = len(col_lo), len(row_lo)
    lp = highspy.HighsLp()
    lp.num_col_ = ncol
    lp.num_row_ = nrow
    lp.col_cost_ = np.zeros(ncol) if cost is None else cost
    lp.col_lower_ = col_lo
    lp.col_upper_ = col_hi
    lp.row_lower_ = row_lo
    lp.row_upper_ = row_hi
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    lp.a_matrix_.num_col_ = ncol
    lp.a_matrix_.num_row_ = nrow
    lp.a_matrix_.start_ = indptr.astype(np.int32)
    lp.a_matrix_.index_ = indices.astype(np.int32)
    lp.a_matrix_.value_ = data
    status = h.passModel(lp)
    if status != highspy.HighsStatus.kOk:
        raise BackendFailedError(f"HiGHS refused the model ({status})")


def run(h: Any, *, doubt: Collection[str] = ()) -> str:
    """Solve; return ``"optimal"``, ``"infeasible"`` or ``"unbounded"`` (else raise).

    A status is evidence, not proof: one the warm start leaves unfinished, or one in
    ``doubt`` (a claim that contradicts what the caller knows, such as "unbounded" for
    an objective over bounded columns), is solved once more from scratch with the dual
    simplex before it is believed (HiGHS hot starts can report ``kUnbounded`` wrongly).
    """
    import highspy

    ms = highspy.HighsModelStatus
    names = {ms.kOptimal: "optimal", ms.kInfeasible: "infeasible", ms.kUnbounded: "unbounded",
             ms.kUnboundedOrInfeasible: "unbounded"}
    h.run()
    status = h.getModelStatus()
    if status not in names or names[status] in doubt:
        _, strategy = h.getOptionValue("simplex_strategy")
        h.clearSolver()  # forget the basis
        h.setOptionValue("simplex_strategy", 1)
        h.run()
        h.setOptionValue("simplex_strategy", strategy)
        status = h.getModelStatus()
    if status in names:
        return names[status]
    raise BackendFailedError(f"HiGHS stopped with status {h.modelStatusToString(status)}")


def values(h: Any) -> Floats:
    return np.asarray(h.getSolution().col_value, dtype=np.float64)


def lp_of(system: LinearSystem, fixed: Mapping[str, Fraction]) -> tuple[Any, Lowered]:
    """A HiGHS instance holding ``system`` with ``fixed`` (zero objective), not yet run."""
    low = lower(system, fixed)
    h = new_highs()
    pass_model(h, low.col_lo, np.maximum(low.col_hi, low.col_lo), low.indptr, low.indices,
               low.data, low.row_lo, low.row_hi)
    return h, low


def feasible_point(system: LinearSystem, fixed: Mapping[str, Fraction]) -> Floats | None:
    """A float solution of ``system`` with ``fixed``, or ``None`` when HiGHS finds none."""
    h, low = lp_of(system, fixed)
    if low.crossed:
        return None
    status = run(h)
    if status == "infeasible":
        return None
    if status == "unbounded":  # zero objective: cannot happen, but never trust silently
        raise BackendFailedError("HiGHS reported a zero-objective LP as unbounded")
    return values(h)
