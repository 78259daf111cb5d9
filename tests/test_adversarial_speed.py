"""An adversarial review of the exact machinery's speed work, by independent checks.

Every certified domain end below is verified a second time by a verifier written here
in plain ``Fraction`` arithmetic (no ``QQ``, no CSR arrays, no checker caches): the
witness satisfies every row of the system and attains the end, and the proof's rows,
rows of the model with multipliers ``>= 0`` on finite sides, combine to exactly ``±x``
with bounds adding to exactly ``±end``. A certified end so verified *is* the exact
projection's end, whatever shortcut produced it, so this is the oracle for the `lp`
backend's shrinking (b17342c), the witness repairs carried across edits (51b2740,
8e22208) and the certification arithmetic (ed0dc32). The checker itself is held to
the same verifier on corrupted certificates (a side flipped, a multiplier perturbed
or negated, a row dropped, a witness value moved): it must accept exactly what the
verifier accepts. The drags' local simplex (57fbfa7, dbca0ba) is held to its
definition on larger random models than its own tests use, and the peeling solver
(``fesinc.linalg``) to Fraction Gauss-Jordan on nearly triangular systems with
duplicated and contradicting equations.

The models are nastier than the suites': ties (zero-width intervals at the current
differences, degenerate vertices), value freezes, ratio rows of chained scenes, edits
that contradict, and long chains of edits.
"""

from __future__ import annotations

import random
from collections import defaultdict
from collections.abc import Mapping
from dataclasses import replace
from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fesinc.backends import get
from fesinc.backends._update import Refused, edit_between, updated_domains
from fesinc.backends.base import Domains
from fesinc.backends.exact import is_feasible
from fesinc.certificates import Certificate, ProofStep, Refutation, Witness
from fesinc.checker import CertificateError, Checker
from fesinc.linalg import solve
from fesinc.model.animation import Model, compile_model, recompile
from fesinc.model.constraints import Constraint, Duration, ValueChange
from fesinc.model.interval import Interval
from fesinc.model.linear import LinearSystem, Row
from fesinc.session import Session
from fesinc.strategies.values import clamp
from fesinc.testing.scenes import generate_chain_scene, generate_scene
from fesinc.testing.strategies_hypothesis import small_models
from tests.test_engine_drag import by_definition

F = Fraction


# --- the independent verifier ------------------------------------------------------------


def _activity(row: Row, x: list[Fraction]) -> Fraction:
    return sum((c * x[i] for i, c in row.terms), F(0))


def _holds(row: Row, x: list[Fraction]) -> bool:
    a = _activity(row, x)
    return (row.lo is None or a >= row.lo) and (row.hi is None or a <= row.hi)


def _a_model_row(row: Row, system: LinearSystem) -> bool:
    """``row`` is a row of ``system`` with its origin, or a positive multiple of one."""
    for r in system.rows:
        if r.origin != row.origin or len(r.terms) != len(row.terms) or not r.terms:
            continue
        if [i for i, _ in r.terms] != [i for i, _ in row.terms]:
            continue
        if (r.terms, r.lo, r.hi) == (row.terms, row.lo, row.hi):
            return True
        if r.terms[0][1] == 0:  # rows built by hand may keep a zero coefficient
            continue
        k = row.terms[0][1] / r.terms[0][1]
        if k <= 0 or any(c != k * d for (_, c), (_, d) in zip(row.terms, r.terms, strict=True)):
            continue
        if all((a is None and b is None) or (a is not None and b is not None and a == k * b)
               for a, b in ((row.lo, r.lo), (row.hi, r.hi))):
            return True
    return False


_FEASIBLE: dict[tuple[int, tuple[Fraction, ...]], str | None] = {}


