"""Certified domains carried across edits (fesinc.backends._update) against from-scratch ones.

Random chains of edits — constraints added (some contradicting), removed and
modified, CPs and coordinates frozen and unfrozen — on generated scenes: after
every edit the carried domains equal the certified ``lp`` domains of the edited
model computed afresh, every certificate verifies with a fresh checker, and a
refused edit's conflict is infeasible and irreducible.
"""

from __future__ import annotations

import random
from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fesinc.backends._highs import feasible_point
from fesinc.backends._update import Refused, edit_between, updated_domains
from fesinc.backends.base import Domains
from fesinc.backends.registry import get
from fesinc.checker import verify_certificates
from fesinc.model.animation import Model, compile_model, recompile
from fesinc.model.constraints import Duration, ValueChange
from fesinc.model.interval import Interval
from fesinc.model.linear import LinearSystem
from fesinc.testing.scenes import generate_scene


def _edit(model: Model, rng: random.Random, k: int) -> Model:
    """One random edit of ``model`` (its animation kept)."""
    cps = [c.id for c in model.control_points]
    kind = rng.choice(("add", "add", "contradict", "remove", "modify", "freeze", "unfreeze"))
    if kind in ("add", "contradict"):
        a, b = sorted(rng.sample(cps, 2))
        if rng.random() < 0.5:
            d = model.cp[b].v - model.cp[a].v
            cls: type[Duration] | type[ValueChange] = ValueChange
        else:
            d = model.cp[b].t - model.cp[a].t
            cls = Duration
        shift = Fraction(rng.randrange(-20, 21), 100) if kind == "add" else Fraction(7)
        width = Fraction(rng.randrange(0, 40), 100)
        c = cls(id=f"e{k}", interval=Interval(d + shift - width, d + shift + width),
                from_cp=a, to_cp=b)
        return replace(model, constraints=(*model.constraints, c))
    if kind in ("remove", "modify") and model.constraints:
        i = rng.randrange(len(model.constraints))
        old = model.constraints[i]
        if kind == "modify" and isinstance(old, Duration | ValueChange):
            lo, hi = old.interval.lo, old.interval.hi
            wider = Interval(None if lo is None else lo - Fraction(1, 10),
                             None if hi is None else hi + Fraction(1, 20))
            return replace(model, constraints=(*model.constraints[:i],
                                               replace(old, interval=wider),
                                               *model.constraints[i + 1:]))
        return replace(model, constraints=model.constraints[:i] + model.constraints[i + 1:])
    if kind == "unfreeze" and model.frozen:
        i = rng.randrange(len(model.frozen))
        return replace(model, frozen=model.frozen[:i] + model.frozen[i + 1:])
    free = [c for c in cps if c not in model.frozen and f"{c}.t" not in model.frozen
            and f"{c}.v" not in model.frozen]
    target = rng.choice(free)
    return replace(model, frozen=(*model.frozen, rng.choice((target, f"{target}.t",
                                                             f"{target}.v"))))


def _check_refusal(system: LinearSystem, conflict: tuple[str, ...]) -> None:
    assert conflict
    assert feasible_point(system.only(list(conflict)), {}) is None
    for origin in conflict:
        rest = [o for o in conflict if o != origin]
        assert not rest or feasible_point(system.only(rest), {}) is not None, origin


def _same(carried: Domains, fresh: Domains, system: LinearSystem) -> None:
    assert dict(carried.bounds) == dict(fresh.bounds)
    assert carried.certificates is not None
    verify_certificates(system, carried.certificates, carried.bounds)


def _edits_carried(model: Model, seed: int, steps: int) -> None:
    """``steps`` random edits from ``model``: after each, the system edited in place is the
    one compiled afresh, and the carried domains equal the certified ``lp`` domains
    computed afresh (every certificate verified), or the refusal's conflict is
    infeasible and irreducible."""
    lp = get("lp")
    domains = lp.domains(model.system, certify=True)  # type: ignore[call-arg]
    rng = random.Random(seed)
    for k in range(steps):
        edited = _edit(model, rng, k)
        system = recompile(edited, model)
        afresh = compile_model(edited)
        assert system == afresh  # edited in place, as if compiled afresh
        for part in ("indptr", "indices", "data", "lo", "hi"):  # and its lowering gathered
            assert np.array_equal(getattr(system.csr, part), getattr(afresh.csr, part))
        edit = edit_between(model.system, system)
        assert edit is not None
        fresh = lp.domains(system, certify=True)  # type: ignore[call-arg]
        try:
            carried = updated_domains(domains, system, edit, backend="lp")
        except Refused as refused:
            assert not fresh.feasible
            _check_refusal(system, refused.conflict)
            continue
        assert fresh.feasible and carried is not None
        _same(carried, fresh, system)
        edited.__dict__["system"] = system
        model, domains = edited, carried


