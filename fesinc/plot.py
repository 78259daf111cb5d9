"""A picture of an animation and its domains, like the FESINC paper's Figure 4.

One panel per parameter (or the chosen ones), sharing the time axis in seconds: the
parameter's piecewise-linear curve through its control points (held flat before the
first and after the last CP, as :mod:`fesinc.model.curve` defines it), and through each
CP its time domain as a horizontal grey bar and its value domain as a vertical grey bar.
Frozen CPs are blue squares; a CP with only its time or only its value frozen is a blue
dot whose label says which. The y range of a panel is its parameter's range.

Needs matplotlib, imported only when a picture is drawn (never at ``import fesinc``);
it uses the Agg/SVG renderers through :class:`matplotlib.figure.Figure`, without pyplot,
so no GUI and no global state are involved.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fesinc.errors import FormatError

if TYPE_CHECKING:
    from fesinc.backends.base import Domains
    from fesinc.model.animation import ControlPoint, Model

FORMATS = ("png", "svg", "pdf")

CURVE = "#1a1a1a"
POINT = "#1a1a1a"
FROZEN = "#1f5fbf"
DOMAIN = "#8c8c8c"
HELD = "#9a9a9a"
NEUTRAL = "#c8c8c8"
INSTANCE = "#f2efe6"


def format_for(path: str | os.PathLike[str]) -> str:
    """The picture format named by ``path``'s suffix; a :class:`FormatError` otherwise."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise FormatError(f"cannot tell the picture format from the suffix "
                          f"'{Path(path).suffix}' (use {', '.join('.' + f for f in FORMATS)})",
                          file=str(path))
    return suffix


def _f(x: Fraction | None, default: float) -> float:
    return default if x is None else float(x)


def _label_places(cps: Sequence[ControlPoint], duration: float,
                  ) -> list[tuple[float, float, str, str]]:
    """Where each CP's id goes, away from its curve: above a peak, below a valley, up-left
    on a rise and up-right on a fall; kept inside the time axis at both ends.

    Returns ``(dx, dy, ha, va)`` per CP, offsets in points.
    """
    out: list[tuple[float, float, str, str]] = []
    for k, c in enumerate(cps):
        before = cps[k - 1].v if k > 0 else c.v
        after = cps[k + 1].v if k + 1 < len(cps) else c.v
        if (c.v > before and c.v > after) or (c.v == before == after):
            dx, dy, ha, va = 0.0, 5.0, "center", "bottom"
        elif c.v < before and c.v < after:
            dx, dy, ha, va = 0.0, -5.0, "center", "top"
        elif before <= c.v <= after:  # rising (or a plateau's start): free space up-left
            dx, dy, ha, va = -3.0, 4.0, "right", "bottom"
        else:  # falling (or a plateau's end): free space up-right
            dx, dy, ha, va = 3.0, 4.0, "left", "bottom"
        t = float(c.t)
        if t < duration * 0.03:  # below, so as not to run into the next CP's label
            dx, dy, ha, va = 3.0, -4.0, "left", "top"
        elif t > duration * 0.97:
            dx, dy, ha, va = -3.0, -4.0, "right", "top"
        out.append((dx, dy, ha, va))
    return out


_PANEL = 1.55  # inches per parameter panel
_TOP, _BOTTOM, _GAP = 0.42, 0.85, 0.16  # inches: title; time axis + legend; between panels
_BAR_LW = 2.6
_DENSE = 45  # more CPs than this in one panel: labels without their white boxes (speed)