def proof_problem(system: LinearSystem, cert: Certificate) -> str | None:
    """Why ``cert`` does not prove its end, by plain Fraction arithmetic (None: it does)."""
    if cert.variable not in system.variables or cert.end not in ("lo", "hi"):
        return "not a variable's end"
    values = cert.witness.full()
    if set(values) != set(system.variables):
        return "the witness does not assign exactly the variables"
    x = [F(values[n]) for n in system.variables]
    target = system.variables.index(cert.variable)
    if x[target] != cert.value:
        return "the witness misses the end"
    key = (id(system), tuple(x))  # ends share witnesses: each point evaluated once
    if key not in _FEASIBLE:
        _FEASIBLE[key] = next((r.origin for r in system.rows if not _holds(r, x)), None)
    if _FEASIBLE[key] is not None:
        return f"the witness violates {_FEASIBLE[key]}"
    combo: dict[int, Fraction] = defaultdict(F)
    total = F(0)
    for step in cert.proof:
        if step.side not in (1, -1) or step.multiplier < 0:
            return "a bad step"
        bound = step.row.hi if step.side == 1 else step.row.lo
        if bound is None or not _a_model_row(step.row, system):
            return "a step off the model"
        m = F(step.multiplier) * step.side
        for i, c in step.row.terms:
            combo[i] += m * c
        total += m * bound
    sign = 1 if cert.end == "hi" else -1
    if {i: c for i, c in combo.items() if c} != {target: sign}:
        return "the rows do not combine to the variable"
    if total != sign * cert.value:
        return "the bounds do not add to the end"
    return None


def assert_proven(system: LinearSystem, domains: Domains) -> None:
    """Every end of ``domains`` is finite (the implicit bounds make it so) and proven
    exactly by its certificate, by :func:`proof_problem`."""
    assert domains.feasible and domains.certificates is not None
    assert set(domains.bounds) == set(system.variables)
    for name, (lo, hi) in domains.bounds.items():
        pair = domains.certificates[name]
        for end, value, cert in (("lo", lo, pair[0]), ("hi", hi, pair[1])):
            assert value is not None and cert is not None, (name, end)
            assert (cert.variable, cert.end, cert.value) == (name, end, value)
            assert proof_problem(system, cert) is None, (name, end, proof_problem(system, cert))


def _within_tolerance(plain: Domains, certified: Domains) -> None:
    """`lp`'s plain domains are exact up to its stated tolerance (its ends rationalised
    floats): each within it of the certified (proven) end."""
    assert plain.feasible and set(plain.bounds) == set(certified.bounds)
    for name, (lo, hi) in certified.bounds.items():
        plo, phi = plain.bounds[name]
        assert lo is not None and hi is not None and plo is not None and phi is not None
        assert abs(plo - lo) <= plain.tolerance and abs(phi - hi) <= plain.tolerance, name


# --- nastier models ----------------------------------------------------------------------


def _tied(model: Model, rng: random.Random, ties: int, freezes: int) -> Model:
    """``model`` with ``ties`` zero-width constraints at the animation's own differences
    (equalities through the current point: degenerate vertices) and ``freezes`` single
    coordinates frozen at their values."""
    cps = [c.id for c in model.control_points]
    extra: list[Constraint] = []
    for k in range(ties if len(cps) > 1 else 0):
        a, b = sorted(rng.sample(cps, 2))
        if rng.random() < 0.5:
            d = model.cp[b].v - model.cp[a].v
            extra.append(ValueChange(id=f"tie{k}", interval=Interval(d, d), from_cp=a, to_cp=b))
        else:
            d = model.cp[b].t - model.cp[a].t
            extra.append(Duration(id=f"tie{k}", interval=Interval(d, d), from_cp=a, to_cp=b))
    frozen = set(model.frozen)
    more = []
    for cid in rng.sample(cps, min(freezes, len(cps))):
        if cid not in frozen:
            more.append(f"{cid}.{rng.choice('tv')}")
    return replace(model, constraints=(*model.constraints, *extra),
                   frozen=(*model.frozen, *[f for f in more if f not in frozen]))


def _scene(kind: str, size: int, seed: int) -> Model:
    rng = random.Random(seed)
    base = (generate_chain_scene(size, seed=seed % 20) if kind == "chain"
            else generate_scene(size, seed=seed % 50))
    return _tied(base, rng, ties=rng.randrange(0, 6), freezes=rng.randrange(0, 5))


# --- b17342c / ed0dc32: lp's certified domains, proven independently -------------------


