"""The protocol every solver backend implements, and the values it returns.

A backend takes the exact :class:`~fesinc.model.linear.LinearSystem` and an
assignment of some variables (``fixed``: the strategy's choices so far, on top of
the system's own freeze rows) and answers two questions: is it feasible (with a
witness or a conflict), and what is the domain of every variable. It declares
what it can do in :class:`Capabilities`; what a system needs is computed from the
system (:func:`requirements`), so no list of "which backend can do what" is kept
anywhere by hand.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from fractions import Fraction
from typing import ClassVar, Protocol, runtime_checkable

from fesinc.certificates import Certificate, Certificates, End
from fesinc.errors import BackendFailedError
from fesinc.model.linear import LinearSystem, Shape, Violation, evaluate
from fesinc.model.numbers import simplest_near

NO_FIXED: Mapping[str, Fraction] = {}


class DomainKind(StrEnum):
    """What a backend's domains mean (DESIGN.md section 3)."""

    EXACT = "exact"  # the projection, up to the stated tolerance
    OUTER = "outer"  # a superset: sound for rejecting, not for promising
    LATTICE = "lattice"  # exact over a declared grid of times and values


class Status(StrEnum):
    """``UNKNOWN``: an outer backend that neither refuted the system nor found a witness."""

    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    UNKNOWN = "unknown"


@dataclass(frozen=True, slots=True)
class Capabilities:
    """What a backend declares about itself.

    ``domain_kind`` is the kind on systems whose shapes all lie in ``exact_shapes``;
    on other accepted systems the kind is ``fallback_kind`` (the interval backend is
    exact on bound/difference rows and outer otherwise). ``max_variables`` bounds
    the systems it takes (enumeration, exact rational simplex).
    """

    domain_kind: DomainKind
    shapes: frozenset[Shape] = frozenset(Shape)
    exact_shapes: frozenset[Shape] = frozenset(Shape)
    fallback_kind: DomainKind = DomainKind.OUTER
    explains: bool = False  # gives a conflicting set of origins when infeasible
    irreducible: bool = False  # ... and that set is irreducible
    optimises: bool = False
    max_variables: int | None = None
    tolerance: Fraction = Fraction(0)  # float backends: the largest accepted row violation
    certifies: bool = False  # ``domains(..., certify=True)`` proves every end it calls exact

    def kind_for(self, system: LinearSystem) -> DomainKind:
        """The kind of the domains this backend gives for ``system``.

        Parameters
        ----------
        system
            A compiled linear system.

        Returns
        -------
        DomainKind
            ``domain_kind`` when every row shape of ``system`` lies in ``exact_shapes``,
            else ``fallback_kind``.
        """
        return self.domain_kind if system.shapes <= self.exact_shapes else self.fallback_kind


@dataclass(frozen=True, slots=True)
class Requirements:
    """What a system needs from a backend, computed from the system alone."""

    shapes: frozenset[Shape]
    variables: int


def requirements(system: LinearSystem) -> Requirements:
    """What ``system`` needs from a backend: its row shapes and number of variables."""
    return Requirements(system.shapes, len(system.variables))


def refusal(capabilities: Capabilities, needs: Requirements) -> str | None:
    """Why a backend with ``capabilities`` cannot take a system with ``needs`` (None: it can)."""
    missing = needs.shapes - capabilities.shapes
    if missing:
        return f"does not accept {', '.join(sorted(s.value for s in missing))} rows"
    if capabilities.max_variables is not None and needs.variables > capabilities.max_variables:
        return (f"takes at most {capabilities.max_variables} variables, the model has "
                f"{needs.variables}")
    return None


@dataclass(frozen=True)
class Result:
    """The answer to ``feasible``: a witness when feasible, a conflict when not.

    ``conflict`` lists row origins (user constraint ids and implicit names such as
    ``order:a<b`` or ``fixed:ly1.t``); empty when the backend cannot explain.
    """

    status: Status
    backend: str
    witness: Mapping[str, Fraction] | None = None
    conflict: tuple[str, ...] = ()

    @property
    def feasible(self) -> bool:
        """Whether the status is ``FEASIBLE``."""
        return self.status is Status.FEASIBLE