def figure(model: Model, domains: Domains | None = None,
           parameters: Sequence[str] | None = None, *, title: str | None = None,
           width: float = 11.0) -> Any:
    """A matplotlib :class:`~matplotlib.figure.Figure` of ``model`` (and its ``domains``).

    ``parameters`` chooses and orders the panels (default: every parameter);
    ``domains=None`` draws the curves alone (an inconsistent model has no domains).
    Artists are batched per panel (one collection for the time bars, one for the value
    bars, one line per marker kind), so a 1000-CP scene draws in seconds.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    names = list(parameters) if parameters is not None else [p.name for p in model.parameters]
    for name in names:
        if name not in model.parameter:
            raise FormatError(f"unknown parameter '{name}'", path="parameters")
    n = max(len(names), 1)
    height = _TOP + _BOTTOM + _PANEL * n
    fig = Figure(figsize=(width, height))
    fig.subplots_adjust(left=0.045, right=0.99, top=1 - _TOP / height,
                        bottom=_BOTTOM / height, hspace=_GAP / (_PANEL - _GAP))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    for ax, name in zip(axes, names, strict=False):
        _panel(ax, model, name, domains, width)
    axes[-1].set_xlabel("time (s)", fontsize=8)
    handles: list[Any] = [
        Line2D([], [], color=CURVE, lw=1.3, marker="o", ms=4.6, mec="white",
               label="curve through its control points"),
        Line2D([], [], color=HELD, lw=1, ls=":", label="held before the first / after the last"),
        Line2D([], [], color=DOMAIN, lw=_BAR_LW, alpha=0.5, label="time domain (—) and value "
               "domain (|) of each CP"),
        Line2D([], [], color=FROZEN, lw=0, marker="s", ms=6.5, mec="white",
               label="frozen CP (time and value)"),
        Line2D([], [], color=FROZEN, lw=0, marker="o", ms=4.8, mec="white",
               label="CP with its time or its value frozen (the label says which)"),
    ]
    if domains is None:
        handles.pop(2)
    if model.instances:
        handles.append(Patch(color=INSTANCE, label="a building block's instance (named below)"))
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=3,
               fontsize=7, frameon=False)
    fig.text(0.01, 1 - 0.12 / height, title if title is not None else title_for(model, domains),
             fontsize=10, ha="left", va="top")
    return fig


def _panel(ax: Any, model: Model, name: str, domains: Domains | None, width: float) -> None:
    """One parameter's panel: range, instances, curve, domain bars, points, labels."""
    from matplotlib.collections import LineCollection

    p = model.parameter[name]
    duration = float(model.duration)
    margin = duration * 0.01
    lo, hi = float(p.lo), float(p.hi)
    pad = (hi - lo) * 0.09 or 0.5
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlim(-margin, duration + margin)
    ax.axhspan(lo - pad, lo, color="#f4f4f4", zorder=0, lw=0)
    ax.axhspan(hi, hi + pad, color="#f4f4f4", zorder=0, lw=0)
    ax.axhline(float(p.neutral), color=NEUTRAL, lw=0.8, ls=(0, (2, 3)), zorder=1)
    ax.set_yticks(sorted({lo, float(p.neutral), hi}))
    ax.tick_params(axis="both", labelsize=7, length=2.5)
    ax.grid(axis="x", color="#ececec", lw=0.6, zorder=0)
    ax.set_axisbelow(True)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    ax.text(0.004, 0.97, name, transform=ax.transAxes, ha="left", va="top", fontsize=8.5,
            fontweight="bold", zorder=6,
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85})

    cps = model.cps_by_parameter.get(name, ())
    for inst in model.instances:
        mine = [model.cp[c] for c in inst.control_points if model.cp[c].parameter == name]
        if mine:
            a, b = min(float(c.t) for c in mine), max(float(c.t) for c in mine)
            ax.axvspan(a, b, color=INSTANCE, zorder=0, lw=0)
            ax.text((a + b) / 2, lo - pad / 2, inst.name, ha="center", va="center",
                    fontsize=5.5, color="#7a6f4c", zorder=1)
    if not cps:
        ax.plot([0, duration], [float(p.neutral)] * 2, color=HELD, lw=1, ls=":")
        return
    ts = [float(c.t) for c in cps]
    vs = [float(c.v) for c in cps]
    # held ends (the curve is flat outside its CPs)
    ax.plot([0, ts[0]], [vs[0], vs[0]], color=HELD, lw=1, ls=":", zorder=2)
    ax.plot([ts[-1], duration], [vs[-1], vs[-1]], color=HELD, lw=1, ls=":", zorder=2)
    ax.plot(ts, vs, color=CURVE, lw=1.3, zorder=3, solid_joinstyle="round")

    frozen = model.frozen_variables
    bounds = domains.bounds if domains is not None else {}
    tbars: list[list[tuple[float, float]]] = []
    vbars: list[list[tuple[float, float]]] = []
    tcaps: list[tuple[float, float]] = []
    vcaps: list[tuple[float, float]] = []
    points: dict[str, list[tuple[float, float]]] = {"free": [], "frozen": [], "partly": []}
    boxed = len(cps) <= _DENSE
    seconds_per_point = (duration + 2 * margin) / (width * 72 * 0.92)
    for c, (dx, dy, ha, va) in zip(cps, _label_places(cps, duration), strict=True):
        t, v = float(c.t), float(c.v)
        ft, fv = f"{c.id}.t" in frozen, f"{c.id}.v" in frozen
        if bounds:
            tlo, thi = bounds[f"{c.id}.t"]
            vlo, vhi = bounds[f"{c.id}.v"]
            x0, x1 = _f(tlo, -margin), _f(thi, duration + margin)
            y0, y1 = _f(vlo, lo - pad), _f(vhi, hi + pad)
            if x1 > x0:
                tbars.append([(x0, v), (x1, v)])
                tcaps += [(x, v) for x, end in ((x0, tlo), (x1, thi)) if end is not None]
            if y1 > y0:
                vbars.append([(t, y0), (t, y1)])
                vcaps += [(t, y) for y, end in ((y0, vlo), (y1, vhi)) if end is not None]
        points["frozen" if ft and fv else "partly" if ft or fv else "free"].append((t, v))
        label = f"{c.id} ({'time' if ft else 'value'} frozen)" if ft != fv else c.id
        reach = len(label) * 3.1 * seconds_per_point  # the label's width in seconds
        if ha == "right" and t - reach < -margin:
            dx, ha = 3.0, "left"
        elif ha == "left" and t + reach > duration + margin:
            dx, ha = -3.0, "right"
        ax.annotate(label, (t, v), xytext=(dx, dy), textcoords="offset points", ha=ha, va=va,
                    fontsize=5.5, color=FROZEN if ft or fv else "#404040", zorder=6,
                    bbox={"boxstyle": "square,pad=0.05", "fc": "white", "ec": "none",
                          "alpha": 0.6} if boxed else None)
    for segs, caps, cap, gid in ((tbars, tcaps, "|", "time domains"),
                                 (vbars, vcaps, "_", "value domains")):
        if segs:
            ax.add_collection(LineCollection(segs, colors=DOMAIN, linewidths=_BAR_LW,
                                             alpha=0.5, capstyle="butt", zorder=2, gid=gid),
                              autolim=False)
        if caps:
            ax.plot([x for x, _ in caps], [y for _, y in caps], lw=0, marker=cap, ms=7,
                    mew=1.2, color=DOMAIN, zorder=2, gid=f"{gid} ends")
    for kind, marker, ms, color in (("free", "o", 4.8, POINT), ("partly", "o", 4.8, FROZEN),
                                    ("frozen", "s", 6.5, FROZEN)):
        if points[kind]:
            ax.plot([x for x, _ in points[kind]], [y for _, y in points[kind]], lw=0,
                    marker=marker, ms=ms, color=color, mec="white", mew=0.7, zorder=5,
                    gid=f"{kind} points")


