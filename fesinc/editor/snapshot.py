"""The editing state the page draws, built from a session with what did not change reused.

Building the whole state anew costs about 0.1 s at 1000 control points (exact texts
of every coordinate and domain end, every constraint's sentence and JSON). The
model's objects are immutable, so an entry (a point, a constraint, a domain) is
rebuilt only when its object or what it depends on changed; the others are the
very objects of the previous state, which also makes :mod:`fesinc.editor.delta`'s
comparison of two states an identity check for them.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from fractions import Fraction
from functools import partial
from typing import Any

from fesinc import blocks
from fesinc.backends.base import refusal, requirements
from fesinc.backends.registry import registrations
from fesinc.io.jsonformat import constraint_to_json
from fesinc.model.animation import Model
from fesinc.model.numbers import fraction_text
from fesinc.session import Session

__all__ = ["Entries", "StateBuilder", "float_of", "strategy_lists", "text_of"]


def float_of(x: Fraction | None) -> float | None:
    """A domain end as a float (``None``, an infinite end, stays ``None``).

    Parameters
    ----------
    x
        The end.

    Returns
    -------
    float or None
        Its value.
    """
    return None if x is None else float(x)


def text_of(x: Fraction | None) -> str | None:
    """A domain end as exact text (``None``, an infinite end, stays ``None``).

    Parameters
    ----------
    x
        The end.

    Returns
    -------
    str or None
        Its exact text (:func:`fesinc.model.numbers.fraction_text`).
    """
    return None if x is None else fraction_text(x)


def strategy_lists() -> tuple[list[str], list[str]]:
    """The names of the registered variable orders and value choices.

    Returns
    -------
    tuple of list
        ``(orders, values)``.
    """
    from fesinc import strategies

    return list(strategies.orders()), list(strategies.values())


class Entries:
    """JSON entries by name, each rebuilt only when what it is made from changed."""

    def __init__(self) -> None:
        self._made: dict[Hashable, tuple[Any, Any]] = {}
        self._next: dict[Hashable, tuple[Any, Any]] = {}

    def get(self, name: Hashable, source: Any, make: Callable[[], Any]) -> Any:
        """The entry of ``name`` made from ``source`` (the previous one if ``source`` is
        the same or equal).

        Parameters
        ----------
        name
            The entry's name (a point's id, a variable...).
        source
            What the entry is made from (compared with ``is``, then ``==``).
        make
            Builds the entry.

        Returns
        -------
        Any
            The entry.
        """
        old = self._made.get(name)
        if old is not None and (old[0] is source or old[0] == source):
            self._next[name] = old
            return old[1]
        entry = make()
        self._next[name] = (source, entry)
        return entry

    def done(self) -> None:
        """Forget the entries not asked for since the last call (removed names)."""
        self._made, self._next = self._next, {}


class StateBuilder:
    """Builds :meth:`fesinc.editor.server.Editor.state`, reusing unchanged entries."""

    def __init__(self) -> None:
        self.constraints = Entries()
        self.bounds = Entries()
        self._parts: dict[str, tuple[tuple[Any, ...], Any]] = {}
        self._points: dict[str, tuple[Any, dict[str, Any]]] = {}  # id -> (point, entry)
        self._points_for: tuple[Any, ...] = ()

    def _part(self, name: str, sources: tuple[Any, ...], make: Callable[[], Any]) -> Any:
        """The part ``name`` made from ``sources``: the last one while they are the very
        same objects (the model's are immutable), else made anew."""
        old = self._parts.get(name)
        if old is not None and len(old[0]) == len(sources) and \
                all(a is b for a, b in zip(old[0], sources, strict=True)):
            return old[1]
        value = make()
        self._parts[name] = (sources, value)
        return value

    def model_state(self, s: Session) -> dict[str, Any]:
        """The part of the state that comes from the session: the animation, its domains,
        the history, the strategy and the backends.

        Parameters
        ----------
        s
            The session.

        Returns
        -------
        dict
            The fields, in the order of the page's ``STATE_SHAPE``.
        """
        model = s.model
        dom = s.domains
        orders, values = strategy_lists()
        strategy = model.strategy
        return {
            "can_undo": bool(s.can_undo),
            "can_redo": bool(s.can_redo),
            "undo_label": s.history[-1] if s.history else None,
            "redo_label": s.future[0] if s.future else None,
            "duration": float(model.duration),
            "fps": float(model.fps),
            "gap": float(model.gap),
            "parameters": self._part("parameters", (model.parameters,), lambda: [
                {"name": p.name, "lo": float(p.lo), "hi": float(p.hi),
                 "neutral": float(p.neutral), "fap": p.fap} for p in model.parameters]),
            "cps": self._part("cps", (model.control_points, model.frozen, model.instances),
                              partial(self._cps, model)),
            "constraints": self._part("constraints", (model.constraints, model.instances),
                                      partial(self._constraints, model)),
            "frozen": list(model.frozen),
            "domains": {"backend": dom.backend, "kind": dom.kind.value,
                        "feasible": dom.feasible, "conflict": list(dom.conflict),
                        "bounds": self._part("bounds", (dom.bounds,),
                                             partial(self._bounds, dom.bounds))},
            "strategy": {"order": strategy.order if isinstance(strategy.order, str)
                         else list(strategy.order),
                         "value": strategy.value, "seed": strategy.seed},
            "orders": orders,
            "values": values,
            # what the rows need and what each backend offers: one answer per system
            "backends": self._part("backends", (model.system,), partial(_backends, model)),
            "blocks": sorted(blocks.library()),
            "instances": self._part("instances", (model.instances,), lambda: [
                {"name": i.name, "block": i.block, "at": float(i.at),
                 "cps": list(i.control_points)} for i in model.instances]),
        }

    def _cps(self, model: Model) -> list[dict[str, Any]]:
        # the same freezes and instances: a point that is the very same object keeps its
        # entry; else its entry is rebuilt when the point or its freezes or instance differ
        context = (model.frozen, model.instances)
        same = len(self._points_for) == 2 and all(
            a is b for a, b in zip(self._points_for, context, strict=True))
        frozen: Any = None
        owner: dict[str, str] = {}
        out = []
        points: dict[str, tuple[Any, dict[str, Any]]] = {}
        for c in model.control_points:
            hit = self._points.get(c.id)
            if not (same and hit is not None and hit[0][0] is c):
                if frozen is None:
                    frozen = model.frozen_variables
                    owner = {cp: i.name for i in model.instances for cp in i.control_points}
                source = (c, f"{c.id}.t" in frozen, f"{c.id}.v" in frozen, owner.get(c.id))
                if hit is None or hit[0] != source:
                    hit = (source, _cp_entry(*source))
            points[c.id] = hit
            out.append(hit[1])
        self._points, self._points_for = points, context
        return out

    def _constraints(self, model: Model) -> list[dict[str, Any]]:
        owner = {c: i.name for i in model.instances for c in i.constraints}
        out = []
        for c in model.constraints:
            source = (c, owner.get(c.id))
            out.append(self.constraints.get(c.id, source, partial(_constraint_entry, *source)))
        self.constraints.done()
        return out

    def _bounds(self, bounds: Any) -> dict[str, dict[str, Any]]:
        out = {var: self.bounds.get(var, ends, partial(_bound_entry, *ends))
               for var, ends in bounds.items()}
        self.bounds.done()
        return out


def _cp_entry(c: Any, frozen_t: bool, frozen_v: bool, inst: str | None) -> dict[str, Any]:
    return {"id": c.id, "parameter": c.parameter, "t": float(c.t), "v": float(c.v),
            "t_text": fraction_text(c.t), "v_text": fraction_text(c.v),
            "frozen_t": frozen_t, "frozen_v": frozen_v, "instance": inst}


def _constraint_entry(c: Any, inst: str | None) -> dict[str, Any]:
    return {"id": c.id, "type": c.TYPE, "text": c.describe(), "cps": list(c.cps()),
            "json": constraint_to_json(c), "instance": inst}


def _bound_entry(lo: Fraction | None, hi: Fraction | None) -> dict[str, Any]:
    return {"lo": float_of(lo), "hi": float_of(hi), "lo_text": text_of(lo), "hi_text": text_of(hi)}


def _backends(model: Model) -> list[dict[str, Any]]:
    needs = requirements(model.system)
    out = []
    for reg in registrations():
        av = reg.availability()
        why = av.reason if not av.ok else refusal(reg.capabilities, needs)
        out.append({"name": reg.name, "usable": why is None, "why": why or "",
                    "kind": reg.capabilities.kind_for(model.system).value})
    return out
