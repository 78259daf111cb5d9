"""The neutral model: parameters, control points, constraints, freezes, strategy.

Everything is an immutable dataclass; an edit makes a new :class:`Model` with
``dataclasses.replace`` (or the helpers below), and every model is valid by
construction: ``__post_init__`` refuses unknown or duplicate ids, CPs on unknown
parameters, two CPs of one parameter at the same time, and constraints or
freezes that name unknown CPs.
"""

from __future__ import annotations

import copy
import itertools
import re
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from fractions import Fraction
from functools import cached_property

from fesinc.errors import ModelError
from fesinc.model.constraints import Constraint, split_freeze, split_variable
from fesinc.model.controls import CONTROLS, ControlSpec
from fesinc.model.linear import LinearSystem, Row, Source
from fesinc.model.numbers import fraction_text
from fesinc.model.requirements import Requirement
from fesinc.model.templates import ConstraintTemplate

ID_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")


def check_id(value: str, what: str) -> None:
    """Refuse a malformed id.

    Parameters
    ----------
    value
        The id: letters, digits, ``_`` and ``-``, starting with a letter or ``_``.
    what
        What it names (``"control point"``), for the message.

    Raises
    ------
    ModelError
        ``value`` is not a valid id.
    """
    if not isinstance(value, str) or not ID_PATTERN.match(value):
        raise ModelError(f"{what} {value!r} is not a valid id (letters, digits, '_' and '-', "
                         "starting with a letter or '_')", where=what)


@dataclass(frozen=True, slots=True, kw_only=True)
class Parameter:
    """One deformation channel with a closed finite range and a neutral value.

    ``fap`` is the MPEG-4 FAP number it maps to, if any; ``resolution`` the value
    step a lattice backend uses for it (``None``: the backend's default).
    """

    name: str
    lo: Fraction
    hi: Fraction
    neutral: Fraction
    fap: int | None = None
    resolution: Fraction | None = None

    def __post_init__(self) -> None:
        check_id(self.name, "parameter")
        where = f"parameter '{self.name}'"
        if self.lo > self.hi:
            raise ModelError(f"empty range [{self.lo}, {self.hi}]", where=where)
        if not self.lo <= self.neutral <= self.hi:
            raise ModelError(f"neutral {fraction_text(self.neutral)} is outside its range "
                             f"[{fraction_text(self.lo)}, {fraction_text(self.hi)}]", where=where)
        if self.resolution is not None and self.resolution <= 0:
            raise ModelError("resolution must be positive", where=where)
        if self.fap is not None and not 1 <= self.fap <= 68:
            raise ModelError(f"fap must be a FAP number 1..68, got {self.fap}", where=where)


@dataclass(frozen=True, slots=True, kw_only=True)
class ControlPoint:
    """A point ``(t, v)`` of one parameter's curve, with a stable id."""

    id: str
    parameter: str
    t: Fraction
    v: Fraction

    def __post_init__(self) -> None:
        check_id(self.id, "control point")


@dataclass(frozen=True, slots=True, kw_only=True)
class Strategy:
    """How the engine re-solves: a variable order (a name or an explicit variable list),
    a value choice and a seed for the random choice."""

    order: str | tuple[str, ...] = "time_first"
    value: str = "closest"
    seed: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class BlockInstance:
    """A building block inserted into an animation: which CPs and constraints are its own."""

    name: str  # the instance name, usually the prefix used at insertion
    block: str  # the block's name
    at: Fraction
    control_points: tuple[str, ...]
    constraints: tuple[str, ...]
    controls: tuple[tuple[str, Fraction], ...] = ()  # (name, value); absent means 1

    def __post_init__(self) -> None:
        names = [n for n, _ in self.controls]
        where = f"instance '{self.name}'"
        for name, value in self.controls:
            if name not in CONTROLS:
                raise ModelError(f"unknown control '{name}' (known: {', '.join(CONTROLS)})",
                                 where=where)
            if value < 0 or (name == "tempo" and value == 0):
                raise ModelError(f"{name} must be {'positive' if name == 'tempo' else 'at least 0'}"
                                 f", got {fraction_text(value)}", where=where)
        if len(set(names)) != len(names):
            raise ModelError("a control appears twice", where=where)

    def control(self, name: str) -> Fraction:
        """The value of control ``name`` (1 when the instance does not set it).

        Parameters
        ----------
        name
            ``"intensity"``, ``"tempo"`` or ``"exaggerate"``.

        Returns
        -------
        Fraction
            Its value.
        """
        return dict(self.controls).get(name, Fraction(1))


