"""The certificate checker: every domain end a backend calls exact, verified in rationals.

Independent of every backend: it takes the rows from the compiled model (what
the file means), never from the solver, and checks each certificate with
sympy's exact rationals (``QQ``; python-flint's ``fmpq`` when installed, which
sympy then uses by itself — about 7 times faster than ``Fraction`` here).

What is checked, for an end ``u`` of ``x`` (DESIGN.md section 3):

- the witness assigns every variable, satisfies every row of the model and has
  ``x = u`` (a witness derived from an already verified one is checked on the
  rows its changes touch);
- every proof row is a row of the model with that origin, or a positive
  multiple of one; every multiplier is ``>= 0``; every side used is finite;
- ``sum m s row`` is exactly ``x`` (``-x`` for a lower end) and
  ``sum m s bound`` is exactly ``u`` (``-u``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from fractions import Fraction
from functools import cached_property
from typing import Any

from fesinc.certificates import Certificate, Certificates, ProofStep, Refutation, Witness
from fesinc.errors import FesincError
from fesinc.model.linear import LinearSystem, Row, carried_entries

__all__ = ["CertificateError", "Checker", "ExactRows", "verify_certificates"]

ZERO = Fraction(0)


class CertificateError(FesincError):
    """A certificate that does not prove what it claims (names the variable and end)."""


def _qq() -> Any:
    from sympy.polys.domains import QQ

    return QQ


class ExactRows:
    """The rows of a system as arrays of exact rationals (``QQ``): many rows checked at once.

    Coefficients and bounds are converted once; an assignment becomes one array of
    ``QQ`` values, and a set of rows is evaluated with vectorised exact products and
    sums (numpy object arrays of flint's ``fmpq``: about 0.1 µs a term, where
    ``Fraction`` in a Python loop takes about 2 µs).
    """

    def __init__(self, system: LinearSystem, previous: ExactRows | None = None) -> None:
        import numpy as np

        self.system = system
        self.QQ = _qq()
        rows = system.rows
        csr = system.csr  # the rows' structure (which variable where); the numbers: below
        self.indptr, self.indices = csr.indptr, csr.indices
        lengths = np.diff(self.indptr)
        self.has_lo, self.has_hi = csr.lo > -np.inf, csr.hi < np.inf
        self.row_index = {id(row): k for k, row in enumerate(rows)}
        self._terms: dict[int, list[tuple[int, Any]]] = {}
        # the row of ``previous`` each row is (-1: a new row), when built from one
        self.source = np.full(len(rows), -1, dtype=np.int64)
        if previous is not None and previous.system.variables == system.variables:
            self._convert_from(previous)
        else:
            self._convert()
        order = np.argsort(self.indices, kind="stable")  # the rows of each variable
        self.var_rows = np.repeat(np.arange(len(rows), dtype=np.int64), lengths)[order]
        self.var_ptr = np.searchsorted(self.indices[order], np.arange(len(system.variables) + 1))

    def _convert(self) -> None:
        """Convert the coefficients and bounds of every row to ``QQ``."""
        import numpy as np

        rows = self.system.rows
        zero = self.q(ZERO)
        self.coef = np.array([self.q(c) for r in rows for _, c in r.terms] or [zero],
                             dtype=object)[:int(self.indptr[-1])]
        self.lo = np.array([zero if r.lo is None else self.q(r.lo) for r in rows] or [zero],
                           dtype=object)[:len(rows)]
        self.hi = np.array([zero if r.hi is None else self.q(r.hi) for r in rows] or [zero],
                           dtype=object)[:len(rows)]

    def _convert_from(self, previous: ExactRows) -> None:
        """Take the conversions of the rows ``previous`` had (the same row objects: an
        edited system keeps them) and convert only the others."""
        import numpy as np

        rows = self.system.rows
        old = np.fromiter((previous.row_index.get(id(r), -1) for r in rows), dtype=np.int64,
                          count=len(rows))
        self.source = old
        kept = old >= 0
        zero = self.q(ZERO)
        self.lo = np.full(len(rows), zero, dtype=object)
        self.hi = np.full(len(rows), zero, dtype=object)
        self.lo[kept], self.hi[kept] = previous.lo[old[kept]], previous.hi[old[kept]]
        self.coef = np.full(int(self.indptr[-1]), zero, dtype=object)
        mask, src = carried_entries(old, self.indptr, previous.indptr)
        self.coef[mask] = previous.coef[src[mask]]
        for k in np.flatnonzero(~kept).tolist():
            r = rows[k]
            self.lo[k] = zero if r.lo is None else self.q(r.lo)
            self.hi[k] = zero if r.hi is None else self.q(r.hi)
            start = int(self.indptr[k])
            for n, (_, c) in enumerate(r.terms):
                self.coef[start + n] = self.q(c)

    def q(self, x: Fraction) -> Any:
        """``x`` as an element of sympy's exact rational field ``QQ``."""
        return self.QQ(x.numerator, x.denominator)

    def terms(self, k: int) -> list[tuple[int, Any]]:
        """Row ``k``'s terms as ``(variable, QQ coefficient)`` pairs, taken out of the
        arrays once per row (a proof names the same rows again and again)."""
        got = self._terms.get(k)
        if got is None:
            start, stop = int(self.indptr[k]), int(self.indptr[k + 1])
            got = self._terms[k] = list(zip(self.indices[start:stop].tolist(),
                                            self.coef[start:stop].tolist(), strict=True))
        return got

    def values(self, assignment: Iterable[Fraction]) -> Any:
        """An assignment (in variable order) as an object array of ``QQ`` values."""
        import numpy as np

        return np.array([self.q(Fraction(v)) for v in assignment] + [None], dtype=object)[:-1]

    def rows_touching(self, variables: Iterable[int]) -> Any:
        """The rows that contain any of ``variables`` (sorted, each once)."""
        import numpy as np

        parts = [self.var_rows[self.var_ptr[i]:self.var_ptr[i + 1]] for i in variables]
        return np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)

    def violated(self, values: Any, rows: Any = None) -> list[int]:
        """The rows (all, or the given indices) that ``values`` violates, exactly."""
        import numpy as np

        if rows is None:
            rows = np.arange(len(self.system.rows), dtype=np.int64)
        rows = np.asarray(rows, dtype=np.int64)
        if len(rows) == 0:
            return []
        lengths = self.indptr[rows + 1] - self.indptr[rows]
        ptr = np.zeros(len(rows) + 1, dtype=np.int64)
        np.cumsum(lengths, out=ptr[1:])
        pos = np.repeat(self.indptr[rows] - ptr[:-1], lengths) + np.arange(int(ptr[-1]))
        act = np.full(len(rows), self.q(ZERO), dtype=object)
        filled = lengths > 0
        if filled.any():
            prod = self.coef[pos] * values[self.indices[pos]]
            act[filled] = np.add.reduceat(prod, ptr[:-1][filled])
        bad = (self.has_lo[rows] & (act < self.lo[rows])) | \
            (self.has_hi[rows] & (act > self.hi[rows]))
        return rows[bad.astype(bool)].tolist()  # type: ignore[no-any-return]


