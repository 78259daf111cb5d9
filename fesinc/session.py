"""The editing session: the paper's state ``<S, C, A, D>`` and the operations on it.

A :class:`Session` holds a model (strategy ``S``, constraints ``C`` with the
freezes, animation ``A``), a backend and the domains ``D`` of every variable.
Every operation is a transaction: it builds the new model, asks the backend
whether the constraints are still consistent, computes the new domains, re-solves
the animation by the strategy (with ``closest``, an animation that still
satisfies everything is kept as it is) and only then commits the new state and
pushes the old one on the undo stack. A refused operation raises
:class:`~fesinc.errors.InconsistentError` whose ``conflict`` names a conflicting
set of row origins (irreducible when the backend's conflicts are, or after a
deletion filter), and leaves model, domains, backend and history exactly as they
were. A move never changes the system (the domains keep the CP order), so it
reuses the domains: a drag costs a clamp and a re-solve.

With a backend that certifies (``lp``, ``exact``), the domains carry their
certificates, and an edit costs what it changes: the model's rows are edited in
place (:func:`~fesinc.model.animation.recompile`), every end whose proof uses no
removed row and whose witness still solves the edited rows keeps its certificate,
only the others are certified again on neighbourhoods of the edit, and a refusal's
conflict comes from the Farkas certificate of the edit's neighbourhood
(:mod:`fesinc.backends._update`) — the same domains as a computation from scratch.
"""

from __future__ import annotations

import bisect
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from fesinc.api import backend_for
from fesinc.backends.base import (
    Backend,
    CertifyingBackend,
    DomainKind,
    Domains,
    Status,
    deletion_filter,
    refusal,
    requirements,
)
from fesinc.backends.registry import accepting, ensure_accepts, get
from fesinc.blocks import find_block, remove_cps, remove_instance
from fesinc.blocks import insert_block as insert_block_into
from fesinc.errors import FesincError, InconsistentError, ModelError
from fesinc.io.jsonformat import generated_constraint_id, load, rebase_audio, save
from fesinc.model.animation import (
    BlockInstance,
    ControlPoint,
    Model,
    Strategy,
    check_id,
    recompile,
)
from fesinc.model.constraints import Constraint, split_freeze
from fesinc.model.linear import LinearSystem, Row, Source, evaluate
from fesinc.model.numbers import NumberLike, fraction_text, to_fraction
from fesinc.model.requirements import Requirement
from fesinc.strategies import get_order, get_value, resolve

if TYPE_CHECKING:
    from fesinc.backends._update import Edit

FILTER_LIMIT = 64
"""Conflicts up to this size from a backend without irreducible conflicts are reduced
by a deletion filter (one feasibility check per origin)."""
SHIFT = "shift:group"
"""The name of the common-shift column :meth:`Session.group_domain` adds."""
FIT_TRIES = 8
"""Starts without a collision :meth:`Session.insert_block_fitting` tries before refusing."""


class InstanceWarning(UserWarning):
    """Deleting one control point of a block instance (the instance loses the point)."""


@dataclass(frozen=True)
class MoveResult:
    """What a move did: the values asked for, the values used after clamping each into
    its domain, and the other variables the re-solve moved."""

    requested: dict[str, Fraction]
    applied: dict[str, Fraction]
    changed: tuple[str, ...]


@dataclass(frozen=True)
class _State:
    """One state of the session. In the undo/redo history beyond
    :attr:`Session.history_kept` steps from the present, ``domains`` is ``None`` (the
    certificates are most of a state's memory) until the state is restored."""

    model: Model
    backend: Backend
    domains: Domains | None


def _edit_since(before: _State | None, model: Model, backend: Backend) -> Edit | None:
    """What changed in the rows from ``before`` to ``model``, when the backend is the same
    (its certificates can be carried over), else ``None``."""
    from fesinc.backends._update import edit_between

    if before is None or before.backend is not backend:
        return None
    return edit_between(before.model.system, model.system)


def _origins_conflict(system: LinearSystem, backend: Backend,
                      candidates: tuple[str, ...]) -> tuple[str, ...]:
    """Shrink an infeasible set of origins until dropping any one makes it feasible
    (by ``backend``'s judgement)."""
    def infeasible(trial: list[str]) -> list[str] | None:
        refuted = trial and backend.feasible(system.only(trial)).status is Status.INFEASIBLE
        return trial if refuted else None

    return deletion_filter(candidates, infeasible)


