"""The lp backend: exact projections on HiGHS, exact witnesses, irreducible conflicts."""

from __future__ import annotations

import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest

from fesinc import backends, load
from fesinc.backends import _highs
from fesinc.backends.base import DomainKind, Status
from fesinc.backends.exact import ExactBackend, is_feasible
from fesinc.backends.lp import TOLERANCE, LpBackend, exact_witness
from fesinc.model import ControlPoint, Model, Parameter
from fesinc.model.constraints import Duration, Linear, RelativeDuration, Speed, TimeRange
from fesinc.model.interval import Interval
from fesinc.model.linear import LinearSystem, Row, evaluate
from fesinc.testing.scenes import generate_scene

from .conftest import EXAMPLES

F = Fraction
LP = LpBackend()


def _model(cps: list[tuple[str, str, str, str]], constraints: list, *, duration: str = "10",
           gap: str = "0.1", frozen: tuple[str, ...] = ()) -> Model:
    params = {p for _, p, _, _ in cps}
    return Model(duration=F(duration), min_gap=F(gap),
                 parameters=tuple(Parameter(name=p, lo=F(0), hi=F(1), neutral=F(0))
                                  for p in sorted(params)),
                 control_points=tuple(ControlPoint(id=i, parameter=p, t=F(t), v=F(v))
                                      for i, p, t, v in cps),
                 constraints=tuple(constraints), frozen=frozen)


def _iv(lo: str | None, hi: str | None) -> Interval:
    return Interval(None if lo is None else F(lo), None if hi is None else F(hi))


def test_registered_as_the_default_and_lazy() -> None:
    assert backends.registration("lp").default_rank == 0
    assert backends.default_name() == "lp"
    assert LpBackend.available().ok
    code = "import sys, fesinc; fesinc.backends.get('lp'); print('highspy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"  # imported only once a method runs


def test_speed_example_of_the_design_notes() -> None:
    """Propagation leaves v in [0, 1]; the truth is v1 in [0, 0.8], v2 in [0.2, 1]."""
    m = _model([("a", "p", "0", "0"), ("b", "q", "2", "0.5")],
               [Duration(id="d", interval=_iv("2", "3"), from_cp="a", to_cp="b"),
                Speed(id="s", interval=_iv("0.1", None), from_cp="a", to_cp="b")])
    dom = LP.domains(m.system)
    assert dom.kind is DomainKind.EXACT and dom.tolerance == TOLERANCE
    assert dom["a.v"] == (0, F(4, 5))  # exact decimals come back exactly
    assert dom["b.v"] == (F(1, 5), 1)


def test_relative_duration_example_of_the_design_notes() -> None:
    m = _model([("t0", "p", "0", "0"), ("t1", "p", "1", "0"), ("t2", "p", "3", "0")],
               [Duration(id="first", interval=_iv("1", None), from_cp="t0", to_cp="t1"),
                RelativeDuration(id="r", interval=_iv("2", None), span=("t1", "t2"),
                                 relative_to=("t0", "t1"))])
    dom = LP.domains(m.system)
    assert dom["t2.t"] == (3, 10)
    assert dom["t1.t"][1] == 8  # t2 - t1 >= 2 (t1 - t0) >= 2 and t2 <= 10 (propagation creeps)
    assert dom.bounds == ExactBackend().domains(m.system).bounds


@pytest.mark.parametrize("example", ["smile.json", "scene.json"])
def test_examples_equal_the_exact_backend(example: str) -> None:
    system = load(EXAMPLES / example).system
    assert LP.domains(system).bounds == ExactBackend().domains(system).bounds


def test_generated_scene_equals_the_baseline() -> None:
    """Components, aliases and witnesses give the two-LPs-per-variable answer."""
    system = generate_scene(100).system
    dom = LP.domains(system)
    low = _highs.lower(system, {})
    h = _highs.new_highs()
    _highs.pass_model(h, low.col_lo, low.col_hi, low.indptr, low.indices, low.data,
                      low.row_lo, low.row_hi)
    for i, name in enumerate(system.variables):
        for sign, end in ((1.0, 0), (-1.0, 1)):
            cost = np.zeros(low.n)
            cost[i] = sign
            h.changeColsCost(low.n, np.arange(low.n, dtype=np.int32), cost)
            assert _highs.run(h) == "optimal"
            got = dom[name][end]
            assert got is not None
            assert abs(float(got) - _highs.values(h)[i]) <= 2 * float(TOLERANCE)


def test_fixed_and_frozen_values() -> None:
    m = _model([("a", "p", "1", "0.5"), ("b", "p", "4", "0.5")],
               [Duration(id="d", interval=_iv("1", "2"), from_cp="a", to_cp="b")],
               frozen=("a.t",))
    dom = LP.domains(m.system, {"b.v": F(1, 3)})
    assert dom["a.t"] == (1, 1)
    assert dom["b.t"] == (2, 3)
    assert dom["b.v"] == (F(1, 3), F(1, 3))
    res = LP.feasible(m.system, {"b.t": F(5, 2)})
    assert res.feasible and res.witness is not None
    assert res.witness["b.t"] == F(5, 2) and res.witness["a.t"] == 1


