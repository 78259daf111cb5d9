"""Variable orders and value choices, registered by name like backends.

``@order("name")`` and ``@value("name")`` add one; :func:`get_order` /
:func:`get_value` look one up and refuse an unknown name with the list of known
ones. Orders combine with ``+`` (``"by_parameter+time_first"``: sort by the first,
break ties with the next); any order combines with any value choice.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, Any

from fesinc.errors import ModelError

if TYPE_CHECKING:
    from fesinc.model.animation import Model

SortKey = Callable[[str], tuple[Any, ...]]
OrderFactory = Callable[["Model"], SortKey]
"""An order: given the model, a sort key per variable name (``ID.t`` / ``ID.v``)."""

Choose = Callable[[Fraction, Fraction, Fraction, random.Random], Fraction]
"""A value choice: ``(lo, hi, previous, rng) -> value`` inside ``[lo, hi]``."""

Needs = Callable[[Fraction, Fraction, Fraction], tuple[Fraction, ...]]
"""The points of ``[lo, hi]`` a choice depends on: when each is attainable under the
assignments so far, a choice made on a *superset* ``[lo, hi]`` of the true domain is
the choice on the true domain (the engine then needs no fresh domain)."""


@dataclass(frozen=True, slots=True)
class ValueChoice:
    """A registered value choice.

    ``keeps_previous``: a previous value that is still feasible is kept (``closest``),
    which allows the engine's shortcut of keeping all remaining previous values at
    once when they are feasible together.
    """

    name: str
    choose: Choose
    needs: Needs
    keeps_previous: bool = False


_ORDERS: dict[str, OrderFactory] = {}
_VALUES: dict[str, ValueChoice] = {}
_LOCAL: set[str] = set()


def order(name: str, *, local: bool = False) -> Callable[[OrderFactory], OrderFactory]:
    """Decorator: register an order factory under ``name``.

    Parameters
    ----------
    name
        The order's name in a strategy (no ``+`` or ``.``, which combine and name
        variables).
    local
        A variable's key depends only on its own point (and on ids, parameters and
        constraints, which a move leaves): after a move the engine then recomputes
        the moved points' keys only instead of the whole order.

    Returns
    -------
    Callable
        The decorator; it returns the factory unchanged. A factory takes the model
        and returns a sort key for each variable name (smaller is placed first).

    Raises
    ------
    ValueError
        ``name`` contains ``+`` or ``.``.

    Examples
    --------
    >>> import fesinc
    >>> from fesinc.strategies import order, variable_order
    >>> @order("last_first")
    ... def last_first(model):
    ...     return lambda var: (-model.cp[var.split(".")[0]].t,)
    >>> m = fesinc.load("examples/smile.json")
    >>> variable_order(m, "last_first")[:2]
    ['ly3.t', 'lx3.t']
    >>> from fesinc.strategies.registry import _ORDERS  # (this example cleans up after itself)
    >>> del _ORDERS["last_first"]
    """
    if "+" in name or "." in name:
        raise ValueError(f"order name {name!r} must not contain '+' or '.'")

    def deco(fn: OrderFactory) -> OrderFactory:
        _ORDERS[name] = fn
        _LOCAL.discard(name)
        if local:
            _LOCAL.add(name)
        return fn

    return deco


def value(name: str, *, needs: Needs | None = None,
          keeps_previous: bool = False) -> Callable[[Choose], Choose]:
    """Decorator: register a value choice.

    Parameters
    ----------
    name
        The value choice's name in a strategy.
    needs
        The points of ``[lo, hi]`` the choice depends on (see ``Needs``); default
        both ends.
    keeps_previous
        The choice keeps a previous value that is still feasible (as ``closest``).

    Returns
    -------
    Callable
        The decorator; it returns the function ``(lo, hi, previous, rng) -> value``
        unchanged.
    """

    def deco(fn: Choose) -> Choose:
        _VALUES[name] = ValueChoice(name, fn, needs or (lambda lo, hi, prev: (lo, hi)),
                                    keeps_previous)
        return fn

    return deco


def orders() -> list[str]:
    """The registered order names (combine them with ``+``; or give a variable list).

    Returns
    -------
    list of str
        In registration order.
    """
    return list(_ORDERS)


def values() -> list[str]:
    """The registered value-choice names.

    Returns
    -------
    list of str
        In registration order.
    """
    return list(_VALUES)


def get_order(name: str) -> list[OrderFactory]:
    """The order factories ``name`` stands for.

    Parameters
    ----------
    name
        An order name, or names joined by ``+`` (ties of the first broken by the next).

    Returns
    -------
    list of OrderFactory
        One factory per part.

    Raises
    ------
    ModelError
        An unknown part; the message lists the known orders.
    """
    parts = [p.strip() for p in name.split("+")]
    out = []
    for part in parts:
        if part not in _ORDERS:
            raise ModelError(f"unknown order {part!r}; known orders: {', '.join(_ORDERS)} "
                             "(combine with '+', or give a list of variables)",
                             where="strategy.order")
        out.append(_ORDERS[part])
    return out


def is_local(name: str) -> bool:
    """Whether the order registered as ``name`` is local (see :func:`order`).

    Parameters
    ----------
    name
        One order's name (no ``+``).

    Returns
    -------
    bool
        True when it was registered with ``local=True``.
    """
    return name.strip() in _LOCAL


def get_value(name: str) -> ValueChoice:
    """The value choice registered as ``name``.

    Parameters
    ----------
    name
        A value-choice name (``closest``, ``min``, ``max``, ``middle``, ``random``, …).

    Returns
    -------
    ValueChoice
        Its registration.

    Raises
    ------
    ModelError
        An unknown name; the message lists the known ones.
    """
    try:
        return _VALUES[name]
    except KeyError:
        raise ModelError(f"unknown value choice {name!r}; known value choices: "
                         f"{', '.join(_VALUES)}", where="strategy.value") from None