def title_for(model: Model, domains: Domains | None) -> str:
    """The default title: the model's name, its size, and where the domains came from."""
    name = model.name or "animation"
    if domains is None:
        return f"{name} — no domains (the constraints are inconsistent)"
    kind = domains.kind.value
    what = {"exact": "exact domains", "outer": "outer domains (supersets: not a promise)",
            "lattice": "lattice domains (exact on the grid)"}.get(kind, kind)
    return (f"{name} — {len(model.control_points)} control points, "
            f"{len(model.constraints)} constraints; {what} from backend {domains.backend}")


def render(model: Model, domains: Domains | None = None,
           parameters: Sequence[str] | None = None, *, fmt: str = "png",
           title: str | None = None, dpi: int = 150) -> bytes:
    """The picture as bytes in ``fmt`` (``png``, ``svg`` or ``pdf``)."""
    if fmt not in FORMATS:
        raise FormatError(f"unknown picture format '{fmt}' (use {', '.join(FORMATS)})")
    fig = figure(model, domains, parameters, title=title)
    buf = io.BytesIO()
    metadata: dict[str, Any] = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(
        fmt, {})
    fig.savefig(buf, format=fmt, dpi=dpi, metadata=metadata)
    return buf.getvalue()


def save(model: Model, path: str | os.PathLike[str], domains: Domains | None = None,
         parameters: Sequence[str] | None = None, *, title: str | None = None) -> None:
    """Write the picture to ``path`` atomically, in the format its suffix names."""
    from fesinc.io.atomic import atomic_write

    atomic_write(path, render(model, domains, parameters, fmt=format_for(path), title=title))
