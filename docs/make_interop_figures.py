"""Draw the pictures of ``docs/interop.md``: imported recordings after fitting.

Each panel is :func:`fesinc.plot.figure`'s drawing of the fitted curve and its control
points, with the recorded samples it was fitted to laid over it (orange dots) and the
y axis zoomed to the recorded motion (fesinc's own plot shows the whole parameter
range). Run from the repository root: ``python docs/make_interop_figures.py``.
"""

from __future__ import annotations

import io
from pathlib import Path

from matplotlib.lines import Line2D
from matplotlib.text import Annotation

from fesinc.interop.arkit import read_arkit
from fesinc.interop.fap import read_fap
from fesinc.interop.recording import Recording, to_model
from fesinc.io.atomic import atomic_write
from fesinc.plot import figure

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
SAMPLE = "#e07b00"


def draw(recording: Recording, tolerance: str, names: list[str], out: Path) -> None:
    model, report = to_model(recording, tolerance)
    rows = {p.name: p for p in report.parameters}
    title = (f"{Path(recording.source).name} imported with --tolerance {tolerance}: fitted "
             "curves and their control points (black) over the recorded samples (orange)")
    fig = figure(model, None, names, title=title)
    fps = float(recording.fps)
    tracks = {t.name: t for t in recording.tracks}
    for ax, name in zip(fig.axes, names, strict=True):
        for text in list(ax.texts):
            if isinstance(text, Annotation):  # CP ids: too many to read at this size
                text.remove()
        samples = tracks[name].samples
        xs = [f / fps for f, _ in samples]
        ys = [float(v) for _, v in samples]
        ax.plot(xs, ys, ls="none", marker="o", ms=2.2, color=SAMPLE, zorder=4)
        lo, hi = min(ys), max(ys)
        pad = (hi - lo) * 0.12 or 1.0
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_yticks([lo, hi])
        ax.text(0.996, 0.97, f"{rows[name].cps} CPs for {rows[name].samples} samples, max "
                f"error {float(rows[name].max_error):.3g} (tolerance "
                f"{float(rows[name].tolerance):.3g})", transform=ax.transAxes,
                ha="right", va="top", fontsize=7, color="#404040")
    for legend in list(fig.legends):  # fesinc's legend explains freezes; here there are none
        legend.remove()
    fig.legend(handles=[
        Line2D([], [], color="#1a1a1a", lw=1.3, marker="o", ms=4.6, mec="white",
               label="fitted curve through its control points"),
        Line2D([], [], color="#9a9a9a", lw=1, ls=":", label="held before the first / after "
               "the last control point"),
        Line2D([], [], ls="none", marker="o", ms=3, color=SAMPLE, label="recorded samples")],
        loc="outside lower center", ncol=3, fontsize=7, frameon=False)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write(out, buf.getvalue())


def main() -> None:
    data = ROOT / "tests" / "data"
    draw(read_fap(data / "fap-xface" / "beg.fap"), "0.25%",
         ["close_t_l_eyelid", "stretch_l_cornerlip", "raise_b_midlip", "head_yaw"],
         DOCS / "interop-beg.png")
    draw(read_arkit(data / "arkit" / "smile-blink.csv"), "0.01",
         ["eyeBlinkLeft", "mouthSmileLeft", "jawOpen", "headYaw"],
         DOCS / "interop-arkit.png")


if __name__ == "__main__":
    main()
