"""CSV export: one row per frame, a column per parameter, the curves sampled exactly.

Columns: ``frame``, ``time`` (seconds), then one per parameter in model order.
Row ``k`` is time ``k / fps`` for ``k = 0 .. floor(duration * fps)``. A value is the
parameter's piecewise-linear curve there (:mod:`fesinc.model.curve`): before the first
CP the first CP's value, after the last CP the last one's (held ends), the neutral
value for a parameter without CPs. Numbers are exact decimals where they terminate,
else the nearest double (``repr``), so a spreadsheet reads what the model holds.
"""

from __future__ import annotations

import os
from fractions import Fraction

from fesinc.io.atomic import atomic_write
from fesinc.model.animation import Model
from fesinc.model.curve import frame_times, sample_parameter
from fesinc.model.numbers import decimal_text, is_decimal


def csv_number(x: Fraction) -> str:
    """Exact decimal text where ``x`` terminates within 12 digits, else the nearest double."""
    if is_decimal(x):
        text = decimal_text(x)
        if len(text.partition(".")[2]) <= 12:
            return text
    return repr(float(x))


def csv_text(model: Model, fps: Fraction | None = None) -> str:
    """The model's curves sampled at every frame of ``fps`` (default: the model's)."""
    times = frame_times(model, fps)
    names = [p.name for p in model.parameters]
    columns = [sample_parameter(model, n, times) for n in names]
    lines = [",".join(["frame", "time", *names])]
    for k, t in enumerate(times):
        lines.append(",".join([str(k), csv_number(t), *(csv_number(c[k]) for c in columns)]))
    return "\n".join(lines) + "\n"


def write_csv(model: Model, path: str | os.PathLike[str], fps: Fraction | None = None) -> None:
    """Write :func:`csv_text` to ``path`` atomically."""
    atomic_write(path, csv_text(model, fps))