class Session:
    """An editing session on one model; see the module docstring for the guarantees.

    ``backend`` is a name, an instance or ``None`` (the configured default). A model
    whose constraints are inconsistent is refused (:class:`InconsistentError`); one
    whose animation breaks its (consistent) constraints is re-solved at once.
    ``dirty`` is true when the state differs from the one last loaded or saved.

    Parameters
    ----------
    model
        The model to edit.
    backend
        A backend name, an instance, or ``None`` for the configured one (argument >
        ``FESINC_BACKEND`` > ``fesinc.toml`` > ``[tool.fesinc]`` > ``lp``).
    path
        The file :meth:`save` writes by default (``None``: none yet).

    Raises
    ------
    InconsistentError
        The model's constraints contradict each other (with the conflicting ids).
    UnknownBackendError, BackendUnavailableError
        ``backend`` names no registered backend, or one that cannot run here.

    Examples
    --------
    >>> from fesinc import Session
    >>> s = Session.load("examples/smile.json")
    >>> s.move("ly1", t=1).applied["ly1.t"]
    Fraction(1, 1)
    >>> s.undo(), s.dirty
    (True, False)
    """

    def __init__(self, model: Model, backend: str | Backend | None = None,
                 path: str | os.PathLike[str] | None = None) -> None:
        b = backend_for(backend, model)
        self._path = Path(path) if path is not None else None
        self._undo: list[tuple[str, _State]] = []
        self._redo: list[tuple[str, _State]] = []
        self._state = self._solved(model, b, "opening the model")
        self._saved: _State | None = self._state if self._state.model is model else None

    @classmethod
    def load(cls, path: str | os.PathLike[str], backend: str | Backend | None = None) -> Session:
        """A session on the model file ``path`` (saved back there by default).

        Parameters
        ----------
        path
            A model file in fesinc's JSON format.
        backend
            As for :class:`Session`.

        Returns
        -------
        Session
            The session, with the file's domains computed.

        Raises
        ------
        FormatError
            The file cannot be read or is not a valid model (file and JSON path named).
        InconsistentError
            The file's constraints contradict each other.
        """
        return cls(load(path), backend, path)

    # --- reading the state -------------------------------------------------------------------

    @property
    def model(self) -> Model:
        """The current model: animation, constraints, freezes, strategy, instances."""
        return self._state.model

    @property
    def domains(self) -> Domains:
        """The domains of every variable under the current constraints and freezes."""
        assert self._state.domains is not None  # the present state always has them
        return self._state.domains

    @property
    def backend(self) -> Backend:
        """The backend that decides consistency and computes the domains."""
        return self._state.backend

    @property
    def strategy(self) -> Strategy:
        """The strategy the re-solves follow (the model's)."""
        return self._state.model.strategy

    @property
    def path(self) -> Path | None:
        """The file :meth:`save` writes by default, or ``None``."""
        return self._path

    @property
    def dirty(self) -> bool:
        """Whether the state differs from the one last loaded or saved."""
        return self._state is not self._saved

    @property
    def can_undo(self) -> bool:
        """Whether :meth:`undo` has an operation to revert."""
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        """Whether :meth:`redo` has an undone operation to replay."""
        return bool(self._redo)

    @property
    def history(self) -> tuple[str, ...]:
        """Labels of the operations that ``undo`` would revert, oldest first."""
        return tuple(label for label, _ in self._undo)

    @property
    def future(self) -> tuple[str, ...]:
        """Labels of the operations that ``redo`` would replay, next first."""
        return tuple(label for label, _ in reversed(self._redo))

    @property
    def instances(self) -> tuple[BlockInstance, ...]:
        """The block instances of the model, in insertion order."""
        return self._state.model.instances

    def instance_of(self, cp_id: str) -> BlockInstance | None:
        """The block instance ``cp_id`` belongs to (ask before deleting one of its CPs).

        Parameters
        ----------
        cp_id
            A control point id.

        Returns
        -------
        BlockInstance or None
            Its instance, or ``None`` when it belongs to none.
        """
        return self._state.model.instance_of(cp_id)

    # --- the transaction ---------------------------------------------------------------------

    def _consistent(self, model: Model, backend: Backend, what: str,
                    before: _State | None = None, edit: Edit | None = None) -> Domains:
        """The domains of ``model``, or :class:`InconsistentError` with a conflict.

        A backend that certifies gives certified domains; after an edit (``before``:
        the state it starts from, same backend) they are carried over from the
        previous certificates, recomputing only the ends the edit can have moved
        (:mod:`fesinc.backends._update`); ``edit`` is what changed since ``before``."""
        system = model.system
        ensure_accepts(backend, system)
        certifies = (backend.capabilities.certifies and isinstance(backend, CertifyingBackend)
                     and backend.capabilities.kind_for(system) is DomainKind.EXACT)
        if certifies and before is not None and before.domains is not None \
                and edit is not None:
            from fesinc.backends._update import Refused, updated_domains

            try:
                carried = updated_domains(before.domains, system, edit, backend=backend.name)
            except Refused as refused:
                raise InconsistentError(f"{what} would make the constraints inconsistent",
                                        conflict=refused.conflict,
                                        explained_by=backend.name) from None
            if carried is not None:
                return carried
        d = (backend.domains(system, certify=True) if certifies  # type: ignore[call-arg]
             else backend.domains(system))
        if d.status is Status.INFEASIBLE:
            conflict, by = self._conflict(system, backend, d)
            raise InconsistentError(f"{what} would make the constraints inconsistent",
                                    conflict=conflict, explained_by=by)
        return d

    @staticmethod
    def _conflict(system: LinearSystem, backend: Backend, d: Domains,
                  ) -> tuple[tuple[str, ...], str]:
        """The conflicting origins and the backend that found them: the backend's own
        when it promises irreducible ones; else its set (or the whole system) reduced by
        an available backend that explains irreducibly; else its set shrunk by a
        deletion filter with its own judgement; else none — never a guess."""
        found = d.conflict or backend.feasible(system).conflict
        if found and backend.capabilities.irreducible:
            return tuple(found), backend.name
        within = system.only(found) if found else system
        for name in accepting(within):
            other = get(name)
            if other.capabilities.irreducible and other.name != backend.name:
                explained = other.feasible(within)
                if explained.status is Status.INFEASIBLE and explained.conflict:
                    return tuple(explained.conflict), other.name
        if found and len(found) <= FILTER_LIMIT:
            return _origins_conflict(system, backend, tuple(found)), backend.name
        return tuple(found), backend.name

    def _solved(self, model: Model, backend: Backend, what: str,
                before: _State | None = None) -> _State:
        """``model`` checked, with its domains, re-solved by its strategy. After an edit
        of ``before`` (same backend), only the rows the edit added and those of the
        values it changed can be broken: the re-solve checks those."""
        suspects = None
        edit = _edit_since(before, model, backend)
        d = self._consistent(model, backend, what, before, edit)
        if edit is not None and before is not None:
            old, new = before.model.assignment(), model.assignment()
            names = model.system.variables
            moved = {name for name, x in new.items() if old[name] != x}
            bad = {v.origin for v in evaluate(LinearSystem(names, edit.added), new)}
            broken = [row for row in edit.added if row.origin in bad]
            if not moved and not broken and get_value(model.strategy.value).keeps_previous:
                # nothing is broken and the choice keeps what is feasible: the engine
                # would keep every value (its shortcut), so it is not asked
                return _State(model, backend, d)
            suspects = moved | {names[i] for row in broken for i, _ in row.terms}
        return _State(resolve(model, model.strategy, backend, domains=d,
                              suspects=suspects).model, backend, d)

    def _apply(self, label: str, model: Model) -> Model:
        """Check, compute domains, re-solve and commit ``model``; returns the committed
        model. Nothing changes when any step raises. The new model's rows are the
        current ones edited in place where only constraints and freezes changed."""
        before = self._state
        if "system" not in model.__dict__:
            model.__dict__["system"] = recompile(model, before.model)
        state = self._solved(model, before.backend, label, before)
        self._commit(label, state)
        return state.model

    def _commit(self, label: str, state: _State) -> None:
        self._undo.append((label, self._state))
        self._redo.clear()
        self._state = state
        self._lighten(self._undo)

    # --- operations ----------------------------------------------------------------------------

    def move(self, cp_id: str, t: NumberLike | None = None,
             v: NumberLike | None = None) -> MoveResult:
        """Move a CP: the time (then the value) is clamped into its domain given what is
        placed before it, then the rest of the animation is re-solved by the strategy
        with them fixed. Moving a frozen coordinate leaves it where it is (its domain is
        its value); a move that changes nothing adds no history.

        Parameters
        ----------
        cp_id
            The control point to move.
        t, v
            The requested time and value (``None``: keep that coordinate); numbers,
            exact decimals as text, or ``Fraction``.

        Returns
        -------
        MoveResult
            What was requested, what was applied after clamping, and which other
            variables the re-solve changed.

        Raises
        ------
        ModelError
            No such control point, or neither ``t`` nor ``v`` given.
        """
        model = self._state.model
        cp = model.cp.get(cp_id)
        if cp is None:
            raise ModelError(f"no control point '{cp_id}'", where="move")
        requested: dict[str, Fraction] = {}
        if t is not None:
            requested[f"{cp_id}.t"] = to_fraction(t, "t")
        if v is not None:
            requested[f"{cp_id}.v"] = to_fraction(v, "v")
        if not requested:
            raise ModelError("give a time t, a value v or both", where="move")
        st = self._state
        sol = resolve(model, model.strategy, st.backend, targets=requested, domains=st.domains,
                      suspects=requested)
        moved = sol.model.cp[cp_id]
        applied = {name: moved.t if name.endswith(".t") else moved.v for name in requested}
        if sol.changed:
            self._commit(f"move {cp_id}", _State(sol.model, st.backend, st.domains))
        return MoveResult(requested, applied, tuple(n for n in sol.changed if n not in applied))

    def add_cp(self, parameter: str, t: NumberLike, v: NumberLike, id: str | None = None) -> str:
        """Add a control point.

        Parameters
        ----------
        parameter
            The parameter the point belongs to.
        t, v
            Its time and value.
        id
            Its id; ``None`` generates ``<parameter>_<k>``.

        Returns
        -------
        str
            The new point's id.

        Raises
        ------
        ModelError
            Unknown parameter, an id that is taken or malformed, or a point the model
            refuses (outside the range or the duration).
        InconsistentError
            The constraints would contradict each other; nothing changes.
        """
        model = self._state.model
        if parameter not in model.parameter:
            raise ModelError(f"unknown parameter '{parameter}' (parameters: "
                             f"{', '.join(model.parameter)})", where="add_cp")
        taken = set(model.cp) | set(model.constraint)
        if id is None:
            k = 1
            while f"{parameter}_{k}" in taken:
                k += 1
            id = f"{parameter}_{k}"
        elif id in taken:
            raise ModelError(f"id '{id}' is taken", where="add_cp")
        check_id(id, "control point")
        cp = ControlPoint(id=id, parameter=parameter, t=to_fraction(t, "t"),
                          v=to_fraction(v, "v"))
        self._apply(f"add {id}", replace(model, control_points=(*model.control_points, cp)))
        return id

    def delete_cp(self, cp_id: str, cascade: bool = False) -> None:
        """Delete a CP. Constraints naming it make this refuse (``ModelError`` listing
        them) unless ``cascade=True`` deletes them too. Deleting a point of a block
        instance warns (:class:`InstanceWarning`) and removes it from the instance.

        Parameters
        ----------
        cp_id
            The control point to delete.
        cascade
            Also delete the constraints that name it.

        Raises
        ------
        ModelError
            No such point, or constraints name it and ``cascade`` is false.
        InconsistentError
            The constraints would contradict each other; nothing changes.
        """
        model = self._state.model
        new = remove_cps(model, [cp_id], cascade=cascade)
        inst = model.instance_of(cp_id)
        self._apply(f"delete {cp_id}", new)
        if inst is not None:
            warnings.warn(f"deleted control point '{cp_id}' of block instance '{inst.name}'; "
                          "the instance keeps its other points", InstanceWarning, stacklevel=2)

    def add_constraint(self, c: Constraint) -> str:
        """Add a constraint.

        Parameters
        ----------
        c
            The constraint; an empty id gets a generated one.

        Returns
        -------
        str
            The constraint's id.

        Raises
        ------
        ModelError
            A constraint with that id exists, or it names an unknown control point.
        InconsistentError
            It contradicts the others (the irreducible conflict is named); nothing
            changes.
        """
        model = self._state.model
        if not c.id:
            c = replace(c, id=generated_constraint_id(c, set(model.constraint) | set(model.cp)))
        if c.id in model.constraint:
            raise ModelError(f"a constraint '{c.id}' exists already", where="add_constraint")
        self._apply(f"add constraint {c.id}", model.with_constraints((*model.constraints, c)))
        return c.id

    def delete_constraint(self, cid: str) -> None:
        """Delete a constraint (and its mention in a block instance).

        Parameters
        ----------
        cid
            The constraint's id.

        Raises
        ------
        ModelError
            No constraint ``cid``.
        """
        model = self._state.model
        if cid not in model.constraint:
            raise ModelError(f"no constraint '{cid}'", where="delete_constraint")
        instances = tuple(replace(i, constraints=tuple(x for x in i.constraints if x != cid))
                          for i in model.instances)
        new = replace(model, constraints=tuple(c for c in model.constraints if c.id != cid),
                      instances=instances)
        self._apply(f"delete constraint {cid}", new)

    def modify_constraint(self, cid: str, c: Constraint) -> None:
        """Replace constraint ``cid`` by ``c`` (which keeps the id ``cid``).

        Parameters
        ----------
        cid
            The constraint to replace.
        c
            The new constraint; its id is empty or ``cid``.

        Raises
        ------
        ModelError
            No constraint ``cid``, or ``c`` has another id.
        InconsistentError
            The new constraint contradicts the others; nothing changes.
        """
        model = self._state.model
        if cid not in model.constraint:
            raise ModelError(f"no constraint '{cid}'", where="modify_constraint")
        if c.id not in ("", cid):
            raise ModelError(f"the new constraint's id '{c.id}' differs from '{cid}'",
                             where="modify_constraint")
        c = replace(c, id=cid)
        new = model.with_constraints(c if x.id == cid else x for x in model.constraints)
        self._apply(f"modify constraint {cid}", new)

    def freeze(self, entry: str, *more: str) -> None:
        """Freeze CPs (``"ly0"``: both coordinates) or single coordinates (``"ly0.t"``),
        all in one operation; entries frozen already are left as they are.

        Parameters
        ----------
        entry, *more
            ``"ID"`` or ``"ID.t"`` / ``"ID.v"``.

        Raises
        ------
        ModelError
            No such control point.
        InconsistentError
            Never for freezing at the current values, which satisfy the constraints.
        """
        model = self._state.model
        frozen = list(model.frozen)
        for e in (entry, *more):
            cp, coord = self._entry(e)
            if cp in frozen or e in frozen:
                continue
            if coord is None:
                frozen = [x for x in frozen if x not in (f"{cp}.t", f"{cp}.v")]
            frozen.append(e)
        if frozen == list(model.frozen):
            return
        label = f"freeze {entry}" + (f" and {len(more)} more" if more else "")
        self._apply(label, replace(model, frozen=tuple(frozen)))

    def unfreeze(self, entry: str, *more: str) -> None:
        """Unfreeze CPs (both coordinates) or single coordinates, in one operation.

        Parameters
        ----------
        entry, *more
            ``"ID"`` or ``"ID.t"`` / ``"ID.v"``.

        Raises
        ------
        ModelError
            No such control point, or the entry is not frozen.
        """
        model = self._state.model
        frozen = list(model.frozen)
        for e in (entry, *more):
            cp, coord = self._entry(e)
            if coord is None:
                new = [x for x in frozen if x not in (cp, f"{cp}.t", f"{cp}.v")]
            elif e in frozen:
                new = [x for x in frozen if x != e]
            elif cp in frozen:
                other = f"{cp}.{'v' if coord == 't' else 't'}"
                new = [other if x == cp else x for x in frozen]
            else:
                new = frozen
            if new == frozen:
                raise ModelError(f"'{e}' is not frozen", where="unfreeze")
            frozen = new
        label = f"unfreeze {entry}" + (f" and {len(more)} more" if more else "")
        self._apply(label, replace(model, frozen=tuple(frozen)))

    def _entry(self, entry: str) -> tuple[str, str | None]:
        cp, coord = split_freeze(entry)
        if cp not in self._state.model.cp:
            raise ModelError(f"no control point '{cp}'", where=entry)
        return cp, coord

    def insert_block(self, block: Model | str | os.PathLike[str], at: NumberLike | None = None,
                     prefix: str | None = None, *, after: str | None = None,
                     controls: Mapping[str, NumberLike] | None = None) -> BlockInstance:
        """Insert a block (a model, the name of an embedded or library block, or a
        file) at time ``at``, or right after an instance; refused when the result is
        inconsistent.

        Parameters
        ----------
        block
            A block model, the name of a block embedded in the model or in the library
            (``"smile"``, ``"blink"``, ``"brow_raise"``), or a block file.
        at
            The time, in seconds, the block's time 0 goes to (``None`` with ``after``:
            ``min_gap`` after that instance's last point).
        prefix
            Prefix of the new CP and constraint ids (``None``: generated from the name).
        after
            An instance to follow: transition constraints keep every shared parameter
            continuous (:func:`fesinc.expressions.transitions`).
        controls
            ``intensity`` / ``tempo`` / ``exaggerate`` of the new instance (1: the block
            as written); see :mod:`fesinc.model.controls`.

        Returns
        -------
        BlockInstance
            The new instance, with the ids of its CPs and constraints.

        Raises
        ------
        ModelError
            Unknown block or instance, clashing ids, times beyond the duration, no
            ``at`` and no ``after``, or a control out of its range.
        InconsistentError
            The result's constraints would contradict each other; nothing changes.
        """
        from fesinc.expressions import insertion

        model = self._state.model
        b = find_block(model, block)
        new = insertion(model, b, at, prefix, after=after, controls=controls)
        inst = new.instances[-1]
        self._apply(f"insert {b.name} as {inst.name}", new)
        return inst

    def delete_instance(self, name: str, cascade: bool = False) -> None:
        """Delete a block instance: its CPs, its constraints (and, with ``cascade``, other
        constraints that name its CPs; without, those make this refuse).

        Parameters
        ----------
        name
            The instance's name.
        cascade
            Also delete other constraints naming its CPs.

        Raises
        ------
        ModelError
            No such instance, or other constraints name its CPs and ``cascade`` is false.
        """
        self._apply(f"delete instance {name}",
                    remove_instance(self._state.model, name, cascade=cascade))

    def set_controls(self, name: str, controls: Mapping[str, NumberLike]) -> None:
        """Set instance ``name``'s controls, regenerating its constraints in one
        transaction (:func:`fesinc.expressions.with_controls`); a control left out is 1.

        Parameters
        ----------
        name
            The instance.
        controls
            ``{"intensity": 1.2, "tempo": 0.8, "exaggerate": 1.5}`` (any subset).

        Raises
        ------
        ModelError
            No such instance, its block cannot be found, or a control is unknown or out
            of its range.
        InconsistentError
            The new constraints contradict the others: the message names the instance,
            the conflict the rows' origins; nothing changes.
        """
        from fesinc.expressions import with_controls

        values = {k: to_fraction(v, k) for k, v in controls.items()}
        new = with_controls(self._state.model, name, values)
        shown = ", ".join(f"{k} {fraction_text(v)}" for k, v in values.items()) or "none"
        try:
            self._apply(f"controls of {name}", new)
        except InconsistentError as exc:
            raise InconsistentError(f"controls {shown} of instance '{name}' would make the "
                                    "constraints inconsistent", conflict=exc.conflict) from None

    def add_requirement(self, requirement: Requirement) -> str:
        """Add a motion requirement (its rows are generated from the points, always).

        Parameters
        ----------
        requirement
            A :class:`~fesinc.model.requirements.Symmetric` or
            :class:`~fesinc.model.requirements.MaxSpeed`.

        Returns
        -------
        str
            Its id.

        Raises
        ------
        ModelError
            Its id is taken, or it names an unknown parameter.
        InconsistentError
            It contradicts the constraints (the requirement's id is in the conflict);
            nothing changes.
        """
        model = self._state.model
        self._apply(f"add requirement {requirement.id}",
                    replace(model, requirements=(*model.requirements, requirement)))
        return requirement.id

    def delete_requirement(self, rid: str) -> None:
        """Delete a motion requirement and every row it generated.

        Parameters
        ----------
        rid
            The requirement's id.

        Raises
        ------
        ModelError
            No requirement ``rid``.
        """
        model = self._state.model
        if rid not in model.requirement:
            raise ModelError(f"no requirement '{rid}'", where="delete_requirement")
        self._apply(f"delete requirement {rid}", replace(
            model, requirements=tuple(r for r in model.requirements if r.id != rid)))

    def set_strategy(self, strategy: Strategy) -> None:
        """Use ``strategy`` for the following re-solves (the animation is kept).

        Parameters
        ----------
        strategy
            The new strategy.

        Raises
        ------
        ModelError
            Its order or value choice is not registered.
        """
        get_value(strategy.value)
        if isinstance(strategy.order, str):
            get_order(strategy.order)
        st = self._state
        if strategy == st.model.strategy:
            return
        new = replace(st.model, strategy=strategy)
        self._commit("set strategy", _State(new, st.backend, st.domains))

    def set_backend(self, name: str | Backend) -> None:
        """Use another backend; its domains replace the current ones.

        Parameters
        ----------
        name
            A backend name or instance.

        Raises
        ------
        UnknownBackendError, BackendUnavailableError
            No such backend, or it cannot run here.
        UnsupportedConstraintError
            It cannot take the model's constraints.
        """
        st = self._state
        b = backend_for(name, st.model)
        d = self._consistent(st.model, b, f"switching to backend '{b.name}'")
        self._commit(f"backend {b.name}", _State(st.model, b, d))

    # --- groups and fitting (the editor's multi-selection; each its own transaction) -----------

    def group_domain(self, variables: Sequence[str]) -> tuple[Fraction | None, Fraction | None]:
        """The domain of a common shift ``d`` of ``variables``: every ``x`` moved to ``x + d``.

        It is the projection of the feasible set onto ``d`` once each variable is tied
        to ``x0 + d`` (one new column, one equality row per variable): every ``d``
        inside can be completed into a valid animation. Computed by ``lp`` when it
        takes the model (else the session's backend); nothing changes.

        Parameters
        ----------
        variables
            ``"ID.t"`` / ``"ID.v"`` names (at least one).

        Returns
        -------
        tuple
            ``(lo, hi)`` of the shift (``None``: unbounded); ``lo <= 0 <= hi``.

        Raises
        ------
        ModelError
            No variable given, or one that is not in the model.
        """
        system, _ = self._shift_system(variables)
        d = self._shift_backend(system).domains(system)
        if not d.feasible:  # cannot happen for a consistent model: d = 0 is a solution
            raise FesincError(f"the shift of {', '.join(variables)} has no domain")
        return d.bounds[SHIFT]

    def group_why(self, variables: Sequence[str], end: str) -> tuple[str, ...]:
        """The origins that stop a common shift of ``variables`` at its ``end`` ("lo"/"hi"):
        the rows of that end's proof from certified ``lp`` domains, without the rows that
        tie the variables to the shift (origins ``group:VAR``).

        Parameters
        ----------
        variables
            ``"ID.t"`` / ``"ID.v"`` names.
        end
            ``"lo"`` or ``"hi"``.

        Returns
        -------
        tuple of str
            Constraint ids and implicit origins; empty for an infinite end.

        Raises
        ------
        ModelError
            No or unknown variables, or an ``end`` that is not "lo" or "hi".
        """
        if end not in ("lo", "hi"):
            raise ModelError("end must be 'lo' or 'hi'", where="group")
        from fesinc.backends._certify import certify_domains

        system, _ = self._shift_system(variables)
        lp = get("lp")
        if not isinstance(lp, CertifyingBackend):  # pragma: no cover - lp certifies
            raise FesincError("the lp backend cannot certify here")
        side: Literal["lo", "hi"] = "lo" if end == "lo" else "hi"
        if system.is_difference_only:  # shortest paths: every end at once, cheaply
            origins = lp.domains(system, certify=True).why(SHIFT, side)
        else:  # the shift's own end only (the rest of the model's would cost seconds)
            got = certify_domains(system, backend=lp.name, only=[SHIFT])
            cert = got.certificates[SHIFT][0 if side == "lo" else 1] if got.feasible else None
            origins = () if cert is None else cert.origins
        return tuple(o for o in origins if not o.startswith("group:"))

    def _shift_system(self, variables: Sequence[str]) -> tuple[LinearSystem, dict[str, Fraction]]:
        model = self._state.model
        if not variables:
            raise ModelError("select at least one coordinate", where="group")
        values = model.assignment()
        system = model.system
        unknown = [v for v in variables if v not in system.index]
        if unknown:
            raise ModelError(f"no variable {', '.join(unknown)}", where="group")
        n = len(system.variables)
        rows = [Row(((system.index[v], Fraction(1)), (n, Fraction(-1))), values[v], values[v],
                    f"group:{v}", Source.FIXED) for v in dict.fromkeys(variables)]
        shifted = replace(system, variables=(*system.variables, SHIFT),
                          rows=system.rows + tuple(rows))
        return shifted, {v: values[v] for v in variables}

    def _shift_backend(self, system: LinearSystem) -> Backend:
        lp = get("lp")
        return lp if refusal(lp.capabilities, requirements(system)) is None else \
            self._state.backend

    def shift_group(self, variables: Sequence[str], delta: NumberLike) -> MoveResult:
        """Move ``variables`` together by ``delta``, clamped to :meth:`group_domain`; the
        rest is re-solved by the strategy with them pinned (checked exactly).

        Parameters
        ----------
        variables
            ``"ID.t"`` / ``"ID.v"`` names.
        delta
            The requested shift.

        Returns
        -------
        MoveResult
            ``requested`` / ``applied`` per variable, and the other variables changed.

        Raises
        ------
        ModelError
            No or unknown variables.
        InconsistentError
            The pinned values cannot be completed (only at an end the backend's
            tolerance put a hair outside); nothing changes.
        """
        d = to_fraction(delta, "delta")
        lo, hi = self.group_domain(variables)
        applied = d if lo is None else max(d, lo)
        applied = applied if hi is None else min(applied, hi)
        _, start = self._shift_system(variables)
        requested = {v: x + d for v, x in start.items()}
        fixed = {v: x + applied for v, x in start.items()}
        return self._pinned(f"move {len(start)} coordinates", requested, fixed)

    def _pinned(self, label: str, requested: dict[str, Fraction],
                fixed: dict[str, Fraction]) -> MoveResult:
        """Re-solve with ``fixed`` pinned and commit (the system is unchanged: the domains
        stay); refused with the conflict when the pins cannot be completed."""
        st = self._state
        model = st.model
        try:
            result = st.backend.feasible(model.system, fixed)
        except FesincError:
            result = None
        if result is not None and result.status is Status.INFEASIBLE:
            system = model.system.with_fixed(fixed)
            refused = Domains(Status.INFEASIBLE, st.backend.name, self.domains.kind,
                              conflict=result.conflict)
            conflict, by = self._conflict(system, st.backend, refused)
            raise InconsistentError(f"{label} would break the constraints",
                                    conflict=conflict, explained_by=by)
        try:
            sol = resolve(model, model.strategy, st.backend, fixed=fixed, domains=st.domains,
                          suspects=fixed)
        except InconsistentError:
            raise
        except FesincError as exc:
            raise InconsistentError(f"{label} cannot be completed: {exc}", conflict=()) from None
        if sol.model.system.rows != model.system.rows:  # a key passed another: new order rows
            self._apply(label, sol.model)
        elif sol.changed:
            self._commit(label, _State(sol.model, st.backend, st.domains))
        return MoveResult(requested, dict(fixed),
                          tuple(n for n in sol.changed if n not in fixed))

    def scale_times(self, cps: Sequence[str], anchor: NumberLike, factor: NumberLike) -> MoveResult:
        """Retime control points about ``anchor``: each ``t`` becomes
        ``anchor + factor * (t - anchor)`` (ratios inside the selection kept); refused,
        with the conflicting constraints, when that breaks one.

        Parameters
        ----------
        cps
            Control point ids.
        anchor
            The time that stays put.
        factor
            The scale (positive).

        Returns
        -------
        MoveResult
            The times requested (= applied) and the other variables the re-solve changed.

        Raises
        ------
        ModelError
            Unknown points, or a factor that is not positive.
        InconsistentError
            The new times break the constraints; nothing changes.
        """
        model = self._state.model
        a, k = to_fraction(anchor, "anchor"), to_fraction(factor, "factor")
        if k <= 0:
            raise ModelError("the scale factor must be positive", where="factor")
        unknown = [c for c in cps if c not in model.cp]
        if unknown or not cps:
            raise ModelError(f"no control point {', '.join(unknown)}" if unknown
                             else "select at least one control point", where="scale")
        fixed = {f"{c}.t": a + k * (model.cp[c].t - a) for c in dict.fromkeys(cps)}
        return self._pinned(f"scale {len(fixed)} times", dict(fixed), fixed)

    def add_cps(self, points: Sequence[tuple[str, NumberLike, NumberLike]]) -> list[str]:
        """Add several control points in one transaction (paste): ``(parameter, t, v)``
        each, ids generated as ``<parameter>_<k>``.

        Parameters
        ----------
        points
            The new points.

        Returns
        -------
        list of str
            Their ids, in order.

        Raises
        ------
        ModelError
            An unknown parameter, or a point the model refuses (outside the duration or
            the range, or at the time of another key of its parameter).
        InconsistentError
            The constraints would contradict each other; nothing changes.
        """
        model = self._state.model
        if not points:
            raise ModelError("nothing to add", where="add_cps")
        taken = set(model.cp) | set(model.constraint)
        new: list[ControlPoint] = []
        for parameter, t, v in points:
            if parameter not in model.parameter:
                raise ModelError(f"unknown parameter '{parameter}'", where="add_cps")
            k = 1
            while f"{parameter}_{k}" in taken:
                k += 1
            taken.add(f"{parameter}_{k}")
            new.append(ControlPoint(id=f"{parameter}_{k}", parameter=parameter,
                                    t=to_fraction(t, "t"), v=to_fraction(v, "v")))
        self._apply(f"add {len(new)} points",
                    replace(model, control_points=(*model.control_points, *new)))
        return [c.id for c in new]

    def apply_model(self, label: str, model: Model) -> None:
        """Make ``model`` (built from the current one, e.g. by an importer) the state, as
        one operation: checked, its domains computed, re-solved, one undo step.

        Parameters
        ----------
        label
            The operation's name in the history.
        model
            The new model.

        Raises
        ------
        InconsistentError
            Its constraints contradict each other; nothing changes.
        """
        self._apply(label, model)

    def insert_block_fitting(self, block: Model | str | os.PathLike[str], at: NumberLike,
                             prefix: str | None = None) -> tuple[BlockInstance, Fraction]:
        """:meth:`insert_block`, but when a point of the block would land within the
        minimum gap of a key of its parameter, the block goes to the nearest start on
        the frame grid (``at + k/fps``) where none does.

        Parameters
        ----------
        block, at, prefix
            As for :meth:`insert_block`.

        Returns
        -------
        tuple
            The new instance and the start used (``at`` when nothing collided).

        Raises
        ------
        ModelError
            As :meth:`insert_block`, or no start in the animation fits.
        InconsistentError
            The block fits nowhere near without contradicting the constraints (the
            conflict of the nearest start that fits); nothing changes.
        """
        model = self._state.model
        b = find_block(model, block)
        start = to_fraction(at, "at")
        times: dict[str, list[Fraction]] = {}
        for cp in model.control_points:
            times.setdefault(cp.parameter, []).append(cp.t)
        for ts in times.values():
            ts.sort()
        gap = model.gap

        def fits(s: Fraction) -> bool:
            for cp in b.control_points:
                ts = times.get(cp.parameter, [])
                t = s + cp.t
                k = bisect.bisect_left(ts, t)
                if (k < len(ts) and ts[k] - t < gap) or (k > 0 and t - ts[k - 1] < gap):
                    return False
            return True

        step = 1 / model.fps
        tries = 0
        error: InconsistentError | None = None
        n = int(model.duration / step) + 1
        candidates = [start] + [start + sign * j * step for j in range(1, n + 1)
                                for sign in (1, -1)]
        for s in candidates:
            if not 0 <= s <= model.duration or not fits(s):
                continue
            try:
                new = insert_block_into(model, b, s, prefix)
                inst = new.instances[-1]
                self._apply(f"insert {b.name} as {inst.name}", new)
                return inst, s
            except InconsistentError as exc:
                error = error or exc
                tries += 1
                if tries >= FIT_TRIES:
                    break
        if error is not None:
            raise error
        raise ModelError(f"block '{b.name}' fits nowhere in the animation without a key "
                         f"closer than {fraction_text(gap)} s to another", where="insert")

    # --- history and files ---------------------------------------------------------------------

    def undo(self) -> bool:
        """Revert the last operation.

        Returns
        -------
        bool
            False when there was nothing to undo.
        """
        return self._step(self._undo, self._redo)

    def redo(self) -> bool:
        """Replay the last undone operation.

        Returns
        -------
        bool
            False when there was nothing to redo.
        """
        return self._step(self._redo, self._undo)

    def _step(self, source: list[tuple[str, _State]], target: list[tuple[str, _State]]) -> bool:
        if not source:
            return False
        label, state = source[-1]
        if state.domains is None:
            state = self._restored(state)
        source.pop()
        target.append((label, self._state))
        self._state = state
        self._lighten(target)
        return True

    #: How many undo (and redo) steps from the present keep their domains and
    #: certificates; older ones keep only their model, and their domains are carried
    #: over from the present state's when one of them is restored (as for any edit).
    history_kept: int = 8

    def _lighten(self, stack: list[tuple[str, _State]]) -> None:
        """Drop the domains of the step that has just moved beyond :attr:`history_kept`."""
        at = len(stack) - 1 - self.history_kept
        if at < 0 or stack[at][1].domains is None:
            return
        label, state = stack[at]
        light = replace(state, domains=None)
        stack[at] = (label, light)
        if self._saved is state:
            self._saved = light

    def _restored(self, state: _State) -> _State:
        """``state`` with its domains again: carried over from the present state's
        certificates when the backend is the same (an undo is an edit like any other),
        else computed afresh. They are the domains it had: they are exact."""
        model, present = state.model, self._state
        domains = self._consistent(model, state.backend, "restoring the history", present,
                                   _edit_since(present, model, state.backend))
        restored = replace(state, domains=domains)
        if self._saved is state:
            self._saved = restored
        return restored

    def _rebase_audio(self, target: Path) -> None:
        """Rewrite a relative ``audio`` (in the state and in the undo/redo history) so it
        names the same sound file from ``target`` as from the session's file."""
        def moved(state: _State) -> _State:
            m = state.model
            return replace(state, model=replace(m, audio=rebase_audio(m.audio, self._path,
                                                                      target)))

        self._undo = [(label, moved(st)) for label, st in self._undo]
        self._redo = [(label, moved(st)) for label, st in self._redo]
        self._state = moved(self._state)

    def save(self, path: str | os.PathLike[str] | None = None) -> Path:
        """Write the model atomically to ``path`` and make it the session's file.

        Parameters
        ----------
        path
            Where to write (``None``: the session's path).

        Returns
        -------
        Path
            The file written.

        Raises
        ------
        FesincError
            No path given and the session has none.
        """
        target = Path(path) if path is not None else self._path
        if target is None:
            raise FesincError("this session has no file yet: give save() a path")
        model = self._state.model
        audio = rebase_audio(model.audio, self._path, target)
        save(replace(model, audio=audio) if audio != model.audio else model, target)
        if audio != model.audio:
            self._rebase_audio(target)
        self._path = target
        self._saved = self._state
        return target
