"""The drag's local simplex gives the exact conditional domain's nearest point: on random
systems around a known solution, each question (a variable and a wanted value, the
variables placed so far held) is answered as the exact backend's domains of the whole
system say, and the tableau's solution satisfies every row."""

from __future__ import annotations

from fractions import Fraction

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fesinc._pivoting import Tableau
from fesinc.backends import get
from fesinc.backends.exact import Simplex
from fesinc.model.linear import LinearSystem, Row, Source, evaluate
from fesinc.strategies._tableau import LocalSimplex
from fesinc.strategies.values import clamp

F = Fraction
COEFFICIENTS = (F(1), F(-1), F(2), F(-3, 10), F(7, 10), F(3, 2))
quarter = st.integers(-8, 8).map(lambda k: F(k, 4))
slack = st.integers(0, 6).map(lambda k: F(k, 4))


@st.composite
def systems(draw: st.DrawFn) -> tuple[LinearSystem, list[Fraction]]:
    """Rows of one to four terms around a point, every variable bounded by its own row
    (a bound row, an equality or a range), the point a solution."""
    n = draw(st.integers(2, 7))
    point = [draw(quarter) for _ in range(n)]
    rows = [Row(((i, F(1)),), point[i] - draw(slack), point[i] + draw(slack), f"b{i}",
                Source.CONSTRAINT) for i in range(n)]
    for k in range(draw(st.integers(1, 9))):
        vs = draw(st.lists(st.integers(0, n - 1), min_size=2, max_size=4, unique=True))
        terms = tuple((i, draw(st.sampled_from(COEFFICIENTS))) for i in vs)
        value = sum((c * point[i] for i, c in terms), F(0))
        lo = None if draw(st.booleans()) else value - draw(slack)
        hi = None if lo is not None and draw(st.booleans()) else value + draw(slack)
        rows.append(Row(terms, lo, hi, f"r{k}", Source.CONSTRAINT))
    return LinearSystem(tuple(f"x{i}" for i in range(n)), tuple(rows)), point


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_each_answer_is_the_exact_domains_nearest_point(data: st.DataObject) -> None:
    system, point = data.draw(systems())
    n = len(point)
    var_rows: list[list[int]] = [[] for _ in range(n)]
    row_vars = [tuple(i for i, _ in r.terms) for r in system.rows]
    for r, vs in enumerate(row_vars):
        for i in vs:
            var_rows[i].append(r)
    bounds = ([r.lo for r in system.rows[:n]], [r.hi for r in system.rows[:n]])
    held = data.draw(st.sets(st.integers(0, n - 1), max_size=min(2, n - 1)))
    placed = {i: point[i] for i in held}
    tab = LocalSimplex(system, var_rows, row_vars, bounds, point, lambda g: g not in placed)
    exact = get("exact")
    for _ in range(data.draw(st.integers(1, n - len(placed)))):
        g = data.draw(st.sampled_from([i for i in range(n) if i not in placed]))
        x = data.draw(quarter)
        lo, hi = exact.domains(system, {f"x{i}": y for i, y in placed.items()})[f"x{g}"]
        assert lo is not None and hi is not None
        assert tab.closest(g, x) == clamp(x, lo, hi)
        placed[g] = tab.value(g)
        tab.hold(g)  # as the engine does: placed, then held (its column dropped)
        solution = {f"x{i}": tab.value(i) for i in range(n)}
        assert not evaluate(system, solution)
        assert all(solution[f"x{i}"] == y for i, y in placed.items())


def _in_fmpq(s: Simplex) -> Tableau:
    """A copy of ``s``'s tableau in flint ``fmpq``."""
    import flint

    def q(x: Fraction | None) -> object:
        return None if x is None else flint.fmpq(x.numerator, x.denominator)

    t = Tableau()
    t.rows = {b: {j: q(c) for j, c in row.items()} for b, row in s.rows.items()}
    t.cols = {j: set(rs) for j, rs in s.cols.items()}
    t.lo, t.hi, t.beta = [q(x) for x in s.lo], [q(x) for x in s.hi], [q(x) for x in s.beta]
    return t


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_the_shared_pivoting_is_the_same_in_fractions_and_fmpq(data: st.DataObject) -> None:
    """One definition of the pivoting serves both number types: from the same feasible
    tableau, Bland's rule takes the same steps in ``Fraction`` (the backend's simplex) and
    in ``fmpq`` (the drags'), and the optimum is the exact backend's domain end."""
    system, _ = data.draw(systems())
    s = Simplex(system)
    s.feasible()
    t = _in_fmpq(s)
    g = data.draw(st.integers(0, len(system.variables) - 1))
    sign = data.draw(st.sampled_from((1, -1)))
    best = s.optimise(g, sign)
    bounded = t._climb(g, sign)
    lo, hi = get("exact").domains(system)[f"x{g}"]
    assert best == (hi if sign > 0 else lo)
    assert bounded == (best is not None)
    assert t.rows.keys() == s.rows.keys()
    assert [Fraction(int(x.p), int(x.q)) for x in t.beta] == s.beta