@settings(deadline=None, max_examples=60)
@given(small_models(max_cps=8, max_constraints=10))
def test_lp_domains_of_small_models_are_proven(model: Model) -> None:
    """Random small models (every constraint type, consistent or not, freezes): `lp`'s
    certified domains are proven by the independent verifier, its plain domains are the
    same, and an infeasible answer is infeasible in rationals."""
    system = model.system
    lp = get("lp")
    certified = lp.domains(system, certify=True)  # type: ignore[call-arg]
    if not certified.feasible:
        assert not is_feasible(system)
        assert certified.conflict and not is_feasible(system.only(list(certified.conflict)))
        return
    assert_proven(system, certified)
    _within_tolerance(lp.domains(system), certified)
    assert dict(get("exact").domains(system).bounds) == dict(certified.bounds)


@pytest.mark.parametrize(("kind", "size", "seed"),
                         [("scene", 100, 11), ("scene", 160, 3), ("chain", 80, 7),
                          ("chain", 120, 2), ("scene", 60, 29)])
def test_lp_domains_of_tied_scenes_are_proven(kind: str, size: int, seed: int) -> None:
    """Generated and chained scenes (many components, ratio rows) with ties and value
    freezes added: degenerate vertices for the warm-started, shrunk LP rounds; every end
    proven independently, plain and certified domains alike."""
    model = _scene(kind, size, seed)
    system = model.system
    lp = get("lp")
    certified = lp.domains(system, certify=True)  # type: ignore[call-arg]
    assert certified.feasible  # ties and freezes at the animation's own values
    assert_proven(system, certified)
    _within_tolerance(lp.domains(system), certified)


# --- checker: corrupted certificates ------------------------------------------------------


def _corrupt(cert: Certificate, rng: random.Random, system: LinearSystem) -> Certificate | None:
    """One random corruption of ``cert`` (None when it has nothing to corrupt)."""
    proof = list(cert.proof)
    kind = rng.choice(("flip", "perturb", "negate", "drop", "witness", "value", "duplicate",
                       "swap_row", "scaled", "forged"))
    if kind not in ("witness", "value") and not proof:
        return None
    k = rng.randrange(len(proof)) if proof else 0
    if kind in ("scaled", "forged"):  # a row built outside the model, with its origin
        row = proof[k].row
        scale = F(rng.choice((2, 3, 5)), rng.choice((1, 7)))
        lo, hi = (None if row.lo is None else row.lo * scale), \
            (None if row.hi is None else row.hi * scale)
        if kind == "forged":  # a bound moved: no positive multiple of a model row
            shift = F(1, rng.choice((3, 10**9)))
            lo, hi = (None if lo is None else lo - shift), (None if hi is None else hi + shift)
        copy = Row(tuple((i, c * scale) for i, c in row.terms), lo, hi, row.origin,
                   row.source, row.kind)
        proof[k] = ProofStep(copy, proof[k].side, proof[k].multiplier / scale)
    elif kind == "flip":
        proof[k] = ProofStep(proof[k].row, -proof[k].side, proof[k].multiplier)
    elif kind == "perturb":
        proof[k] = ProofStep(proof[k].row, proof[k].side,
                             proof[k].multiplier + F(rng.choice((1, -1)), rng.choice((7, 10**9))))
    elif kind == "negate":
        proof[k] = ProofStep(proof[k].row, proof[k].side, -proof[k].multiplier)
    elif kind == "drop":
        del proof[k]
    elif kind == "duplicate":
        proof.append(proof[k])
    elif kind == "swap_row":
        other = system.rows[rng.randrange(len(system.rows))]
        proof[k] = ProofStep(other, proof[k].side, proof[k].multiplier)
    elif kind == "witness":
        name = rng.choice(system.variables)
        moved = cert.witness[name] + F(rng.choice((1, -1)), rng.choice((3, 10**9)))
        return replace(cert, witness=Witness({name: moved}, cert.witness))
    else:
        return replace(cert, value=cert.value + F(1, 10**9))
    return replace(cert, proof=tuple(proof))


@pytest.mark.parametrize(("kind", "size", "seed"),
                         [("scene", 60, 1), ("chain", 60, 4), ("scene", 100, 8)])