AUDIO_MAX_LENGTH = 4096  # characters of an ``audio`` path: longer is no file name


def check_audio(audio: object) -> str:
    """Check an ``audio`` value: a non-empty path of at most ``AUDIO_MAX_LENGTH`` characters,
    without a NUL character or a lone surrogate.

    Parameters
    ----------
    audio
        The value.

    Returns
    -------
    str
        The value, unchanged.

    Raises
    ------
    ModelError
        The value is not such a path (``where="audio"``).
    """
    if not isinstance(audio, str):
        raise ModelError(f"audio must be a path (a string), got {type(audio).__name__}",
                         where="audio")
    if not audio.strip():
        raise ModelError("audio must name a sound file, got an empty path", where="audio")
    if len(audio) > AUDIO_MAX_LENGTH:
        raise ModelError(f"audio is {len(audio)} characters long: a path has at most "
                         f"{AUDIO_MAX_LENGTH}", where="audio")
    if "\0" in audio:
        raise ModelError("audio contains a NUL character", where="audio")
    try:
        audio.encode("utf-8")
    except UnicodeEncodeError:
        raise ModelError("audio cannot be written as UTF-8 (a lone surrogate)",
                         where="audio") from None
    return audio


@dataclass(frozen=True, kw_only=True)
class Model:
    """An animation (or a building block, ``kind="block"``) with its constraints.

    ``frozen`` keeps the entries as written: a CP id freezes both coordinates,
    ``ID.t`` / ``ID.v`` one of them. ``audio`` names the take the animation goes with
    (a sound file, relative to the model's file or absolute), or is ``None``.
    """

    name: str = ""
    kind: str = "animation"
    duration: Fraction
    fps: Fraction = Fraction(25)
    min_gap: Fraction | None = None  # None: 1/fps
    parameters: tuple[Parameter, ...] = ()
    control_points: tuple[ControlPoint, ...] = ()
    constraints: tuple[Constraint, ...] = ()
    frozen: tuple[str, ...] = ()
    strategy: Strategy = field(default_factory=Strategy)
    instances: tuple[BlockInstance, ...] = ()
    blocks: tuple[Model, ...] = ()
    requirements: tuple[Requirement, ...] = ()
    controls: tuple[ControlSpec, ...] = ()  # a block's control declarations
    constraint_types: tuple[ConstraintTemplate, ...] = ()  # user-defined types of the file
    audio: str | None = None  # a sound file, relative to the model's file (or absolute)

    def __post_init__(self) -> None:
        if self.audio is not None:
            check_audio(self.audio)
        if self.kind not in ("animation", "block"):
            raise ModelError(f"kind must be 'animation' or 'block', got {self.kind!r}",
                             where="kind")
        if self.duration <= 0:
            raise ModelError("duration must be positive", where="duration")
        if self.fps <= 0:
            raise ModelError("fps must be positive", where="fps")
        if self.min_gap is not None and self.min_gap <= 0:
            raise ModelError("min_gap must be positive", where="min_gap")
        names = set()
        for p in self.parameters:
            if p.name in names:
                raise ModelError(f"duplicate parameter name '{p.name}'", where="parameters")
            names.add(p.name)
        ids: set[str] = set()
        for cp in self.control_points:
            if cp.id in ids:
                raise ModelError(f"duplicate control point id '{cp.id}'", where="control_points")
            ids.add(cp.id)
            if cp.parameter not in names:
                raise ModelError(f"control point is on unknown parameter '{cp.parameter}'",
                                 where=f"control point '{cp.id}'")
        for pname, cps in self.cps_by_parameter.items():
            for a, b in itertools.pairwise(cps):
                if a.t == b.t:
                    raise ModelError(f"control points '{a.id}' and '{b.id}' of parameter "
                                     f"'{pname}' are both at t={fraction_text(a.t)}: their order "
                                     "would be ambiguous", where=f"control point '{b.id}'")
        cids: set[str] = set()
        for c in self.constraints:
            check_id(c.id, "constraint")
            if c.id in cids:
                raise ModelError(f"duplicate constraint id '{c.id}'", where=f"constraint '{c.id}'")
            if c.id in ids:
                raise ModelError(f"constraint id '{c.id}' is also a control point id",
                                 where=f"constraint '{c.id}'")
            cids.add(c.id)
            for ref in c.cps():
                if ref not in ids:
                    raise ModelError(f"names unknown control point '{ref}'",
                                     where=f"constraint '{c.id}'")
        for entry in self.frozen:
            try:
                ref = split_freeze(entry)[0]
            except ModelError as exc:
                raise ModelError(exc.reason, where=f"frozen '{entry}'") from None
            if ref not in ids:
                raise ModelError(f"freezes unknown control point '{ref}'",
                                 where=f"frozen '{entry}'")
        if len(set(self.frozen)) != len(self.frozen):
            raise ModelError("an entry appears twice", where="frozen")
        if isinstance(self.strategy.order, tuple):
            for name in self.strategy.order:
                try:
                    ref = split_variable(name)[0]
                except ModelError as exc:
                    raise ModelError(exc.reason, where="strategy.order") from None
                if ref not in ids:
                    raise ModelError(f"order names unknown variable '{name}'",
                                     where="strategy.order")
        for inst in self.instances:
            for ref in inst.control_points:
                if ref not in ids:
                    raise ModelError(f"lists unknown control point '{ref}'",
                                     where=f"instance '{inst.name}'")
            for ref in inst.constraints:
                if ref not in cids:
                    raise ModelError(f"lists unknown constraint '{ref}'",
                                     where=f"instance '{inst.name}'")
        rids: set[str] = set()
        for req in self.requirements:
            where = f"requirement '{req.id}'"
            check_id(req.id, "requirement")
            if req.id in rids or req.id in cids or req.id in ids:
                raise ModelError(f"id '{req.id}' is taken (ids of requirements, constraints and "
                                 "control points must differ)", where=where)
            rids.add(req.id)
            for pname in req.parameters_named():
                if pname not in names:
                    raise ModelError(f"names unknown parameter '{pname}'", where=where)
        if len({t.name for t in self.constraint_types}) != len(self.constraint_types):
            raise ModelError("a constraint type is defined twice", where="constraint_types")
        seen_controls: set[str] = set()
        for spec in self.controls:
            if spec.name in seen_controls:
                raise ModelError("declared twice", where=f"control '{spec.name}'")
            seen_controls.add(spec.name)
            for ref in spec.acts_on or ():
                if ref not in cids:
                    raise ModelError(f"acts on unknown constraint '{ref}'",
                                     where=f"control '{spec.name}'")

    # --- derived views (computed once per model) -------------------------------------------

    @property
    def gap(self) -> Fraction:
        """The smallest time between consecutive CPs of a parameter (``min_gap`` or 1/fps)."""
        return self.min_gap if self.min_gap is not None else 1 / self.fps

    @cached_property
    def parameter(self) -> dict[str, Parameter]:
        return {p.name: p for p in self.parameters}

    @cached_property
    def cp(self) -> dict[str, ControlPoint]:
        return {c.id: c for c in self.control_points}

    @cached_property
    def constraint(self) -> dict[str, Constraint]:
        return {c.id: c for c in self.constraints}

    @cached_property
    def requirement(self) -> dict[str, Requirement]:
        """The motion requirements by id."""
        return {r.id: r for r in self.requirements}

    @cached_property
    def cps_by_parameter(self) -> dict[str, tuple[ControlPoint, ...]]:
        """Each parameter's CPs in time order (the order the order rows keep)."""
        out: dict[str, list[ControlPoint]] = {p.name: [] for p in self.parameters}
        for c in self.control_points:
            out.setdefault(c.parameter, []).append(c)
        return {k: tuple(sorted(v, key=lambda c: c.t)) for k, v in out.items()}

    @cached_property
    def frozen_variables(self) -> frozenset[str]:
        out: set[str] = set()
        for entry in self.frozen:
            if "." in entry:
                out.add(entry)
            else:
                out.update((f"{entry}.t", f"{entry}.v"))
        return frozenset(out)

    @cached_property
    def variables(self) -> tuple[str, ...]:
        return tuple(f"{c.id}.{k}" for c in self.control_points for k in ("t", "v"))

    def assignment(self) -> dict[str, Fraction]:
        """The animation's current values.

        Returns
        -------
        dict of str to Fraction
            ``"ID.t"`` / ``"ID.v"`` to its exact value, for every control point.
        """
        out: dict[str, Fraction] = {}
        for c in self.control_points:
            out[f"{c.id}.t"] = c.t
            out[f"{c.id}.v"] = c.v
        return out

    def constraints_on(self, cp_id: str) -> tuple[str, ...]:
        """Ids of the user constraints that name ``cp_id``.

        Parameters
        ----------
        cp_id
            A control point id.

        Returns
        -------
        tuple of str
            In the model's order; empty when none names it.
        """
        return tuple(c.id for c in self.constraints if cp_id in c.cps())

    def instance_of(self, cp_id: str) -> BlockInstance | None:
        """The block instance ``cp_id`` belongs to.

        Parameters
        ----------
        cp_id
            A control point id.

        Returns
        -------
        BlockInstance or None
            Its instance, or ``None`` when it belongs to none.
        """
        for inst in self.instances:
            if cp_id in inst.control_points:
                return inst
        return None

    # --- edits that keep the model valid ------------------------------------------------------

    def with_assignment(self, values: Mapping[str, Fraction], *,
                        keep_system: bool = False) -> Model:
        """A copy with some variables set (the CP order follows the new times).

        ``keep_system=True`` hands the compiled system on to the copy instead of
        compiling it again (about 30 ms at 1000 CPs): only valid when no frozen
        variable changes and every parameter keeps its CP order, which holds for any
        assignment that satisfies the order rows (the strategy engine's results). The
        copy is then not validated again (only values of existing CPs change).

        Parameters
        ----------
        values
            ``"ID.t"`` / ``"ID.v"`` to its new exact value; others keep theirs.
        keep_system
            Reuse the compiled system (see above).

        Returns
        -------
        Model
            The copy (``self`` when ``values`` is empty).

        Raises
        ------
        ModelError
            A value outside the duration or the parameter's range, or an unknown
            variable.
        """
        if not values:
            return self
        if keep_system:
            return self._moved(values)
        cps = []
        for c in self.control_points:
            t = values.get(f"{c.id}.t", c.t)
            v = values.get(f"{c.id}.v", c.v)
            cps.append(c if (t == c.t and v == c.v) else replace(c, t=t, v=v))
        return replace(self, control_points=tuple(cps))

    def _moved(self, values: Mapping[str, Fraction]) -> Model:
        """``with_assignment(values, keep_system=True)`` without validating again: only
        values of existing CPs change and no CP order does, so the copy is valid as this
        model is, and what depends on ids alone (the system included) carries over."""
        position = self.cp_position
        cps = list(self.control_points)
        moved: dict[str, ControlPoint] = {}
        for name, x in values.items():
            cp_id, _, coord = name.rpartition(".")
            k = position.get(cp_id)
            if k is None or coord not in ("t", "v") or getattr(cps[k], coord) == x:
                continue
            c = cps[k]
            cps[k] = moved[cp_id] = replace(c, t=x) if coord == "t" else replace(c, v=x)
        out = copy.copy(self)
        object.__setattr__(out, "control_points", tuple(cps))
        cached = out.__dict__
        if "cp" in cached:
            cached["cp"] = {**cached["cp"], **moved}
        if "cps_by_parameter" in cached:  # the order within a parameter is kept
            by_parameter = dict(cached["cps_by_parameter"])
            for p in {c.parameter for c in moved.values()}:
                by_parameter[p] = tuple(moved.get(c.id, c) for c in by_parameter[p])
            cached["cps_by_parameter"] = by_parameter
        return out

    @cached_property
    def cp_position(self) -> dict[str, int]:
        """Each CP's index in ``control_points`` (kept by a move)."""
        return {c.id: k for k, c in enumerate(self.control_points)}

    def with_constraints(self, constraints: Iterable[Constraint]) -> Model:
        """A copy with these constraints instead of the model's.

        Parameters
        ----------
        constraints
            The new constraints, in order.

        Returns
        -------
        Model
            The copy, validated (ids unique, every CP named exists).

        Raises
        ------
        ModelError
            A duplicate id or an unknown control point.
        """
        return replace(self, constraints=tuple(constraints))

    # --- the linear form ----------------------------------------------------------------------

    @cached_property
    def system(self) -> LinearSystem:
        """The model compiled to one exact linear system (see :func:`compile_model`)."""
        return compile_model(self)


