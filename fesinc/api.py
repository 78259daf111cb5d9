"""The library's front door: check a model, compute its domains (solve lives in strategies).

Every function takes a backend by name (or ``None`` for the configured
precedence, see :mod:`fesinc.backends.registry`) or an instance.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from fesinc import backends as _backends
from fesinc.backends.base import Backend, Domains, Status
from fesinc.backends.exact import check as exact_check
from fesinc.errors import BackendFailedError
from fesinc.model.animation import Model
from fesinc.model.linear import Violation, evaluate


def backend_for(backend: str | Backend | None, model: Model | None = None) -> Backend:
    """Resolve a backend argument; with ``model``, also check it can take the model."""
    b = backend if isinstance(backend, Backend) else _backends.get(backend)
    if model is not None:
        _backends.ensure_accepts(b, model.system)
    return b


@dataclass(frozen=True)
class CheckReport:
    """Are the constraints consistent, and does the model's animation satisfy them?

    ``consistent`` is True only when proven (an exactly checked witness). ``status``
    tells the three answers apart: ``UNKNOWN`` when an outer backend could neither
    refute the constraints nor find a witness (``consistent`` is then False, but
    nothing is known to conflict). Left out, it follows ``consistent``.
    """

    consistent: bool
    satisfied: bool
    violated: tuple[Violation, ...]
    conflict: tuple[str, ...]
    backend: str
    witness: dict[str, Fraction] | None = None
    status: Status | None = None

    def __post_init__(self) -> None:
        if self.status is None:
            object.__setattr__(self, "status",
                               Status.FEASIBLE if self.consistent else Status.INFEASIBLE)

    @property
    def decided(self) -> bool:
        """False when the backend could not tell whether the constraints are consistent."""
        return self.status is not Status.UNKNOWN

    def to_json(self) -> dict[str, object]:
        return {"consistent": self.consistent, "satisfied": self.satisfied,
                "violated": [v.origin for v in self.violated], "conflict": list(self.conflict)}


def check(model: Model, backend: str | Backend | None = None) -> CheckReport:
    """Check consistency with ``backend`` and satisfaction of the animation exactly.

    A backend's witness is re-checked with the exact checker before it is
    returned (:class:`~fesinc.errors.BackendFailedError` if it does not check).
    """
    b = backend_for(backend, model)
    violated = tuple(evaluate(model.system, model.assignment()))
    if not violated:  # the animation itself is an exact witness
        return CheckReport(True, True, (), (), b.name, model.assignment(), Status.FEASIBLE)
    result = b.feasible(model.system)
    witness = None
    if result.witness is not None:
        witness = dict(result.witness)
        bad = exact_check(model.system, witness)
        if bad:
            raise BackendFailedError(f"backend '{b.name}' returned a witness that violates "
                                     + ", ".join(v.origin for v in bad[:5]))
    proven = result.status is Status.FEASIBLE and witness is not None
    return CheckReport(proven, False, violated, result.conflict, b.name, witness,
                       result.status if proven or result.status is not Status.FEASIBLE
                       else Status.UNKNOWN)


def domains(model: Model, backend: str | Backend | None = None) -> Domains:
    """The domain of every variable of ``model`` (with its freezes) from ``backend``."""
    b = backend_for(backend, model)
    return b.domains(model.system)
