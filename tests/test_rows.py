"""Each constraint type's linear rows against rows computed by hand (DESIGN.md section 2)."""

from __future__ import annotations

from fractions import Fraction as F

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fesinc.io import loads
from fesinc.model import LinearSystem, Model, Row, Shape, Source, compile_model

BASE = """{
  "fesinc": 1, "duration": 10, "fps": 25, "min_gap": 0.04,
  "parameters": [{"name": "a", "range": [-1, 1], "neutral": 0},
                 {"name": "b", "range": [-1, 1], "neutral": "1/2"}],
  "control_points": [
    {"id": "a0", "parameter": "a", "t": 0, "v": 0},
    {"id": "a1", "parameter": "a", "t": 1, "v": 0.5},
    {"id": "a2", "parameter": "a", "t": 2, "v": 0.25},
    {"id": "b0", "parameter": "b", "t": 0.5, "v": 0.5},
    {"id": "b1", "parameter": "b", "t": 1.5, "v": 1}
  ],
  "constraints": [%s],
  "frozen": [%s]
}"""


def model_with(constraint: str = "", frozen: str = "") -> Model:
    return loads(BASE % (constraint, frozen))


def named(model: Model, origin: str) -> list[tuple[dict[str, F], F | None, F | None]]:
    """The rows of one origin with terms by variable name, in row order."""
    system = compile_model(model)
    return [({system.variables[i]: c for i, c in row.terms}, row.lo, row.hi)
            for row in system.rows if row.origin == origin]


def test_implicit_rows() -> None:
    m = model_with()
    assert named(m, "time:a1") == [({"a1.t": 1}, 0, 10)]
    assert named(m, "value:b0") == [({"b0.v": 1}, -1, 1)]
    assert named(m, "order:a0<a1") == [({"a0.t": -1, "a1.t": 1}, F(1, 25), None)]
    assert named(m, "order:b0<b1") == [({"b0.t": -1, "b1.t": 1}, F(1, 25), None)]
    assert named(m, "order:a1<b0") == []
    sources = {r.origin: r.source for r in m.system.rows}
    assert sources["order:a1<a2"] is Source.IMPLICIT


def test_min_gap_defaults_to_one_frame() -> None:
    m = loads((BASE % ("", "")).replace('"min_gap": 0.04,', ""))
    assert m.min_gap is None and m.gap == F(1, 25)
    assert named(m, "order:a0<a1")[0][1] == F(1, 25)


@pytest.mark.parametrize(("text", "rows"), [
    ('{"id": "c", "type": "time_range", "cp": "a1", "in": [0.2, 0.6]}',
     [({"a1.t": 1}, F(1, 5), F(3, 5))]),
    ('{"id": "c", "type": "value_range", "cp": "a1", "in": [0.3, 0.8]}',
     [({"a1.v": 1}, F(3, 10), F(4, 5))]),
    ('{"id": "c", "type": "duration", "from": "a1", "to": "a2", "in": [0.5, null]}',
     [({"a2.t": 1, "a1.t": -1}, F(1, 2), None)]),
    ('{"id": "c", "type": "duration", "from": "a1", "to": "b1", "in": [null, 3]}',
     [({"b1.t": 1, "a1.t": -1}, None, 3)]),
    ('{"id": "c", "type": "value_change", "from": "a1", "to": "a2", "in": [-0.1, 0]}',
     [({"a2.v": 1, "a1.v": -1}, F(-1, 10), 0)]),
    # (tB - tA)/(tD - tC) in [1, 2] with span [a1, a2], relative_to [a0, b0]
    ('{"id": "c", "type": "relative_duration", "span": ["a1", "a2"],'
     ' "relative_to": ["a0", "b0"], "in": [1, 2]}',
     [({"b0.t": 1, "a0.t": -1}, F(1, 25), None),
      ({"a2.t": 1, "a1.t": -1, "b0.t": -1, "a0.t": 1}, 0, None),
      ({"a2.t": 1, "a1.t": -1, "b0.t": -2, "a0.t": 2}, None, 0)]),
    ('{"id": "c", "type": "relative_duration", "span": ["a1", "a2"],'
     ' "relative_to": ["a0", "b0"], "in": [0.5, null]}',
     [({"b0.t": 1, "a0.t": -1}, F(1, 25), None),
      ({"a2.t": 1, "a1.t": -1, "b0.t": F(-1, 2), "a0.t": F(1, 2)}, 0, None)]),
    # (vA - p)/(vB - q) in [9/10, 11/10], sign +: vB - q >= 0,
    # vA - 9/10 vB >= p - 9/10 q, vA - 11/10 vB <= p - 11/10 q
    ('{"id": "c", "type": "relative_value", "cp": "b1", "p": 0.5, "relative_to": "a1", "q": 0,'
     ' "sign": "+", "in": ["9/10", "11/10"]}',
     [({"a1.v": 1}, 0, None),
      ({"b1.v": 1, "a1.v": F(-9, 10)}, F(1, 2), None),
      ({"b1.v": 1, "a1.v": F(-11, 10)}, None, F(1, 2))]),
    # sign -: -(vB - q) >= 0, and the ratio rows multiplied by -1:
    # -vA + 2 vB >= -p + 2 q  and  -vA + 3 vB <= -p + 3 q   (I = [2, 3], p = 0.5, q = 0.25)
    ('{"id": "c", "type": "relative_value", "cp": "b1", "p": 0.5, "relative_to": "a1", '
     '"q": 0.25, "sign": "-", "in": [2, 3]}',
     [({"a1.v": -1}, F(-1, 4), None),
      ({"b1.v": -1, "a1.v": 2}, F(-1, 2) + F(1, 2), None),
      ({"b1.v": -1, "a1.v": 3}, None, F(-1, 2) + F(3, 4))]),
    ('{"id": "c", "type": "relative_value", "cp": "b1", "relative_to": "a1", "sign": "-",'
     ' "in": [null, -1]}',
     # p defaults to b's neutral 1/2, q to a's neutral 0: -vB... rows: -vA1 >= 0,
     # -(vb1 - 1/2) - (-1)(-(va1 - 0)) <= 0  ->  -vb1 - va1 <= -1/2
     [({"a1.v": -1}, 0, None), ({"b1.v": -1, "a1.v": -1}, None, F(-1, 2))]),
    ('{"id": "c", "type": "speed", "from": "a0", "to": "a1", "in": [null, 2.5]}',
     [({"a1.t": 1, "a0.t": -1}, F(1, 25), None),
      ({"a1.v": 1, "a0.v": -1, "a1.t": F(-5, 2), "a0.t": F(5, 2)}, None, 0)]),
    ('{"id": "c", "type": "speed", "from": "a0", "to": "b1", "in": [-1, 1]}',
     [({"b1.t": 1, "a0.t": -1}, F(1, 25), None),
      ({"b1.v": 1, "a0.v": -1, "b1.t": 1, "a0.t": -1}, 0, None),
      ({"b1.v": 1, "a0.v": -1, "b1.t": -1, "a0.t": 1}, None, 0)]),
    ('{"id": "c", "type": "linear", "terms": {"a1.t": 1, "b1.t": -1, "b0.v": "1/3"},'
     ' "in": [0, 0]}',
     [({"a1.t": 1, "b1.t": -1, "b0.v": F(1, 3)}, 0, 0)]),
])
def test_constraint_rows(text: str, rows: list[tuple[dict[str, F], F | None, F | None]]) -> None:
    m = model_with(text)
    assert named(m, "c") == rows
    system = compile_model(m)
    assert all(r.source is Source.CONSTRAINT for r in system.rows if r.origin == "c")
    assert {r.kind for r in system.rows if r.origin == "c"} == {m.constraints[0].TYPE}


