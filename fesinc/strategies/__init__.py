"""Strategies: a variable order and a value choice, and the engine that applies them.

``solve(model)`` re-solves an animation by its strategy through any backend;
:func:`orders` and :func:`values` list the registered names. Register more with the
:func:`order` and :func:`value` decorators.
"""

from fesinc.strategies import orders as _orders
from fesinc.strategies import values as _values
from fesinc.strategies.engine import Solution, exact_backends, resolve, solve
from fesinc.strategies.orders import variable_order
from fesinc.strategies.registry import (
    ValueChoice,
    get_order,
    get_value,
    order,
    orders,
    value,
    values,
)

del _orders, _values

__all__ = [
    "Solution",
    "ValueChoice",
    "exact_backends",
    "get_order",
    "get_value",
    "order",
    "orders",
    "resolve",
    "solve",
    "value",
    "values",
    "variable_order",
]
