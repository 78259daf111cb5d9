"""The neutral model and its exact linear form. No solver is imported here."""

from fesinc.model.animation import (
    BlockInstance,
    ControlPoint,
    Model,
    Parameter,
    Strategy,
    compile_model,
)
from fesinc.model.constraints import (
    CONSTRAINT_TYPES,
    Constraint,
    Duration,
    Linear,
    RelativeDuration,
    RelativeValue,
    Speed,
    TimeRange,
    ValueChange,
    ValueRange,
    split_variable,
)
from fesinc.model.interval import Interval
from fesinc.model.linear import LinearSystem, Row, Shape, Source, Violation, evaluate
from fesinc.model.numbers import fraction_text, simplest_between, to_fraction

__all__ = [
    "CONSTRAINT_TYPES",
    "BlockInstance",
    "Constraint",
    "ControlPoint",
    "Duration",
    "Interval",
    "Linear",
    "LinearSystem",
    "Model",
    "Parameter",
    "RelativeDuration",
    "RelativeValue",
    "Row",
    "Shape",
    "Source",
    "Speed",
    "Strategy",
    "TimeRange",
    "ValueChange",
    "ValueRange",
    "Violation",
    "compile_model",
    "evaluate",
    "fraction_text",
    "simplest_between",
    "split_variable",
    "to_fraction",
]
