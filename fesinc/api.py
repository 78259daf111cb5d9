"""The library's front door: check a model, compute its domains (solve lives in strategies).

Every function takes a backend by name (or ``None`` for the configured
precedence, see :mod:`fesinc.backends.registry`) or an instance.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from fesinc import backends as _backends
from fesinc.backends.base import Backend, Domains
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
    """Are the constraints consistent, and does the model's animation satisfy them?"""

    consistent: bool
    satisfied: bool
    violated: tuple[Violation, ...]
    conflict: tuple[str, ...]
    backend: str
    witness: dict[str, Fraction] | None = None

    def to_json(self) -> dict[str, object]:
        return {"consistent": self.consistent, "satisfied": self.satisfied,
                "violated": [v.origin for v in self.violated], "conflict": list(self.conflict)}


def check(model: Model, backend: str | Backend | None = None) -> CheckReport:
    """Check consistency with ``backend`` and satisfaction of the animation exactly."""
    b = backend_for(backend, model)
    violated = tuple(evaluate(model.system, model.assignment()))
    if not violated:  # the animation itself is an exact witness
        return CheckReport(True, True, (), (), b.name, model.assignment())
    result = b.feasible(model.system)
    witness = dict(result.witness) if result.witness is not None else None
    return CheckReport(result.feasible, False, violated, result.conflict, b.name, witness)


def domains(model: Model, backend: str | Backend | None = None) -> Domains:
    """The domain of every variable of ``model`` (with its freezes) from ``backend``."""
    b = backend_for(backend, model)
    return b.domains(model.system)