@dataclass(frozen=True)
class Domains:
    """An interval per variable (``None``: an infinite end) and what kind of domain it is.

    When the system is infeasible, ``status`` says so, ``bounds`` is empty and
    ``conflict`` holds what the backend could find. ``grid`` gives the lattice step
    of each variable for lattice backends.
    """

    status: Status
    backend: str
    kind: DomainKind
    bounds: Mapping[str, tuple[Fraction | None, Fraction | None]] = field(default_factory=dict)
    tolerance: Fraction = Fraction(0)
    grid: Mapping[str, Fraction] | None = None
    conflict: tuple[str, ...] = ()
    certificates: Certificates | None = None  # with ``certify=True``: every finite end's proof
    # the fesinc.checker.Checker that verified the certificates, kept so that the checker
    # of an edited system starts from what it established (fesinc.backends._update)
    checker: object | None = field(default=None, compare=False, repr=False)

    @property
    def feasible(self) -> bool:
        """Whether the status is ``FEASIBLE`` (the domains are then meaningful)."""
        return self.status is Status.FEASIBLE

    @property
    def refuted(self) -> bool:
        """Proven to have no solution (an outer box of ``UNKNOWN`` status is not refuted)."""
        return self.status is Status.INFEASIBLE

    def __getitem__(self, variable: str) -> tuple[Fraction | None, Fraction | None]:
        return self.bounds[variable]

    def certificate(self, variable: str, end: End) -> Certificate | None:
        """The certificate of one end; needs domains computed with ``certify=True``.

        Parameters
        ----------
        variable
            ``"ID.t"`` or ``"ID.v"``.
        end
            ``"lo"`` or ``"hi"``.

        Returns
        -------
        Certificate or None
            The end's witness and proof, or ``None`` for an infinite end.

        Raises
        ------
        ValueError
            These domains were computed without ``certify=True``.
        KeyError
            No such variable.
        """
        if self.certificates is None:
            raise ValueError(f"backend '{self.backend}' was not asked for certificates "
                             "(certify=True)")
        if variable not in self.bounds:
            raise KeyError(variable)
        lo, hi = self.certificates.get(variable, (None, None))
        return lo if end == "lo" else hi

    def why(self, variable: str, end: End) -> tuple[str, ...]:
        """The origins (constraint ids, implicit rows) that stop ``variable`` at ``end``.

        They are the rows of the end's proof: what the animator would have to
        change to move the point further. Empty for an infinite end.

        Parameters
        ----------
        variable
            ``"ID.t"`` or ``"ID.v"``.
        end
            ``"lo"`` or ``"hi"``.

        Returns
        -------
        tuple of str
            The origins, in the proof's order.

        Raises
        ------
        ValueError
            These domains were computed without ``certify=True``.

        Examples
        --------
        >>> import fesinc
        >>> d = fesinc.domains(fesinc.load("examples/smile.json"), certify=True)
        >>> d["ly1.t"], "apply" in d.why("ly1.t", "hi")
        ((Fraction(1, 2), Fraction(7, 5)), True)
        """
        cert = self.certificate(variable, end)
        return () if cert is None else cert.origins


@runtime_checkable
class Backend(Protocol):
    """One solver engine. Instances are cheap; options come as constructor keywords."""

    name: ClassVar[str]
    capabilities: ClassVar[Capabilities]

    def feasible(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED) -> Result:
        """Is ``system`` with ``fixed`` feasible?

        Parameters
        ----------
        system
            A compiled linear system the backend accepts.
        fixed
            Variables pinned at values, on top of the system's rows.

        Returns
        -------
        Result
            The status; when feasible a witness assigning every variable, when
            infeasible the conflicting origins if the backend explains.
        """
        ...

    def domains(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED) -> Domains:
        """The domain of every variable of ``system`` given ``fixed``.

        Parameters
        ----------
        system
            A compiled linear system the backend accepts.
        fixed
            Variables pinned at values, on top of the system's rows.

        Returns
        -------
        Domains
            ``(lo, hi)`` per variable, of the kind ``capabilities.kind_for(system)``.
        """
        ...