class Checker:
    """Verifies certificates against the rows of one system, caching verified witnesses."""

    def __init__(self, system: LinearSystem, previous: Checker | None = None) -> None:
        self.system = system
        self.exact: ExactRows = ExactRows(system, None if previous is None else previous.exact)
        self.QQ = self.exact.QQ
        # id -> (witness, QQ values, the rows it violates): a witness derived from another
        # is checked on the rows its changes touch; the others keep the base's verdict
        self._verified: dict[int, tuple[Witness, Any, frozenset[int]]] = {}
        self._row_index = self.exact.row_index
        if previous is not None and previous.system.variables == system.variables:
            self._carry(previous)

    def carried(self, system: LinearSystem) -> Checker:
        """A checker of ``system`` (an edit of this one: the same variables) that keeps
        what this one established: the rows' exact conversions, and every witness
        already evaluated — its verdict re-judged on the rows the edit added only.

        Parameters
        ----------
        system
            The edited system.

        Returns
        -------
        Checker
            A checker of ``system``, as if built afresh but at the cost of the change.
        """
        return Checker(system, self)

    def _carry(self, previous: Checker) -> None:
        import numpy as np

        source = self.exact.source
        fresh = np.flatnonzero(source < 0)
        now = np.full(len(previous.system.rows), -1, dtype=np.int64)  # old row -> new row
        now[source[source >= 0]] = np.flatnonzero(source >= 0)
        for key, (w, values, bad) in previous._verified.items():
            still = {int(now[k]) for k in bad if now[k] >= 0}
            still.update(self.exact.violated(values, fresh))
            self._verified[key] = (w, values, frozenset(still))

    @cached_property
    def by_origin(self) -> dict[str, list[Row]]:
        """The system's rows by origin (for proof rows that are not the model's own
        objects: the positive multiples)."""
        out: dict[str, list[Row]] = {}
        for row in self.system.rows:
            out.setdefault(row.origin, []).append(row)
        return out

    def q(self, x: Fraction) -> Any:
        """``x`` as an element of sympy's exact rational field ``QQ``."""
        return self.exact.q(x)

    # --- witnesses -----------------------------------------------------------------------

    def _state(self, witness: Witness) -> tuple[Any, frozenset[int]]:
        """The witness's values in QQ and the rows they violate (cached per witness)."""
        hit = self._verified.get(id(witness))
        if hit is not None and hit[0] is witness:
            return hit[1], hit[2]
        index = self.system.index
        unknown = [n for n in witness.changes if n not in index]
        if unknown:
            raise CertificateError(f"the witness assigns {unknown[0]!r}, not a variable of "
                                   "the model")
        if witness.base is None:
            missing = [n for n in self.system.variables if n not in witness.changes]
            if missing:
                raise CertificateError(f"the witness does not assign {missing[0]}")
            values = self.exact.values(witness.changes[n] for n in self.system.variables)
            bad = frozenset(self.exact.violated(values))
        else:
            base_values, base_bad = self._state(witness.base)
            values = base_values.copy()
            for name, v in witness.changes.items():
                values[index[name]] = self.q(Fraction(v))
            rows = self.exact.rows_touching(index[n] for n in witness.changes)
            touched = set(rows.tolist())
            bad = frozenset({k for k in base_bad if k not in touched}
                            | set(self.exact.violated(values, rows)))
        self._verified[id(witness)] = (witness, values, bad)
        return values, bad

    def _values(self, witness: Witness) -> Any:
        """The witness's values in QQ after verifying it against every row."""
        values, bad = self._state(witness)
        if bad:
            row = self.system.rows[min(bad)]
            act = sum((c * Fraction(int(values[i].numerator), int(values[i].denominator))
                       for i, c in row.terms), ZERO)
            raise CertificateError(f"the witness violates {row.origin} "
                                   f"(row value {act}, bounds {row.lo} … {row.hi})")
        return values

    def violations(self, witness: Witness) -> frozenset[int]:
        """The rows (indices into the system) that ``witness`` violates.

        Parameters
        ----------
        witness
            An exact assignment (possibly derived from others).

        Returns
        -------
        frozenset of int
            Empty when the witness is a solution.

        Raises
        ------
        CertificateError
            The witness names a variable the system does not have, or misses one.
        """
        return self._state(witness)[1]

    def witness_problem(self, witness: Witness) -> str | None:
        """Why ``witness`` is not an exact solution of the system (None: it is one)."""
        try:
            self._values(witness)
        except CertificateError as e:
            return str(e)
        return None

    # --- proofs --------------------------------------------------------------------------

    def _in_model(self, step: ProofStep) -> bool:
        """Is the step's row one of its origin's rows, or a positive multiple of one?"""
        for row in self.by_origin.get(step.row.origin, ()):
            if row is step.row or (row.terms == step.row.terms and row.lo == step.row.lo
                                   and row.hi == step.row.hi):
                return True
            if _positive_multiple(step.row, row):
                return True
        return False

    def _combination(self, steps: tuple[ProofStep, ...]) -> tuple[dict[int, Any], Any]:
        """The steps' combined terms (zero coefficients dropped) and bounds, checked step by
        step: rows of the model, multipliers >= 0, finite sides.

        Exact in ``QQ`` (flint's ``fmpq``); the model's own rows come converted once
        (:meth:`ExactRows.terms`), so a step costs a few exact products.
        """
        combo: dict[int, Any] = {}
        total = self.QQ(0)
        ex = self.exact
        rows = self.system.rows
        make = self.QQ.dtype
        for k, step in enumerate(steps):
            row = step.row
            mult, side = step.multiplier, step.side
            bound = row.hi if side == 1 else row.lo if side == -1 else None
            if bound is None or mult < 0:
                raise CertificateError(self._bad_step(k, step))
            m = make(mult.numerator, mult.denominator)
            if side < 0:
                m = -m
            at = self._row_index.get(id(row))
            if at is not None and rows[at] is row:  # the model's own row, converted once
                for i, c in ex.terms(at):
                    got = combo.get(i)
                    combo[i] = m * c if got is None else got + m * c
                total += m * (ex.hi[at] if side > 0 else ex.lo[at])
                continue
            if not self._in_model(step):
                raise CertificateError(f"proof row {k} ({row.origin}) is not a row of the "
                                       "model with that origin")
            for i, c in row.terms:
                combo[i] = combo.get(i, 0) + m * self.q(c)
            total += m * self.q(bound)
        return {i: c for i, c in combo.items() if c != 0}, total

    @staticmethod
    def _bad_step(k: int, step: ProofStep) -> str:
        where = f"proof row {k} ({step.row.origin})"
        if step.multiplier < 0:
            return f"{where} has a negative multiplier {step.multiplier}"
        if step.side not in (1, -1):
            return f"{where} has side {step.side}, not +1 or -1"
        return f"{where} uses an infinite bound"

    def _proof(self, cert: Certificate) -> None:
        target = self.system.index[cert.variable]
        sign = 1 if cert.end == "hi" else -1
        combo, total = self._combination(cert.proof)
        if combo != {target: sign}:
            raise CertificateError("the proof's rows do not combine to "
                                   f"{'' if sign > 0 else '-'}{cert.variable}")
        if total != sign * self.q(cert.value):
            raise CertificateError(f"the proof's bounds add to {total * sign}, not "
                                   f"{cert.value}")

    def verify_refutation(self, ref: Refutation) -> None:
        """Raise :class:`CertificateError` unless ``ref`` proves the rows infeasible.

        Its rows must be the model's (or positive multiples), its multipliers ``>= 0``,
        their combination exactly zero and their bounds' sum exactly ``ref.total < 0``.

        Parameters
        ----------
        ref
            The Farkas certificate.

        Raises
        ------
        CertificateError
            Naming what does not hold.
        """
        combo, total = self._combination(ref.proof)
        if combo:
            raise CertificateError("refutation: the rows do not cancel (left over: "
                                   + ", ".join(self.system.variables[i] for i in sorted(combo))
                                   + ")")
        if total != self.q(ref.total) or not ref.total < 0:
            raise CertificateError(f"refutation: the bounds add to {total}, not to the claimed "
                                   f"negative {ref.total}")

    # --- the whole certificate -----------------------------------------------------------

    def verify(self, cert: Certificate) -> None:
        """Raise :class:`CertificateError` unless ``cert`` proves its end exactly."""
        try:
            if cert.variable not in self.system.index:
                raise CertificateError("not a variable of the model")
            if cert.end not in ("lo", "hi"):
                raise CertificateError(f"end {cert.end!r} is neither 'lo' nor 'hi'")
            values = self._values(cert.witness)
            if values[self.system.index[cert.variable]] != self.q(cert.value):
                raise CertificateError(f"the witness has {cert.variable} = "
                                       f"{cert.witness[cert.variable]}, not the end "
                                       f"{cert.value}")
            self._proof(cert)
        except CertificateError as e:
            raise CertificateError(f"certificate of {cert.variable} {cert.end} = {cert.value}: "
                                   f"{e}") from None