def test_the_checker_accepts_exactly_what_the_fraction_verifier_accepts(
        kind: str, size: int, seed: int) -> None:
    """Hundreds of corruptions of real certificates: the checker (QQ arithmetic, rows
    converted once, witnesses derived from verified ones) rejects every one the plain
    Fraction verifier rejects, and accepts the rest."""
    model = _scene(kind, size, seed)
    system = model.system
    domains = get("lp").domains(system, certify=True)  # type: ignore[call-arg]
    assert domains.certificates is not None
    checker = Checker(system)
    rng = random.Random(seed)
    certs = [c for pair in domains.certificates.values() for c in pair if c is not None]
    rejected = tried = 0
    for _ in range(400):
        bad = _corrupt(rng.choice(certs), rng, system)
        if bad is None:
            continue
        truth = proof_problem(system, bad)
        try:
            checker.verify(bad)
            accepted = True
        except CertificateError:
            accepted = False
        assert accepted == (truth is None), (bad.variable, bad.end, truth)
        rejected += not accepted
        tried += 1
    assert rejected > 200  # the corruptions mostly break the certificate
    assert tried - rejected > 10  # and some keep it valid (a row scaled by k > 0)


def _refutation_problem(system: LinearSystem, proof: tuple[ProofStep, ...],
                        total: Fraction) -> str | None:
    """Why ``proof`` is no Farkas certificate of ``system`` with bound sum ``total``, by
    plain Fraction arithmetic (None: it is one)."""
    combo: dict[int, Fraction] = defaultdict(F)
    got = F(0)
    for step in proof:
        bound = step.row.hi if step.side == 1 else step.row.lo if step.side == -1 else None
        if bound is None or step.multiplier < 0 or not _a_model_row(step.row, system):
            return "a bad step"
        m = F(step.multiplier) * step.side
        for i, c in step.row.terms:
            combo[i] += m * c
        got += m * bound
    if any(combo.values()):
        return "the rows do not cancel"
    return None if got == total and total < 0 else "the bounds do not add to the negative total"


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_checker_refutes_exactly_what_the_fraction_verifier_refutes(seed: int) -> None:
    """A contradiction added to a tied scene: the exact backend's Farkas certificate of its
    conflict verifies, and of 150 corruptions of it the checker accepts exactly those
    the plain Fraction verifier accepts."""
    from fesinc.backends.exact import refutation

    rng = random.Random(seed)
    model = _scene("chain" if seed % 2 else "scene", 60, seed)
    a, b = sorted(rng.sample([c.id for c in model.control_points], 2))
    d = model.cp[b].t - model.cp[a].t
    bad = Duration(id="never", interval=Interval(d + 40, d + 41), from_cp=a, to_cp=b)
    system = compile_model(replace(model, constraints=(*model.constraints, bad)))
    conflict = get("exact").feasible(system).conflict
    assert conflict and "never" in conflict
    ref = refutation(system.only(list(conflict)))
    assert ref is not None
    checker = Checker(system)
    checker.verify_refutation(ref)
    assert _refutation_problem(system, ref.proof, ref.total) is None
    rejected = 0
    for _ in range(150):
        proof = list(ref.proof)
        k = rng.randrange(len(proof))
        step = proof[k]
        kind = rng.choice(("flip", "perturb", "negate", "drop", "duplicate", "total", "scale"))
        total = ref.total
        if kind == "flip":
            proof[k] = ProofStep(step.row, -step.side, step.multiplier)
        elif kind == "perturb":
            proof[k] = ProofStep(step.row, step.side, step.multiplier + F(1, 10**9))
        elif kind == "negate":
            proof[k] = ProofStep(step.row, step.side, -step.multiplier)
        elif kind == "drop":
            del proof[k]
        elif kind == "duplicate":
            proof.append(step)
        elif kind == "total":
            total = total + F(rng.choice((1, -1)), 10**9)
        else:  # every multiplier doubled, the total too: still a refutation
            proof = [ProofStep(p.row, p.side, 2 * p.multiplier) for p in proof]
            total = 2 * total
        truth = _refutation_problem(system, tuple(proof), total)
        try:
            checker.verify_refutation(Refutation(tuple(proof), total))
            accepted = True
        except CertificateError:
            accepted = False
        assert accepted == (truth is None), (kind, truth)
        rejected += not accepted
    assert 100 < rejected < 150


