"""The Figure-4-like plot: panels, curves, domain bars, freezes, formats."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from fractions import Fraction
from typing import Any

import pytest

import fesinc
from fesinc import plot
from fesinc.backends.base import DomainKind, Domains, Status
from fesinc.errors import FormatError
from tests.conftest import EXAMPLES, ROOT
from tests.test_cli import tiny

F = Fraction


def model_and_domains() -> tuple[fesinc.Model, Domains]:
    doc = tiny()
    doc["control_points"].append({"id": "d", "parameter": "brow", "t": 1.5, "v": -0.5})
    doc["frozen"] = ["c", "b.t", "d.v"]
    model = fesinc.loads(json.dumps(doc))
    bounds: dict[str, tuple[Fraction | None, Fraction | None]] = {
        "a.t": (F(0), F(7, 4)), "a.v": (F(0), F(4, 5)),
        "b.t": (F(1), F(1)), "b.v": (F(1, 5), F(1)),
        "c.t": (F(1, 2), F(1, 2)), "c.v": (F(1, 5), F(1, 5)),
        "d.t": (F(1, 2), None), "d.v": (F(-1, 2), F(-1, 2)),
    }
    return model, Domains(Status.FEASIBLE, "test", DomainKind.EXACT, bounds)


def lines(ax: Any) -> list[tuple[list[float], list[float], Any]]:
    return [(list(map(float, ln.get_xdata())), list(map(float, ln.get_ydata())), ln)
            for ln in ax.get_lines()]


def panel_names(fig: Any) -> list[str]:
    return [ax.texts[0].get_text() for ax in fig.axes]


def test_one_panel_per_parameter_in_order_with_the_range_as_limits() -> None:
    model, d = model_and_domains()
    fig = plot.figure(model, d)
    assert panel_names(fig) == ["jaw", "brow"]
    for ax, p in zip(fig.axes, model.parameters, strict=True):
        lo, hi = ax.get_ylim()
        assert lo < float(p.lo) and float(p.hi) < hi
        assert hi - lo < 1.2 * float(p.hi - p.lo)  # the range fills the panel
        x0, x1 = ax.get_xlim()
        assert x0 <= 0 and float(model.duration) <= x1
    assert fig.axes[0].get_shared_x_axes().joined(fig.axes[0], fig.axes[1])
    assert fig.axes[-1].get_xlabel() == "time (s)"
    chosen = plot.figure(model, d, ["brow"])
    assert panel_names(chosen) == ["brow"]
    with pytest.raises(FormatError, match="nose"):
        plot.figure(model, d, ["nose"])


def test_curve_goes_through_the_cps_in_time_order() -> None:
    model, d = model_and_domains()
    ax = plot.figure(model, d).axes[0]
    cps = model.cps_by_parameter["jaw"]
    want = ([float(c.t) for c in cps], [float(c.v) for c in cps])
    assert any((xs, ys) == want for xs, ys, _ in lines(ax))
    held = [(xs, ys) for xs, ys, ln in lines(ax) if ln.get_linestyle() == ":"]
    assert ([0.0, 0.5], [0.0, 0.0]) in held and ([1.0, 2.0], [0.5, 0.5]) in held


def bars(ax: Any, gid: str) -> list[tuple[list[float], list[float]]]:
    """The domain bars of one panel as (xs, ys) pairs."""
    out = []
    for coll in ax.collections:
        if coll.get_gid() == gid:
            for seg in coll.get_segments():
                out.append(([float(x) for x in seg[:, 0]], [float(y) for y in seg[:, 1]]))
    return out


def test_domain_bars_span_the_domains_and_skip_points() -> None:
    model, d = model_and_domains()
    jaw, brow = plot.figure(model, d).axes
    times, values = bars(jaw, "time domains"), bars(jaw, "value domains")
    assert ([0.0, 1.75], [0.0, 0.0]) in times  # a's time domain, at its value
    assert ([0.5, 0.5], [0.0, 0.8]) in values  # a's value domain, at its time
    assert ([1.0, 1.0], [0.2, 1.0]) in values  # b's value domain
    assert len(times) == 1  # b.t is frozen: its domain is a point, no bar
    # d's time domain has an infinite upper end: drawn to the edge of the axis, no end cap
    edge = brow.get_xlim()[1]
    assert bars(brow, "time domains") == [([0.5, edge], [-0.5, -0.5])]
    assert bars(brow, "value domains") == []  # c is frozen, d.v is frozen
    ends = [ln for _, _, ln in lines(brow) if ln.get_gid() == "time domains ends"]
    assert [list(map(float, ln.get_xdata())) for ln in ends] == [[0.5]]


def test_freezes_are_marked() -> None:
    model, d = model_and_domains()
    fig = plot.figure(model, d)

    def points(kind: str) -> list[tuple[float, float]]:
        return [(x, y) for ax in fig.axes for xs, ys, ln in lines(ax)
                if ln.get_gid() == f"{kind} points" for x, y in zip(xs, ys, strict=True)]

    assert points("frozen") == [(0.5, 0.2)]  # c, frozen whole: a blue square
    assert sorted(points("partly")) == [(1.0, 0.5), (1.5, -0.5)]  # b.t and d.v
    assert points("free") == [(0.5, 0.0)]  # a
    squares = [ln for ax in fig.axes for _, _, ln in lines(ax) if ln.get_gid() == "frozen points"]
    assert squares[0].get_marker() == "s" and squares[0].get_color() == plot.FROZEN
    labels = {t.get_text(): t.get_color() for ax in fig.axes for t in ax.texts}
    assert labels["b (time frozen)"] == plot.FROZEN
    assert labels["d (value frozen)"] == plot.FROZEN
    assert labels["c"] == plot.FROZEN
    assert labels["a"] != plot.FROZEN


def test_without_domains_only_the_curves() -> None:
    model, _ = model_and_domains()
    fig = plot.figure(model, None)
    for ax in fig.axes:
        assert not ax.collections
        assert not [ln for ln in ax.get_lines() if ln.get_color() == plot.DOMAIN]
    assert any("no domains" in t.get_text() for t in fig.texts)


def test_title_says_where_the_domains_come_from() -> None:
    model, d = model_and_domains()
    assert "exact domains from backend test" in plot.title_for(model, d)
    outer = Domains(Status.FEASIBLE, "iv", DomainKind.OUTER, d.bounds)
    assert "outer" in plot.title_for(model, outer)


@pytest.mark.parametrize(("fmt", "magic"), [("png", b"\x89PNG"), ("svg", b"<?xml"),
                                            ("pdf", b"%PDF")])
def test_render_formats(fmt: str, magic: bytes) -> None:
    model, d = model_and_domains()
    assert plot.render(model, d, fmt=fmt).startswith(magic)


def test_format_from_the_suffix(tmp_path: Any) -> None:
    assert plot.format_for("a/b.PNG") == "png"
    assert plot.format_for("x.svg") == "svg"
    with pytest.raises(FormatError, match=r"\.gif"):
        plot.format_for("x.gif")
    with pytest.raises(FormatError):
        plot.format_for("noext")
    model, d = model_and_domains()
    plot.save(model, tmp_path / "m.svg", d)
    assert b"<svg" in (tmp_path / "m.svg").read_bytes()[:400]


def test_a_parameter_without_cps_is_drawn_at_its_neutral() -> None:
    doc = tiny()
    doc["parameters"].append({"name": "nose", "range": [0, 2], "neutral": 1})
    model = fesinc.loads(json.dumps(doc))
    ax = plot.figure(model, None).axes[2]
    assert ([0.0, 2.0], [1.0, 1.0]) in [(xs, ys) for xs, ys, _ in lines(ax)]


def test_the_scene_renders(tmp_path: Any) -> None:
    model = fesinc.load(EXAMPLES / "scene.json")
    fig = plot.figure(model, fesinc.domains(model))
    assert panel_names(fig) == [p.name for p in model.parameters]
    shown = {t.get_text().split(" (")[0] for ax in fig.axes for t in ax.texts}
    assert set(model.cp) <= shown  # every CP is labelled with its id
    assert {i.name for i in model.instances} <= shown  # and every block instance named


def test_matplotlib_is_imported_only_to_draw_and_never_pyplot() -> None:
    code = ("import sys, json, fesinc, fesinc.plot; before = 'matplotlib' in sys.modules; "
            "from tests.test_plot import model_and_domains; m, d = model_and_domains(); "
            "fesinc.plot.render(m, d); print(json.dumps([before, "
            "'matplotlib.pyplot' in sys.modules]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, check=True)
    assert json.loads(out.stdout) == [False, False]
