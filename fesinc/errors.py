"""One exception hierarchy for the whole package.

Infeasibility is a *result*, never an exception; exceptions are for misuse
(bad input, unknown names) and for failures (a solver that crashed).
"""

from __future__ import annotations

from collections.abc import Sequence


class FesincError(Exception):
    """Base of every error fesinc raises on purpose."""


class ModelError(FesincError, ValueError):
    """A model that breaks the rules of DESIGN.md section 2.

    ``where`` names the offending object (a constraint id, ``control_points[ly1]``...).
    """

    def __init__(self, message: str, *, where: str | None = None) -> None:
        self.where = where
        self.reason = message
        super().__init__(f"{where}: {message}" if where else message)


class FormatError(FesincError, ValueError):
    """A file that cannot be read: names the file and the JSON path or line at fault."""

    def __init__(self, message: str, *, file: str | None = None, path: str | None = None) -> None:
        self.file = file
        self.path = path
        prefix = ": ".join(p for p in (file, path) if p)
        super().__init__(f"{prefix}: {message}" if prefix else message)


class BackendError(FesincError):
    """Base of the backend errors."""


class UnknownBackendError(BackendError, LookupError):
    """A backend name that is not registered; the message lists every registered name."""


class BackendUnavailableError(BackendError, ImportError):
    """A registered backend whose solver package is missing or broken."""


class BackendOptionError(BackendError, ValueError):
    """An option a backend does not have, or a value it refuses: names both.

    ``backend`` and ``option`` (``None`` when the backend did not say which) are kept.
    """

    def __init__(self, message: str, *, backend: str, option: str | None = None) -> None:
        self.backend = backend
        self.option = option
        super().__init__(message)


class UnsupportedConstraintError(BackendError):
    """A backend asked to take a model it cannot represent.

    ``accepting`` lists the backends that would take it.
    """

    def __init__(self, message: str, *, backend: str, accepting: Sequence[str] = ()) -> None:
        self.backend = backend
        self.accepting = tuple(accepting)
        hint = f"; backends that accept it: {', '.join(self.accepting)}" if self.accepting else ""
        super().__init__(f"backend '{backend}': {message}{hint}")


class BackendFailedError(BackendError):
    """A solver that failed numerically or returned something that does not check exactly."""


class InconsistentError(FesincError):
    """An operation refused because it would make the constraints inconsistent.

    ``conflict`` is the conflicting set of constraint ids (irreducible where the
    backend can give one), empty when the backend cannot explain; ``explained_by``
    names the backend whose judgement found it (``""``: not recorded).
    """

    def __init__(self, message: str, *, conflict: Sequence[str] = (),
                 explained_by: str = "") -> None:
        self.conflict = tuple(conflict)
        self.explained_by = explained_by
        detail = f" (conflicting: {', '.join(self.conflict)})" if self.conflict else ""
        super().__init__(message + detail)


class DeadEndError(FesincError):
    """A strategy that reached a variable with an empty domain (outer backends only)."""

    def __init__(self, message: str, *, variable: str, backend: str) -> None:
        self.variable = variable
        self.backend = backend
        super().__init__(message)