def compile_model(model: Model, *, freezes: bool = True) -> LinearSystem:
    """Compile constraints, implicit rules and (unless ``freezes=False``) freezes to rows.

    Implicit rows: ``0 <= t <= duration`` (origin ``time:ID``), the parameter's
    range for ``v`` (``value:ID``), and ``t[k+1] - t[k] >= min_gap`` within each
    parameter (``order:A<B``). Freezes give ``x = value`` (``frozen:ID.t``).

    Parameters
    ----------
    model
        The model.
    freezes
        Include the freeze rows.

    Returns
    -------
    LinearSystem
        Rows ``lo <= sum(c * x) <= hi`` with ``Fraction`` coefficients over the
        variables ``ID.t`` / ``ID.v``, each tagged with its origin.

    Examples
    --------
    >>> import fesinc
    >>> system = fesinc.compile_model(fesinc.load("examples/smile.json"))
    >>> len(system.variables), len(system.rows)
    (32, 94)
    >>> row = next(row for row in system.rows if row.origin == "apply")
    >>> [(system.variables[i], c) for i, c in row.terms], row.lo, row.hi
    ([('ly0.t', Fraction(-1, 1)), ('ly1.t', Fraction(1, 1))], Fraction(1, 5), Fraction(3, 5))
    """
    variables = model.variables
    index = {n: i for i, n in enumerate(variables)}
    rows = list(_implicit_rows(model, index))
    for con in model.constraints:
        rows += _constraint_rows(con, index, model.gap)
    for req in model.requirements:  # generated from the points the model has now
        rows += _requirement_rows(req, index, model)
    if freezes:
        rows += _freeze_rows(model, index)
    resolution = tuple((f"{c.id}.v", step) for c in model.control_points
                       if (step := model.parameter[c.parameter].resolution) is not None)
    return LinearSystem(variables, tuple(rows), resolution, 1 / model.fps)