def test_freeze_rows() -> None:
    m = model_with(frozen='"a1", "b0.v"')
    assert named(m, "frozen:a1.t") == [({"a1.t": 1}, 1, 1)]
    assert named(m, "frozen:a1.v") == [({"a1.v": 1}, F(1, 2), F(1, 2))]
    assert named(m, "frozen:b0.v") == [({"b0.v": 1}, F(1, 2), F(1, 2))]
    assert named(m, "frozen:b0.t") == []
    assert not any(r.source is Source.FROZEN for r in compile_model(m, freezes=False).rows)


def test_shapes_and_fixed_rows() -> None:
    m = model_with('{"id": "c", "type": "speed", "from": "a0", "to": "a1", "in": [0, 1]}')
    system = m.system
    assert system.shapes == {Shape.BOUND, Shape.DIFFERENCE, Shape.LINEAR}
    assert not system.is_difference_only
    assert model_with().system.is_difference_only
    fixed = system.with_fixed({"a2.v": F(1, 4)})
    assert fixed.rows[-1] == Row(((system.index["a2.v"], F(1)),), F(1, 4), F(1, 4),
                                 "fixed:a2.v", Source.FIXED)
    assert len(fixed.without(["c"]).rows) == len(fixed.rows) - 3
    assert {r.origin for r in fixed.only(["c"]).rows} == {"c"}


def test_csr_lowering_matches_rows() -> None:
    m = model_with('{"id": "c", "type": "relative_value", "cp": "b1", "p": 0, '
                   '"relative_to": "a1", "q": 0, "in": ["1/3", 1]}')
    system = m.system
    csr = system.csr
    for k, row in enumerate(system.rows):
        lo, hi = csr.indptr[k], csr.indptr[k + 1]
        assert list(csr.indices[lo:hi]) == [i for i, _ in row.terms]
        assert list(csr.data[lo:hi]) == [float(c) for _, c in row.terms]
        assert csr.lo[k] == (float("-inf") if row.lo is None else float(row.lo))
        assert csr.hi[k] == (float("inf") if row.hi is None else float(row.hi))


_coefficients = st.fractions(max_denominator=10**20).filter(lambda c: c != 0) | st.sampled_from(
    [F(1), F(-1), F(2**60 + 1, 3), F(-(2**53) - 1, 2**54 + 1), F(1, 10**30)])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.lists(_coefficients, min_size=1, max_size=3),
                          st.none() | _coefficients, st.none() | _coefficients),
                min_size=1, max_size=12))
def test_csr_floats_and_shapes_are_those_of_each_coefficient(
        rows: list[tuple[list[F], F | None, F | None]]) -> None:
    """The float lowering rounds every coefficient and end as ``float(Fraction)`` does
    (large numerators and denominators included), and each row's shape is read from its
    coefficients exactly (a difference row's two coefficients are exact negatives)."""
    system = LinearSystem(("x", "y", "z"), tuple(
        Row(tuple(enumerate(cs)), lo, hi, f"r{k}") for k, (cs, lo, hi) in enumerate(rows)))
    csr = system.csr
    assert csr.data.tolist() == [float(c) for cs, _, _ in rows for c in cs]
    assert csr.lo.tolist() == [float("-inf") if lo is None else float(lo) for _, lo, _ in rows]
    assert csr.hi.tolist() == [float("inf") if hi is None else float(hi) for _, _, hi in rows]
    for row, (cs, _, _) in zip(system.rows, rows, strict=True):
        difference = len(cs) == 2 and cs[0] == -cs[1]
        assert row.shape == (Shape.BOUND if len(cs) == 1 else
                             Shape.DIFFERENCE if difference else Shape.LINEAR)