# --- 51b2740 / 8e22208: carried domains over long chains of nasty edits -------------------


def _nasty_edit(model: Model, rng: random.Random, k: int) -> Model:
    """One edit of ``model``: a tie (zero width at the current difference), a narrow
    or shifted range, a contradiction, a removal, a widening, a freeze or unfreeze of a
    coordinate or a CP."""
    cps = [c.id for c in model.control_points]
    kind = rng.choice(("tie", "tie", "narrow", "shift", "contradict", "remove", "widen",
                       "freeze", "freeze", "unfreeze"))
    if kind in ("tie", "narrow", "shift", "contradict"):
        a, b = sorted(rng.sample(cps, 2))
        value = rng.random() < 0.5
        d = model.cp[b].v - model.cp[a].v if value else model.cp[b].t - model.cp[a].t
        shift = {"tie": F(0), "narrow": F(0), "shift": F(rng.randrange(-30, 31), 100),
                 "contradict": F(9)}[kind]
        width = F(0) if kind == "tie" else F(rng.randrange(0, 5), 100)
        iv = Interval(d + shift - width, d + shift + width)
        new = (ValueChange if value else Duration)(id=f"n{k}", interval=iv, from_cp=a, to_cp=b)
        return replace(model, constraints=(*model.constraints, new))
    if kind in ("remove", "widen") and model.constraints:
        i = rng.randrange(len(model.constraints))
        c = model.constraints[i]
        if kind == "widen" and isinstance(c, Duration | ValueChange):
            ends = [c.interval.lo, c.interval.hi]
            wide = [None if e is None else e + step for e, step in zip(ends, (-F(1, 7), F(1, 3)),
                                                                       strict=True)]
            changed = list(model.constraints)
            changed[i] = replace(c, interval=Interval(*wide))
            return replace(model, constraints=tuple(changed))
        return replace(model, constraints=model.constraints[:i] + model.constraints[i + 1:])
    if kind == "unfreeze" and model.frozen:
        i = rng.randrange(len(model.frozen))
        return replace(model, frozen=model.frozen[:i] + model.frozen[i + 1:])
    frozen = set(model.frozen)
    free = [c for c in cps if c not in frozen and f"{c}.t" not in frozen
            and f"{c}.v" not in frozen]
    if not free:
        return model
    target = rng.choice(free)
    return replace(model, frozen=(*model.frozen, rng.choice((target, f"{target}.t",
                                                             f"{target}.v"))))


def _carry(model: Model, seed: int, steps: int, small: int | None = None) -> int:
    """:func:`_carried` with ``_update.SMALL_COMPONENT`` set to ``small`` (None: as it is;
    0: every open end through the neighbourhood rounds, whose inner systems hold the
    border at the ends' own witnesses, as on the long chains of real sessions)."""
    from fesinc.backends import _update

    with pytest.MonkeyPatch.context() as m:
        if small is not None:
            m.setattr(_update, "SMALL_COMPONENT", small)
        return _carried(model, seed, steps)


def _carried(model: Model, seed: int, steps: int) -> int:
    """``steps`` nasty edits from ``model``, carried by ``updated_domains``: after each,
    every carried end proven by the independent verifier and equal to a fresh `lp`
    computation; a refusal only where the edited system is infeasible in rationals, its
    conflict infeasible too. Returns how many edits were carried (not refused)."""
    lp = get("lp")
    domains = lp.domains(model.system, certify=True)  # type: ignore[call-arg]
    rng = random.Random(seed)
    carried_count = 0
    for k in range(steps):
        edited = _nasty_edit(model, rng, k)
        system = recompile(edited, model)
        assert system == compile_model(edited)
        edit = edit_between(model.system, system)
        assert edit is not None
        try:
            carried = updated_domains(domains, system, edit, backend="lp")
        except Refused as refused:
            assert not is_feasible(system), f"edit {k} refused on a feasible system"
            assert refused.conflict and not is_feasible(system.only(list(refused.conflict)))
            continue
        assert carried is not None
        assert_proven(system, carried)
        fresh = lp.domains(system, certify=True)  # type: ignore[call-arg]
        assert dict(carried.bounds) == dict(fresh.bounds)
        edited.__dict__["system"] = system
        model, domains = edited, carried
        carried_count += 1
    return carried_count