def _positive_multiple(a: Row, b: Row) -> bool:
    """``a`` is ``k * b`` for some ``k > 0`` (terms and both bounds)."""
    if len(a.terms) != len(b.terms) or not a.terms:
        return False
    if any(i != j for (i, _), (j, _) in zip(a.terms, b.terms, strict=True)):
        return False
    k = a.terms[0][1] / b.terms[0][1]
    if k <= 0 or any(ca != k * cb for (_, ca), (_, cb) in zip(a.terms, b.terms, strict=True)):
        return False
    return all((x is None and y is None) or (x is not None and y is not None and x == k * y)
               for x, y in ((a.lo, b.lo), (a.hi, b.hi)))


def verify_certificates(system: LinearSystem, certificates: Certificates,
                        bounds: Mapping[str, tuple[Fraction | None, Fraction | None]],
                        ) -> int:
    """Verify that every finite end of ``bounds`` has a certificate proving exactly it.

    Returns how many certificates were checked; raises :class:`CertificateError`
    on the first that fails, or on a finite end without one.
    """
    checker = Checker(system)
    count = 0
    for name, (lo, hi) in bounds.items():
        pair = certificates.get(name, (None, None))
        for end, value, cert in (("lo", lo, pair[0]), ("hi", hi, pair[1])):
            if value is None:
                if cert is not None:
                    raise CertificateError(f"{name} {end} is infinite but has a certificate")
                continue
            if cert is None:
                raise CertificateError(f"{name} {end} = {value} has no certificate")
            if cert.variable != name or cert.end != end or cert.value != value:
                raise CertificateError(f"{name} {end} = {value}: its certificate is for "
                                       f"{cert.variable} {cert.end} = {cert.value}")
            checker.verify(cert)
            count += 1
    return count