def test_infinite_ends_of_a_raw_system() -> None:
    one = F(1)
    rows = (Row(((0, one), (1, -one)), F(1), None, "gap"), Row(((1, one),), F(0), None, "pos"))
    dom = LP.domains(LinearSystem(("x", "y"), rows))
    assert dom["x"] == (1, None)
    assert dom["y"] == (0, None)


def test_witness_with_large_denominators_is_exact() -> None:
    """A vertex with denominator 123457 does not survive snapping within 1e-9: it is re-solved."""
    m = _model([("a", "p", "0.5", "0"), ("b", "q", "0.5", "0")],
               [Linear(id="k", interval=_iv("1", "1"),
                       terms=(("a.v", F(123457)), ("b.v", F(1, 7))))])
    res = LP.feasible(m.system)
    assert res.feasible and res.witness is not None
    assert evaluate(m.system, res.witness) == []
    x = np.array([float(res.witness[n]) + 1e-12 for n in m.system.variables])
    assert evaluate(m.system, exact_witness(m.system, {}, x, backend="lp")) == []


def test_conflict_is_irreducible_and_ignores_unrelated_constraints() -> None:
    m = _model([("a", "p", "1", "0"), ("b", "p", "2", "0"), ("c", "q", "5", "0")],
               [Duration(id="long", interval=_iv("4", None), from_cp="a", to_cp="b"),
                TimeRange(id="late", interval=_iv("7", "9"), cp="a"),
                TimeRange(id="other", interval=_iv("4", "6"), cp="c"),
                Duration(id="loose", interval=_iv("-10", None), from_cp="a", to_cp="c")])
    res = LP.feasible(m.system)
    assert res.status is Status.INFEASIBLE
    conflict = set(res.conflict)
    assert conflict == {"long", "late", "time:b"}
    assert not is_feasible(m.system.only(conflict))
    for o in conflict:
        assert is_feasible(m.system.only(conflict - {o}))
    dom = LP.domains(m.system)
    assert dom.status is Status.INFEASIBLE and set(dom.conflict) == conflict


def test_conflict_through_a_fixing() -> None:
    m = _model([("a", "p", "1", "0"), ("b", "p", "2", "0")],
               [Duration(id="d", interval=_iv("1", "2"), from_cp="a", to_cp="b")])
    res = LP.feasible(m.system, {"a.t": F(19, 2)})
    assert res.status is Status.INFEASIBLE
    assert set(res.conflict) == {"d", "time:b", "fixed:a.t"}


def test_every_shortcut_gives_the_same_domains() -> None:
    """Witness rounds and local relaxations only save LPs: the answer does not change."""
    system = generate_scene(100).system
    want = LpBackend(witness_rounds=0, local_hops=0).domains(system).bounds
    for options in ({"local_hops": 1}, {"local_hops": 3}, {"witness_rounds": 1}):
        assert LpBackend(**options).domains(system).bounds == want


def test_conflict_in_a_generated_scene_is_irreducible() -> None:
    """IIS first (elastic LP, then a true IIS), then the deletion filter: fast and minimal."""
    m = generate_scene(400)
    a, b = m.control_points[0].id, m.control_points[5].id
    bad = Duration(id="bad", interval=_iv("30", None), from_cp=a, to_cp=b)
    system = m.with_constraints((*m.constraints, bad)).system
    res = LP.feasible(system)
    assert res.status is Status.INFEASIBLE and "bad" in res.conflict
    conflict = set(res.conflict)
    assert not is_feasible(system.only(conflict))
    for o in conflict:
        assert is_feasible(system.only(conflict - {o}))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shrinking_the_loaded_lp_keeps_the_domains(seed: int, monkeypatch: pytest.MonkeyPatch,
                                                   ) -> None:
    """The per-bound rounds drop finished components from the loaded LP, starting the
    smaller one from the basis restricted to it: never (share 0), as often as any
    component finishes (share 1) or by default, the domains are the same."""
    from fesinc.backends import lp

    system = generate_scene(300, seed=seed).system
    reloads = []
    shrink = lp._Run.shrink

    def counted(self: lp._Run, where: np.ndarray) -> None:
        before = self.h
        shrink(self, where)
        reloads.append(self.h is not before)

    monkeypatch.setattr(lp._Run, "shrink", counted)
    got = {}
    for share in (0.0, 1.0, lp._SHRINK):
        monkeypatch.setattr(lp, "_SHRINK", share)
        reloads.clear()
        got[share] = LpBackend().domains(system).bounds
        if share == 0.0:
            assert not any(reloads)
        if share == 1.0:
            assert sum(reloads) >= 2  # the path under test was taken
    assert got[0.0] == got[1.0] == got[lp._SHRINK]