@settings(deadline=None, max_examples=3)
@given(seed=st.integers(0, 10**6), size=st.sampled_from((40, 70)),
       small=st.sampled_from((None, 0)))
def test_long_chains_of_nasty_edits_on_chained_scenes(seed: int, size: int,
                                                     small: int | None) -> None:
    """Eight edits in a row on chained scenes (ratio rows: vertices no short decimal, so
    witnesses are repaired from their tight rows and repairs are shared)."""
    _carry(_scene("chain", size, seed), seed, 8, small)


@settings(deadline=None, max_examples=3)
@given(seed=st.integers(0, 10**6), size=st.sampled_from((30, 60, 90)),
       small=st.sampled_from((None, 0)))
def test_long_chains_of_nasty_edits_on_generated_scenes(seed: int, size: int,
                                                       small: int | None) -> None:
    """Eight edits in a row on generated scenes with ties and value freezes."""
    _carry(_scene("scene", size, seed), seed, 8, small)


@pytest.mark.parametrize("small", [None, 0])
def test_a_tie_then_its_contradiction_then_a_freeze_on_a_chain(small: int | None) -> None:
    """A fixed sequence of ten edits on one chained scene: most carried, each proven."""
    assert _carry(_scene("chain", 60, 5), 5, 10, small) >= 5


def test_session_edits_keep_domains_equal_to_a_fresh_session() -> None:
    """The session's own path (carried certificates, undo): after each edit, and after
    undoing it, its domains are a fresh session's and proven independently."""
    from fesinc.errors import InconsistentError

    model = _scene("chain", 60, 9)
    session = Session(model, "lp")
    rng = random.Random(9)
    for k in range(8):
        edited = _nasty_edit(session.model, rng, k)
        try:
            session.apply_model(f"edit {k}", edited)
        except InconsistentError:
            assert not is_feasible(compile_model(edited))
            continue
        system = session.model.system
        assert_proven(system, session.domains)
        assert dict(session.domains.bounds) == dict(Session(session.model, "lp").domains.bounds)
        if rng.random() < 0.3:
            session.undo()
            assert_proven(session.model.system, session.domains)


# --- 57fbfa7 / dbca0ba: drags by their definition on larger models ------------------------


@settings(deadline=None, max_examples=25)
@given(st.data())
def test_drags_on_larger_tied_models_equal_the_definition(data: st.DataObject) -> None:
    """Up to 9 CPs and 12 constraints, with ties at the current point (degenerate
    pivots, equality slacks whose columns are dropped), several drags in a row, some
    far outside the domains."""
    model = data.draw(small_models(max_cps=9, max_constraints=12, consistent=True))  # 9: the
    # time grid of a 4-s model has 9 points, and small_models fails drawing a 10th CP on it
    rng = random.Random(data.draw(st.integers(0, 10**6)))
    model = _tied(model, rng, ties=rng.randrange(0, 4), freezes=rng.randrange(0, 2))
    if not is_feasible(model.system):
        return
    session = Session(model, "lp")
    ids = [c.id for c in model.control_points]
    for _ in range(data.draw(st.integers(1, 5))):
        cp = data.draw(st.sampled_from(ids))
        t = F(data.draw(st.integers(-4, 8 * int(model.duration) + 4)), 8)
        v = F(data.draw(st.integers(-12, 12)), 8)
        before = replace(session.model, control_points=tuple(session.model.control_points))
        targets = {f"{cp}.t": t, f"{cp}.v": v}
        expected = by_definition(before, targets)  # the drag's definition, exact domains
        session.move(cp, t=t, v=v)
        assert session.model.assignment() == expected
        got = session.model.assignment()
        x = [got[n] for n in before.system.variables]
        assert all(_holds(r, x) for r in before.system.rows)