@runtime_checkable
class CertifyingBackend(Backend, Protocol):
    """A backend whose ``capabilities.certifies``: it proves its domains on request."""

    def domains(self, system: LinearSystem, fixed: Mapping[str, Fraction] = NO_FIXED, *,
                certify: bool = False) -> Domains:
        """As :meth:`Backend.domains`; with ``certify``, every finite end comes with a
        :class:`~fesinc.certificates.Certificate` that :mod:`fesinc.checker` accepted."""
        ...


@dataclass(frozen=True, slots=True)
class Availability:
    """Whether a backend can run here; ``reason`` says why not (and what to install)."""

    ok: bool
    reason: str = ""


def requires(*modules: str, extra: str | None = None) -> Availability:
    """Available when every module can be found (nothing is imported); ``extra`` names
    the ``fesinc[EXTRA]`` that installs them, for the reason given when one is missing."""
    import importlib.util

    for mod in modules:
        try:
            found = importlib.util.find_spec(mod) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            hint = f" (pip install 'fesinc[{extra}]')" if extra else ""
            return Availability(False, f"python package '{mod}' is not installed{hint}")
    return Availability(True)


# --- exact checking of float answers -----------------------------------------------------------

def rationalize(values: Mapping[str, float | Fraction], tolerance: Fraction) -> dict[str, Fraction]:
    """Each value replaced by the simplest rational within ``tolerance`` of it.

    A float solver's 0.7999999999999998 stands for 4/5; with data written as short
    decimals, vertex solutions are short decimals too, so this recovers them exactly.

    Parameters
    ----------
    values
        Variable name to a solver's value.
    tolerance
        How far the rational may lie from the value (0: the float's exact value).

    Returns
    -------
    dict of str to Fraction
        The same names, exact values.

    Examples
    --------
    >>> from fractions import Fraction
    >>> from fesinc.backends import rationalize
    >>> rationalize({"x.v": 0.7999999999999998}, Fraction(1, 10**9))
    {'x.v': Fraction(4, 5)}
    """
    out: dict[str, Fraction] = {}
    for name, x in values.items():
        out[name] = Fraction(x) if tolerance == 0 else simplest_near(x, tolerance)
    return out


def certify(system: LinearSystem, values: Mapping[str, float | Fraction], *, backend: str,
            tolerance: Fraction) -> dict[str, Fraction]:
    """An exact assignment that satisfies every row of ``system``, from a solver's answer.

    Tries the simplest rationals within ``tolerance``, then the values as given:
    a solution that does not check is never returned.

    Parameters
    ----------
    system
        The system the values should satisfy.
    values
        The solver's values, one per variable.
    backend
        The backend's name, for the error.
    tolerance
        As for :func:`rationalize`.

    Returns
    -------
    dict of str to Fraction
        An exact assignment satisfying every row.

    Raises
    ------
    BackendFailedError
        Neither candidate checks exactly; the rows violated are named.
    """
    candidates = [rationalize(values, tolerance)] if tolerance else []
    candidates.append({k: Fraction(v) for k, v in values.items()})
    worst: list[Violation] = []
    for assignment in candidates:
        worst = evaluate(system, assignment)
        if not worst:
            return assignment
    detail = ", ".join(f"{v.origin} by {float(v.amount):.3g}" for v in worst[:5])
    raise BackendFailedError(f"backend '{backend}' returned a solution that does not check "
                             f"exactly: it violates {detail}")


# --- conflicts ------------------------------------------------------------------------------------

def deletion_filter(candidates: Iterable[str],
                    infeasible: Callable[[list[str]], Sequence[str] | None]) -> tuple[str, ...]:
    """Shrink an infeasible set of origins until dropping any one of them makes it feasible.

    ``infeasible(subset)`` returns ``None`` when the rows of ``subset`` are feasible, else
    an infeasible part of it: the subset itself, or a smaller core a solver found
    (CP-SAT's assumptions), which lets the filter skip origins it would test in vain.
    The one deletion filter of the package: every backend that promises irreducible
    conflicts, and the session for those that do not, call it.
    """
    keep = list(dict.fromkeys(candidates))
    for origin in list(keep):
        if origin not in keep:
            continue
        trial = [o for o in keep if o != origin]
        core = infeasible(trial)
        if core is not None:
            inside = set(core)
            keep = [o for o in trial if o in inside] or trial
    return tuple(keep)
