"""The built-in variable orders.

Every order sorts all variables; ties (and everything an order does not look at)
fall back to time, then ``t`` before ``v``, then the model's CP order, so every
order is a total, deterministic order.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

from fesinc.backends._lowering import derived
from fesinc.model.constraints import split_variable
from fesinc.strategies.registry import SortKey, get_order, is_local, order

if TYPE_CHECKING:
    from fesinc.model.animation import Model


@order("time_first", local=True)
def time_first(model: Model) -> SortKey:
    """All times, then all values (each left to right)."""
    return lambda var: (0 if var.endswith(".t") else 1,)


@order("value_first", local=True)
def value_first(model: Model) -> SortKey:
    """All values, then all times (each left to right)."""
    return lambda var: (0 if var.endswith(".v") else 1,)


@order("left_to_right", local=True)
def left_to_right(model: Model) -> SortKey:
    """By the CP's current time, across parameters (a CP's ``t`` before its ``v``)."""
    cps = model.cp

    def key(var: str) -> tuple[Any, ...]:
        t = cps[split_variable(var)[0]].t
        return (float(t), t)

    return key


@order("by_parameter", local=True)
def by_parameter(model: Model) -> SortKey:
    """Parameter by parameter (in the model's parameter order), each left to right."""
    rank = {p.name: k for k, p in enumerate(model.parameters)}
    cps = model.cp
    return lambda var: (rank[cps[split_variable(var)[0]].parameter],)


def variable_order(model: Model, spec: str | tuple[str, ...]) -> list[str]:
    """Every variable of ``model`` in the order ``spec`` names.

    ``spec`` is an order name (``"a+b"`` combines) or an explicit list of variables:
    those come first, in the given order, then the rest in ``time_first`` order.

    Parameters
    ----------
    model
        The model whose variables are ordered.
    spec
        An order name, names joined by ``+``, or a tuple of variable names.

    Returns
    -------
    list of str
        Every variable ``ID.t`` / ``ID.v`` of the model, each once.

    Raises
    ------
    ModelError
        An unknown order name.

    Examples
    --------
    >>> import fesinc
    >>> from fesinc.strategies import variable_order
    >>> m = fesinc.load("examples/smile.json")
    >>> variable_order(m, "time_first")[:4]
    ['ly0.t', 'lx0.t', 'ry0.t', 'rx0.t']
    >>> variable_order(m, ("ry2.v",))[:2]
    ['ry2.v', 'ly0.t']
    """
    keys = order_keys(model, spec)
    variables = model.variables
    return [variables[i] for i in sorted(range(len(variables)), key=keys.__getitem__)]


def order_keys(model: Model, spec: str | tuple[str, ...]) -> list[tuple[Any, ...]]:
    """Each variable's place in the order ``spec`` names, as a sort key (variables
    numbered as in ``model.variables``; the keys are distinct, so they order totally).

    Derived once per model and order: a model that :func:`carry_order` made from another
    gets its keys from that one's, only the moved points' computed again.

    Parameters
    ----------
    model
        The model (the keys are its own: derived once, then cached with it).
    spec
        The order, as :func:`variable_order` takes it.

    Returns
    -------
    list of tuple
        One key per variable; a smaller key is placed first.

    Raises
    ------
    ModelError
        When ``spec`` names no registered order.
    """
    def build() -> list[tuple[Any, ...]]:
        key = _key_function(model, spec)
        return [key(v) for v in model.variables]

    return derived(model, f"order:{spec!r}", build)


def carry_order(model: Model, moved: Model, spec: str | tuple[str, ...],
                cps: Iterable[str]) -> None:
    """Give ``moved`` (``model`` with only the values of ``cps`` changed) its order keys
    from ``model``'s, recomputing only those points' variables — when every part of the
    order is local (a variable's key depends on its own point and on nothing a move
    changes); otherwise ``moved``'s keys are computed in full when asked for.

    Parameters
    ----------
    model
        The model before the move (its keys are used only if already derived).
    moved
        The model after it.
    spec
        The order.
    cps
        The ids of the points whose values changed.

    Returns
    -------
    None
        The keys are cached for ``moved``.
    """
    if isinstance(spec, str) and not all(map(is_local, spec.split("+"))):
        return
    old = order_keys(model, spec)

    def build() -> list[tuple[Any, ...]]:
        key = _key_function(moved, spec)
        keys = list(old)
        index = moved.system.index
        for cp in cps:
            for name in (f"{cp}.t", f"{cp}.v"):
                keys[index[name]] = key(name)
        return keys

    derived(moved, f"order:{spec!r}", build)


def _key_function(model: Model, spec: str | tuple[str, ...]) -> SortKey:
    position = model.cp_position
    cps = model.cp

    def fallback(var: str) -> tuple[Any, ...]:
        cp, coord = split_variable(var)
        t = cps[cp].t
        return (float(t), t, coord != "t", position[cp])  # floats compare fast, then exact

    if isinstance(spec, tuple):
        listed = {name: k for k, name in enumerate(dict.fromkeys(spec))}
        rest = time_first(model)
        return lambda v: ((0, listed[v]) if v in listed else (1, *rest(v), *fallback(v)))
    keys = [factory(model) for factory in get_order(spec)]
    return lambda v: (*(k for key in keys for k in key(v)), *fallback(v))