def recompile(model: Model, previous: Model) -> LinearSystem:
    """``model``'s system, editing ``previous``'s compiled one in place when only
    constraints and freezes differ: every unchanged constraint keeps its rows (the
    same objects), only the changed ones are lowered — the same rows, in the same
    order, as :func:`compile_model` (a session's edit then costs what it changes).

    Parameters
    ----------
    model
        The edited model.
    previous
        The model before the edit (its system is used only if already compiled).

    Returns
    -------
    LinearSystem
        Equal to ``compile_model(model)``.
    """
    old = previous.__dict__.get("system")
    if old is None or "system" in model.__dict__ or not _same_frame(model, previous):
        return model.system
    index = old.index
    by_origin: dict[str, list[Row]] = {}
    implicit: list[Row] = []
    for row in old.rows:
        if row.source is Source.IMPLICIT:
            implicit.append(row)
        elif row.source is Source.CONSTRAINT:
            by_origin.setdefault(row.origin, []).append(row)
    before = {c.id: c for c in previous.constraints}
    rows = implicit
    for con in model.constraints:
        same = before.get(con.id) == con and con.id in by_origin
        rows += by_origin[con.id] if same else _constraint_rows(con, index, model.gap)
    for req in model.requirements:
        rows += by_origin.get(req.id, [])
    rows += _freeze_rows(model, index)
    system = LinearSystem(old.variables, tuple(rows), old.resolution, old.frame)
    system.carry_csr(old)
    return system