@pytest.mark.parametrize("small", [None, 0], ids=["components", "neighbourhoods"])
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), size=st.sampled_from((24, 40, 60)))
def test_carried_domains_equal_fresh_ones(small: int | None, seed: int, size: int) -> None:
    """As many edits as above; ``neighbourhoods``: open ends certified on growing
    neighbourhoods even in these small components (``SMALL_COMPONENT`` 0), as in large
    ones."""
    from fesinc.backends import _update

    with pytest.MonkeyPatch.context() as mp:
        if small is not None:
            mp.setattr(_update, "SMALL_COMPONENT", small)
        _edits_carried(generate_scene(size, seed=seed % 50), seed, 5)


def test_an_edit_that_changes_nothing_keeps_the_domains() -> None:
    model = generate_scene(30, seed=2)
    domains = get("lp").domains(model.system, certify=True)  # type: ignore[call-arg]
    same = replace(model, name="renamed")
    system = recompile(same, model)
    edit = edit_between(model.system, system)
    assert edit is not None and not edit.added and not edit.removed
    assert updated_domains(domains, system, edit, backend="lp") is domains


def test_other_variables_are_not_carried() -> None:
    small, large = generate_scene(20, seed=1), generate_scene(30, seed=1)
    assert edit_between(small.system, large.system) is None


@pytest.mark.parametrize("seed", [0, 3])
def test_a_refused_edit_names_an_irreducible_conflict(seed: int) -> None:
    model = generate_scene(60, seed=seed)
    domains = get("lp").domains(model.system, certify=True)  # type: ignore[call-arg]
    a, b = model.control_points[3].id, model.control_points[9].id
    d = model.cp[b].t - model.cp[a].t
    bad = Duration(id="impossible", interval=Interval(d + 50, d + 51), from_cp=a, to_cp=b)
    edited = replace(model, constraints=(*model.constraints, bad))
    system = recompile(edited, model)
    edit = edit_between(model.system, system)
    assert edit is not None
    with pytest.raises(Refused) as refused:
        updated_domains(domains, system, edit, backend="lp")
    assert "impossible" in refused.value.conflict
    _check_refusal(system, refused.value.conflict)


def test_the_session_refuses_from_the_carried_certificates_and_says_who_explained() -> None:
    from fesinc.errors import InconsistentError
    from fesinc.session import Session

    s = Session(generate_scene(60, seed=4), "lp")
    before = s.domains
    a, b = s.model.control_points[2].id, s.model.control_points[8].id
    d = s.model.cp[b].t - s.model.cp[a].t
    never = Duration(id="never", interval=Interval(d + 90, d + 91), from_cp=a, to_cp=b)
    with pytest.raises(InconsistentError) as refused:
        s.add_constraint(never)
    assert "never" in refused.value.conflict and refused.value.explained_by == "lp"
    assert s.domains is before and not s.can_undo
    edited = replace(s.model, constraints=(*s.model.constraints, never))
    _check_refusal(recompile(edited, s.model), refused.value.conflict)



def _counting_vertex(mp: pytest.MonkeyPatch) -> list[int]:
    """Count the witnesses ``_Update._vertex`` repairs (its answers that are not None)."""
    from fesinc.backends import _update

    used = [0]
    found = _update._Update._vertex

    def counted(self: _update._Update, *args: object) -> object:
        out = found(self, *args)  # type: ignore[arg-type]
        used[0] += out is not None
        return out

    mp.setattr(_update._Update, "_vertex", counted)
    return used


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), size=st.sampled_from((60, 100)))
def test_witnesses_repaired_on_chained_scenes_give_fresh_domains(seed: int, size: int) -> None:
    """Edits of chained scenes (ratios: vertices that are no short decimals, so witnesses
    are repaired from the tight rows of their neighbourhood alone, ``_Update._vertex``):
    the carried domains equal those computed afresh, every certificate verified."""
    from fesinc.backends import _update
    from fesinc.testing.scenes import generate_chain_scene

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_update, "SMALL_COMPONENT", 0)  # as on a long take's component
        _edits_carried(generate_chain_scene(size, seed=seed % 20), seed, 3)


def test_a_freeze_on_a_chain_repairs_witnesses_from_their_neighbourhood() -> None:
    """Freezing a CP of a chained scene takes the neighbourhood-vertex repair (the path
    the test above exercises) and gives the domains computed afresh."""
    from fesinc.testing.scenes import generate_chain_scene

    lp = get("lp")
    model = generate_chain_scene(100)
    domains = lp.domains(model.system, certify=True)  # type: ignore[call-arg]
    edited = replace(model, frozen=(*model.frozen, model.control_points[10].id))
    system = recompile(edited, model)
    edit = edit_between(model.system, system)
    assert edit is not None
    with pytest.MonkeyPatch.context() as mp:
        used = _counting_vertex(mp)
        carried = updated_domains(domains, system, edit, backend="lp")
    assert used[0] > 0
    assert carried is not None
    _same(carried, lp.domains(system, certify=True), system)  # type: ignore[call-arg]