def test_drags_on_a_tied_chain_scene_keep_every_row() -> None:
    """A chained scene (ratio rows) with ties: 20 drags, each answer exact: every row
    holds in Fractions, the frozen values kept, the target at its domain's clamp."""
    model = _scene("chain", 80, 13)
    session = Session(model, "lp")
    frozen = session.model.frozen_variables
    free = [c.id for c in model.control_points
            if f"{c.id}.t" not in frozen and f"{c.id}.v" not in frozen]
    rng = random.Random(13)
    for _ in range(20):
        cp = rng.choice(free)
        (tlo, thi) = session.domains[f"{cp}.t"]
        assert tlo is not None and thi is not None
        t = tlo + (thi - tlo) * F(rng.randrange(-20, 121), 100)
        before = session.model.assignment()
        session.move(cp, t=t)
        got = session.model.assignment()
        assert got[f"{cp}.t"] == clamp(t, tlo, thi)
        assert all(got[n] == before[n] for n in frozen)
        x = [got[n] for n in session.model.system.variables]
        assert all(_holds(r, x) for r in session.model.system.rows)


# --- ed0dc32: the peeling solver ----------------------------------------------------------


def _gauss_jordan(eqs: list[dict[int, Fraction]], rhs: list[Fraction], n: int
                  ) -> bool:
    """Whether the system is consistent, by Fraction Gauss-Jordan."""
    rows = [[eq.get(j, F(0)) for j in range(n)] + [b] for eq, b in zip(eqs, rhs, strict=True)]
    r = 0
    for c in range(n):
        p = next((i for i in range(r, len(rows)) if rows[i][c] != 0), None)
        if p is None:
            continue
        rows[r], rows[p] = rows[p], rows[r]
        piv = rows[r][c]
        rows[r] = [v / piv for v in rows[r]]
        for i in range(len(rows)):
            if i != r and rows[i][c] != 0:
                f = rows[i][c]
                rows[i] = [a - f * b for a, b in zip(rows[i], rows[r], strict=True)]
        r += 1
    return all(any(v != 0 for v in row[:n]) or row[n] == 0 for row in rows)


small = st.integers(-6, 6).map(F) | st.builds(F, st.integers(-9, 9), st.integers(1, 7))


@st.composite
def near_triangular(draw: st.DrawFn) -> tuple[list[dict[int, Fraction]], list[Fraction], int]:
    """Chains (each equation one new unknown over earlier ones), singletons, duplicated
    and scaled equations, a few contradicting ones, zero coefficients."""
    n = draw(st.integers(1, 9))
    eqs: list[dict[int, Fraction]] = []
    rhs: list[Fraction] = []
    for j in range(n):
        if draw(st.booleans()):
            back = draw(st.lists(st.integers(0, max(0, j - 1)), max_size=2, unique=True))
            eq = {j: draw(small.filter(bool))}
            for i in back:
                if i != j:
                    eq[i] = draw(small)
            eqs.append(eq)
            rhs.append(draw(small))
    for _ in range(draw(st.integers(0, 4))):
        vs = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=3, unique=True))
        eqs.append({i: draw(small) for i in vs})
        rhs.append(draw(small))
    for _ in range(draw(st.integers(0, 3))):
        if eqs:
            k = draw(st.integers(0, len(eqs) - 1))
            scale = draw(small.filter(bool))
            eqs.append({i: c * scale for i, c in eqs[k].items()})
            rhs.append(rhs[k] * scale + (draw(small) if draw(st.booleans()) else 0))
    return eqs, rhs, n


@settings(deadline=None, max_examples=400)
@given(near_triangular(), st.data())
def test_peeling_solve_is_gauss_jordan(case: tuple[list[dict[int, Fraction]],
                                                   list[Fraction], int],
                                       data: st.DataObject) -> None:
    """``solve`` answers None exactly for an inconsistent system, else a solution of
    every equation, unknowns in no equation (or with zero coefficients only) at their
    defaults."""
    eqs, rhs, n = case
    default = {j: data.draw(small) for j in range(n)}
    got = solve(eqs, rhs, default)
    assert (got is not None) == _gauss_jordan(eqs, rhs, n)
    if got is None:
        return
    for eq, b in zip(eqs, rhs, strict=True):
        assert sum((c * got.get(j, default[j]) for j, c in eq.items()), F(0)) == b
    named = {j for eq in eqs for j, c in eq.items() if c}
    for j in {j for eq in eqs for j in eq} - named:
        assert got[j] == default[j]