def _same_frame(model: Model, previous: Model) -> bool:
    """Do the implicit and requirement rows of both models agree (same points, same
    parameters, same timing and requirements)?"""
    return (model.control_points == previous.control_points
            and model.parameters == previous.parameters
            and model.duration == previous.duration and model.gap == previous.gap
            and model.fps == previous.fps and model.requirements == previous.requirements)


def _implicit_rows(model: Model, index: Mapping[str, int]) -> Iterator[Row]:
    one = Fraction(1)
    for c in model.control_points:
        p = model.parameter[c.parameter]
        yield Row(((index[f"{c.id}.t"], one),), Fraction(0), model.duration,
                  f"time:{c.id}", Source.IMPLICIT)
        yield Row(((index[f"{c.id}.v"], one),), p.lo, p.hi, f"value:{c.id}", Source.IMPLICIT)
    gap = model.gap
    for cps in model.cps_by_parameter.values():
        for a, b in itertools.pairwise(cps):
            ia, ib = index[f"{a.id}.t"], index[f"{b.id}.t"]
            terms: tuple[tuple[int, Fraction], ...] = (
                ((ia, -one), (ib, one)) if ia < ib else ((ib, one), (ia, -one)))
            yield Row(terms, gap, None, f"order:{a.id}<{b.id}", Source.IMPLICIT)


def _constraint_rows(con: Constraint, index: Mapping[str, int], gap: Fraction) -> list[Row]:
    return [Row(tuple(sorted((index[n], c) for n, c in spec.terms)), spec.lo, spec.hi, con.id,
                Source.CONSTRAINT, con.TYPE) for spec in con.row_specs(gap)]


def _requirement_rows(req: Requirement, index: Mapping[str, int], model: Model) -> list[Row]:
    return [Row(tuple(sorted((index[n], c) for n, c in spec.terms)), spec.lo, spec.hi, req.id,
                Source.CONSTRAINT, req.TYPE) for spec in req.row_specs(model)]


def _freeze_rows(model: Model, index: Mapping[str, int]) -> list[Row]:
    values = model.assignment()
    one = Fraction(1)
    return [Row(((index[name], one),), values[name], values[name], f"frozen:{name}",
                Source.FROZEN) for name in sorted(model.frozen_variables, key=index.__getitem__)]
