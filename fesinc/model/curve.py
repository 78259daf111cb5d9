"""A parameter's curve as a function of time: the one place that interpolates CPs.

DESIGN.md section 2: a curve is the piecewise-linear interpolation of its CPs in
time order. Outside the CPs it holds the end value (before the first CP the first
value, after the last the last value), which is what glTF's LINEAR samplers and
most players do; a parameter without CPs stays at its neutral value. Exporters,
plots and tests sample curves through these functions, exactly in ``Fraction``.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable, Sequence
from fractions import Fraction

from fesinc.errors import ModelError
from fesinc.model.animation import ControlPoint, Model
from fesinc.model.numbers import fraction_text

MAX_FRAMES = 10_000_000
"""The most frames an export samples (a day at 100 fps); more is an error, not a hang."""


def value_at(cps: Sequence[ControlPoint], t: Fraction, default: Fraction = Fraction(0)) -> Fraction:
    """The curve through ``cps`` (in time order) at time ``t``; ``default`` when empty."""
    return sample(cps, (t,), default)[0]


def sample(cps: Sequence[ControlPoint], times: Iterable[Fraction],
           default: Fraction = Fraction(0)) -> list[Fraction]:
    """The curve through ``cps`` (in time order) at each of ``times``, exactly.

    Ends are held; ``default`` is returned everywhere when ``cps`` is empty.
    """
    ts = [c.t for c in cps]
    out: list[Fraction] = []
    for t in times:
        if not cps:
            out.append(default)
            continue
        k = bisect.bisect_right(ts, t)
        if k == 0:
            out.append(cps[0].v)
        elif k == len(cps):
            out.append(cps[-1].v)
        else:
            a, b = cps[k - 1], cps[k]
            out.append(a.v + (b.v - a.v) * (t - a.t) / (b.t - a.t))
    return out


def sample_parameter(model: Model, parameter: str, times: Iterable[Fraction]) -> list[Fraction]:
    """``parameter``'s curve in ``model`` at ``times`` (its neutral value when it has no CP)."""
    p = model.parameter[parameter]
    return sample(model.cps_by_parameter.get(parameter, ()), times, p.neutral)


def frame_times(model: Model, fps: Fraction | None = None) -> list[Fraction]:
    """The frame times ``k / fps`` for ``k = 0 .. floor(duration * fps)`` (``fps``
    defaults to the model's)."""
    rate = model.fps if fps is None else fps
    if rate <= 0:
        raise ModelError(f"fps must be positive, got {rate}", where="fps")
    last = int(model.duration * rate)  # floor: both are positive
    if last >= MAX_FRAMES:
        raise ModelError(f"{last + 1:,} frames at {fraction_text(rate)} fps over "
                         f"{fraction_text(model.duration)} s: more than the {MAX_FRAMES:,} "
                         "frames fesinc samples at once", where="fps")
    return [Fraction(k) / rate for k in range(last + 1)]