def _tied_chain_drag(seed: int) -> tuple[Session, dict[str, Fraction]]:
    """A session on a tied chained scene and one drag's targets (random, some at a
    domain's end), drawn as the review's stress runs drew them."""
    rng = random.Random(seed)
    kind = rng.choice(("chain", "scene"))
    size = rng.choice((40, 80, 150))
    model = _scene(kind, size, seed)
    session = Session(model, "lp")
    frozen = session.model.frozen_variables
    free = [c.id for c in model.control_points
            if f"{c.id}.t" not in frozen and f"{c.id}.v" not in frozen]
    cp = rng.choice(free)
    (tlo, thi), (vlo, vhi) = session.domains[f"{cp}.t"], session.domains[f"{cp}.v"]
    assert None not in (tlo, thi, vlo, vhi)
    t = tlo + (thi - tlo) * F(rng.randrange(-30, 131), 100)  # type: ignore[operator]
    v = vlo + (vhi - vlo) * F(rng.randrange(-30, 131), 100)  # type: ignore[operator]
    if rng.random() < 0.3:
        t = tlo
    if rng.random() < 0.3:
        v = vhi
    return session, {f"{cp}.t": t, f"{cp}.v": v}


def _first_off_definition(model: Model, targets: dict[str, Fraction],
                          answer: Mapping[str, Fraction]) -> str | None:
    """The first variable in the strategy's order whose value in ``answer`` is not its
    previous value clamped into its exact domain given the frozen values, the targets
    and ``answer``'s values of the variables before it (None: ``answer`` is the drag's
    definition all along)."""
    from fesinc.strategies import variable_order

    prev = model.assignment()
    frozen = model.frozen_variables
    placed = {n: prev[n] for n in frozen}
    placed.update({n: answer[n] for n in targets})
    exact = get("exact")
    for name in variable_order(model, model.strategy.order):
        if name in placed:
            continue
        lo, hi = exact.domains(model.system, placed)[name]
        assert lo is not None and hi is not None
        if answer[name] != clamp(prev[name], lo, hi):
            return name
        placed[name] = answer[name]
    return None


def test_the_local_simplex_drag_is_the_definition_on_a_tied_chain() -> None:
    """The drag on the local simplex (the session's path) on a tied chained scene of 40
    CPs: every variable at its previous value clamped into its exact conditional domain.
    (On the 150-CP drag of the next test it is too, checked by the review in 120 s.)"""
    session, targets = _tied_chain_drag(18)
    before = session.model
    cp = next(iter(targets))[:-2]
    session.move(cp, t=targets[f"{cp}.t"], v=targets[f"{cp}.v"])
    assert _first_off_definition(before, targets, session.model.assignment()) is None


@pytest.mark.xfail(strict=True, reason="the neighbourhood walk on the lp backend "
                   "(engine._Walk._walk_changes, LOCAL_SIMPLEX off: the fallback path, and the "
                   "oracle of test_engine_drag's walk comparison) moves c0_s0_ly0.t from 0.48 "
                   "to 0.448 though 0.48 stays in its domain given the variables placed before "
                   "it (lp's and exact's domain there: [0.28, 0.78]); on the exact backend the "
                   "walk is the definition; identical at 75bd1f5, so not from today's commits")
def test_the_walk_drag_is_the_definition_on_a_tied_chain() -> None:
    """The same drag by the neighbourhood walk on `lp`, given the session's domains."""
    from fesinc.strategies import engine, resolve

    session, targets = _tied_chain_drag(26)
    with pytest.MonkeyPatch.context() as m:
        m.setattr(engine, "LOCAL_SIMPLEX", False)
        walk = resolve(session.model, targets=targets, backend="lp", domains=session.domains,
                       suspects=targets).model
    assert _first_off_definition(session.model, targets, walk.assignment()) is None
