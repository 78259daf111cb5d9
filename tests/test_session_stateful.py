"""A stateful test of the editing session (issue 12): random edit sequences on small scenes.

A hypothesis ``RuleBasedStateMachine`` drives a :class:`~fesinc.session.Session` on
generated scenes and long chained takes (30-80 CPs) and on the example models with the
editor's operations:
move (targets inside and outside the domain), add a constraint (every type, intervals
around the animation's values, arbitrary ones, or outside a domain: refused for sure),
remove, modify, freeze and unfreeze (a CP or one coordinate), insert a library block,
undo and redo. After every step (the first two checks once per new pair of model and
domains: a refusal, a move or an undo that gives back a checked pair is not recomputed):

- the session's domains equal its backend's domains computed from scratch on the
  session's model (certified when the session's are), bound for bound as Fractions,
  over every variable (and at the end
  of each sequence they lie within the backend's stated tolerance of the ``exact``
  backend's, the oracle);
- every certificate the session's domains carry verifies
  (:func:`fesinc.checker.verify_certificates`); when the opening domains carry
  certificates (an incremental session reuses them), every later state must
  (``FESINC_REQUIRE_CERTIFICATES=1``: always, with a certifying backend);
- the animation satisfies every row exactly (:func:`fesinc.model.linear.evaluate`);
- a refused step (``InconsistentError`` or ``ModelError``) leaves the state
  byte-identical: model (``fesinc.io.jsonformat``), domains (bounds, certificates),
  history and future; a step that adds no history changes nothing either;
- undo and redo give back exactly the states the operations left.

The default profile runs a bounded version (well under a minute);
``FESINC_HYPOTHESIS=thorough`` runs longer sequences on more examples.
"""

from __future__ import annotations

import json
import os
from dataclasses import replace
from fractions import Fraction
from typing import Any

from hypothesis import Phase, event, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

import fesinc
from fesinc.api import refute
from fesinc.backends.base import CertifyingBackend, Domains, Status
from fesinc.blocks import library
from fesinc.certificates import certificates_json
from fesinc.checker import verify_certificates
from fesinc.errors import InconsistentError, ModelError
from fesinc.io.jsonformat import dumps
from fesinc.model.constraints import CONSTRAINT_TYPES, Constraint, TimeRange, ValueRange
from fesinc.model.interval import Interval
from fesinc.model.linear import evaluate
from fesinc.model.numbers import fraction_text
from fesinc.session import Session
from fesinc.testing.scenes import generate_chain_scene, generate_scene
from fesinc.testing.strategies_hypothesis import _constraint
from tests.conftest import EXAMPLES

THOROUGH = os.environ.get("FESINC_HYPOTHESIS") == "thorough"
# Certificates are required from the opening on when the session's opening domains carry
# them; FESINC_REQUIRE_CERTIFICATES=1 requires them of a certifying backend regardless.
REQUIRE_CERTIFICATES = os.environ.get("FESINC_REQUIRE_CERTIFICATES") == "1"
BACKEND = "lp"  # the editor's default, the backend the incremental session serves
EXAMPLE_FILES = ("smile.json", "scene.json", "draft.json")
BLOCKS = tuple(library())
CONFLICT_CHECK_LIMIT = 8  # conflicts up to this size are checked irreducible origin by origin


def _end(x: Fraction | None) -> str | None:
    return None if x is None else fraction_text(x)


def domains_text(d: Domains, system: fesinc.LinearSystem) -> str:
    """The domains as canonical JSON text: status, kind, every bound exactly, certificates."""
    doc: dict[str, Any] = {
        "status": d.status.value, "backend": d.backend, "kind": d.kind.value,
        "tolerance": fraction_text(d.tolerance), "conflict": list(d.conflict),
        "bounds": {name: [_end(lo), _end(hi)] for name, (lo, hi) in d.bounds.items()},
        "grid": None if d.grid is None else {k: fraction_text(v) for k, v in d.grid.items()},
        "certificates": None if d.certificates is None
        else certificates_json(d.certificates, system)}
    return json.dumps(doc, sort_keys=True)


def snapshot(s: Session) -> tuple[str, ...]:
    """Everything a refused operation must leave as it was, serialised."""
    model = s.model
    return (dumps(model), domains_text(s.domains, model.system), json.dumps(s.history),
            json.dumps(s.future), str((s.can_undo, s.can_redo, s.dirty, s.backend.name,
                                       s.path)))


def _beyond(lo: Fraction, hi: Fraction, above: bool, step: Fraction) -> Interval:
    """An interval of width ``step`` just outside ``[lo, hi]``, above or below it."""
    return Interval(hi + step, hi + 2 * step) if above else Interval(lo - 2 * step, lo - step)


class SessionMachine(RuleBasedStateMachine):
    """Random editing sequences on one session; see the module docstring."""

    def __init__(self) -> None:
        super().__init__()
        self.s: Session | None = None
        self.past: list[tuple[str, ...]] = []  # the states undo must give back, last first
        self.ahead: list[tuple[str, ...]] = []  # the states redo must give back, last first
        self.certified = False
        self.counter = 0
        self.checked: dict[tuple[int, str], fesinc.Model] = {}

    # --- setting up ---------------------------------------------------------------------------

    @initialize(scene=st.one_of(
        st.tuples(st.sampled_from(("generated", "chain")), st.integers(30, 80),
                  st.integers(0, 2**16)),
        st.tuples(st.just("example"), st.sampled_from(EXAMPLE_FILES), st.just(0))))
    def open_scene(self, scene: tuple[str, Any, int]) -> None:
        kind, what, seed = scene
        if kind == "example":
            model = fesinc.load(EXAMPLES / what)
        else:
            make = generate_scene if kind == "generated" else generate_chain_scene
            model = make(what, seed=seed)
        self.s = Session(model, BACKEND)
        self.s.history_kept = 2  # deeper undo steps get their domains back when restored
        self.certified = self.s.domains.certificates is not None or (
            REQUIRE_CERTIFICATES and self.s.backend.capabilities.certifies)

    @property
    def session(self) -> Session:
        assert self.s is not None
        return self.s

    def _new_id(self, stem: str) -> str:
        taken = set(self.session.model.constraint) | set(self.session.model.cp)
        while True:
            self.counter += 1
            cid = f"{stem}{self.counter}"
            if cid not in taken:
                return cid

    def _attempt(self, label: str, op: Any) -> Exception | None:
        """Run ``op``; a refusal must change nothing, and so must a step adding no history.
        Keeps the undo/redo expectations in step with the session's history."""
        s = self.session
        before = snapshot(s)
        depth = len(s.history)
        try:
            op()
        except (InconsistentError, ModelError) as exc:
            assert snapshot(s) == before, f"refused {label} changed the state"
            event(f"{label.split()[0]}: refused ({type(exc).__name__})")
            return exc
        event(f"{label.split()[0]}: {'done' if len(s.history) > depth else 'no change'}")
        if len(s.history) == depth + 1:
            assert not s.future and s.history[:-1] == tuple(json.loads(before[2]))
            self.past.append(before)
            self.ahead.clear()
        else:
            assert snapshot(s) == before, f"{label} added no history but changed the state"
        return None

    def _cp(self, data: st.DataObject) -> str:
        return data.draw(st.sampled_from([c.id for c in self.session.model.control_points]))

    # --- the operations -----------------------------------------------------------------------

    @rule(data=st.data(), coords=st.sampled_from(("t", "v", "tv")),
          where=st.sampled_from(("inside", "inside", "below", "above")),
          share=st.integers(0, 20))
    def move(self, data: st.DataObject, coords: str, where: str, share: int) -> None:
        s = self.session
        cp = self._cp(data)
        before = s.domains
        request: dict[str, Fraction] = {}
        for coord in coords:
            lo, hi = before[f"{cp}.{coord}"]
            assert lo is not None and hi is not None  # times and values have finite ranges
            if where == "inside":
                request[coord] = lo + (hi - lo) * Fraction(share, 20)
            elif where == "below":
                request[coord] = lo - Fraction(share + 1, 10)
            else:
                request[coord] = hi + Fraction(share + 1, 10)
        result = None

        def op() -> None:
            nonlocal result
            result = s.move(cp, t=request.get("t"), v=request.get("v"))

        assert self._attempt(f"move {cp}", op) is None, "a move is never refused"
        assert result is not None
        for coord, x in request.items():
            name = f"{cp}.{coord}"
            lo, hi = before[name]
            got = result.applied[name]
            assert lo is not None and hi is not None and lo <= got <= hi, (name, got, lo, hi)
            if len(request) == 1:  # one coordinate alone is clamped into its own domain
                assert got == min(max(x, lo), hi), (name, x, got, lo, hi)
        assert s.domains.bounds == before.bounds, "a move changes no domain"

    @rule(data=st.data(), kind=st.sampled_from(sorted(CONSTRAINT_TYPES)),
          mode=st.sampled_from(("consistent", "consistent", "arbitrary", "outside")))
    def add_constraint(self, data: st.DataObject, kind: str, mode: str) -> None:
        s = self.session
        model = s.model
        cid = self._new_id("k")
        c: Constraint | None
        if mode == "outside":  # a range beyond a free coordinate's domain: refused for sure
            cp = self._cp(data)
            coord = data.draw(st.sampled_from(("t", "v")))
            lo, hi = s.domains[f"{cp}.{coord}"]
            assert lo is not None and hi is not None
            interval = _beyond(lo, hi, data.draw(st.booleans()), Fraction(1, 20))
            c = TimeRange(id=cid, interval=interval, cp=cp) if coord == "t" \
                else ValueRange(id=cid, interval=interval, cp=cp)
        else:
            c = _constraint(data.draw, cid, kind, list(model.cp), dict(model.cp), model.gap,
                            mode == "consistent", False)
        if c is None:
            return
        refused = self._attempt(f"add {c}", lambda: s.add_constraint(c))
        if mode == "consistent":  # the animation satisfies it: accepted
            assert refused is None, refused
        if mode == "outside":
            assert isinstance(refused, InconsistentError)
        if isinstance(refused, InconsistentError):
            self._check_conflict(model.with_constraints((*model.constraints, c)), c.id,
                                 refused.conflict)
        elif refused is None:
            assert s.model.constraint[c.id] == c

    def _check_conflict(self, model: fesinc.Model, new: str, conflict: tuple[str, ...]) -> None:
        """A refusal's conflict names the new constraint, is infeasible (a Farkas
        certificate checked exactly) and, when the backend promises it, irreducible."""
        assert new in conflict, (new, conflict)
        system = model.system
        refute(system, conflict)
        backend = self.session.backend
        if backend.capabilities.irreducible and len(conflict) <= CONFLICT_CHECK_LIMIT:
            for origin in conflict:
                rest = [o for o in conflict if o != origin]
                assert backend.feasible(system.only(rest)).status is not Status.INFEASIBLE, (
                    f"conflict {conflict} stays infeasible without {origin}")

    @precondition(lambda self: self.s is not None and bool(self.s.model.constraints))
    @rule(data=st.data())
    def remove_constraint(self, data: st.DataObject) -> None:
        s = self.session
        cid = data.draw(st.sampled_from([c.id for c in s.model.constraints]))
        assert self._attempt(f"delete {cid}", lambda: s.delete_constraint(cid)) is None
        assert cid not in s.model.constraint

    @precondition(lambda self: self.s is not None and bool(self.s.model.constraints))
    @rule(data=st.data(), consistent=st.booleans())
    def modify_constraint(self, data: st.DataObject, consistent: bool) -> None:
        s = self.session
        model = s.model
        old = data.draw(st.sampled_from(model.constraints))
        on = list(old.cps()) if len(old.cps()) >= 2 else list(model.cp)
        c = _constraint(data.draw, old.id, old.TYPE, on, dict(model.cp), model.gap,
                        consistent, False)
        if c is None:
            return
        refused = self._attempt(f"modify {old.id}", lambda: s.modify_constraint(old.id, c))
        if consistent:
            assert refused is None, refused
        if refused is None:
            assert s.model.constraint[old.id] == c

    @rule(data=st.data(), coord=st.sampled_from(("", ".t", ".v")))
    def freeze(self, data: st.DataObject, coord: str) -> None:
        s = self.session
        entry = self._cp(data) + coord
        assert self._attempt(f"freeze {entry}", lambda: s.freeze(entry)) is None, \
            "freezing at the current values is never refused"
        frozen = s.model.frozen_variables
        cp = entry.split(".")[0]
        for name in ((f"{cp}.t", f"{cp}.v") if not coord else (entry,)):
            value = s.model.assignment()[name]
            assert name in frozen and s.domains[name] == (value, value)

    @rule(data=st.data(), coord=st.sampled_from(("", ".t", ".v")), frozen=st.booleans())
    def unfreeze(self, data: st.DataObject, coord: str, frozen: bool) -> None:
        s = self.session
        entries = sorted({e.split(".")[0] for e in s.model.frozen})
        if frozen and entries:  # a frozen CP, or one coordinate of it
            entry = data.draw(st.sampled_from(entries)) + coord
        else:  # any CP: refused (ModelError) when not frozen
            entry = self._cp(data) + coord
        refused = self._attempt(f"unfreeze {entry}", lambda: s.unfreeze(entry))
        cp = entry.split(".")[0]
        if refused is None:
            names = (f"{cp}.t", f"{cp}.v") if not coord else (entry,)
            assert not set(names) & s.model.frozen_variables
        else:
            assert isinstance(refused, ModelError)

    @rule(data=st.data(), block=st.sampled_from(BLOCKS), share=st.integers(0, 100),
          follow=st.booleans())
    def insert_block(self, data: st.DataObject, block: str, share: int, follow: bool) -> None:
        s = self.session
        model = s.model
        instances = [i.name for i in model.instances]
        after = data.draw(st.sampled_from(instances)) if follow and instances else None
        at = None if after else Fraction(round(model.duration * share * model.fps / 100),
                                          model.fps)
        prefix = self._new_id("blk") + "_"
        got: list[Any] = []
        refused = self._attempt(f"insert {block}", lambda: got.append(
            s.insert_block(block, at, prefix, after=after)))
        if refused is None:
            inst = got[0]
            assert inst in s.model.instances and set(inst.control_points) <= set(s.model.cp)

    @rule()
    def undo(self) -> None:
        self._history_step(self.session.undo, self.past, self.ahead)

    @rule()
    def redo(self) -> None:
        self._history_step(self.session.redo, self.ahead, self.past)

    def _history_step(self, step: Any, source: list[tuple[str, ...]],
                      target: list[tuple[str, ...]]) -> None:
        """Undo or redo: the state ``source`` expects comes back (model and domains)."""
        s = self.session
        before = snapshot(s)
        done = step()
        assert done == bool(source)
        if done:
            assert snapshot(s)[:2] == source.pop()[:2], "undo/redo did not give back the state"
            target.append(before)
        else:
            assert snapshot(s) == before

    # --- after every step -----------------------------------------------------------------

    @invariant()
    def domains_are_from_scratch_and_certified(self) -> None:
        """The domains equal the backend's from scratch and their certificates verify;
        a (model, domains) pair checked before (an undone state, a refusal, a move) is
        not checked again — the serialised domains say whether anything changed."""
        if self.s is None:
            return
        s = self.s
        model, d = s.model, s.domains
        system = model.system
        seen = (id(model), domains_text(d, system))
        if seen in self.checked:
            return
        assert d.status is Status.FEASIBLE
        assert set(d.bounds) == set(system.variables)
        backend = s.backend
        if d.certificates is not None:  # certified ends are proven exact: compare with those
            assert isinstance(backend, CertifyingBackend) and backend.capabilities.certifies
            verify_certificates(system, d.certificates, d.bounds)
            fresh = backend.domains(system, certify=True)
        else:
            assert not self.certified, "the session's domains lost their certificates"
            fresh = backend.domains(system)
        assert fresh.status is Status.FEASIBLE and fresh.kind == d.kind
        for name in system.variables:  # exact equality of Fractions, every variable
            assert d.bounds[name] == fresh.bounds[name], (name, d.bounds[name],
                                                          fresh.bounds[name])
        self.checked[seen] = model  # keeps the model alive: its id stays its own

    def teardown(self) -> None:
        """The last state's domains lie within the backend's tolerance of the ``exact``
        backend's (once per sequence: the oracle costs ten times an ``lp`` computation)."""
        if self.s is None:
            return
        model, d = self.s.model, self.s.domains
        oracle = fesinc.domains(model, "exact")
        for name in model.system.variables:
            for mine, truth in zip(d.bounds[name], oracle.bounds[name], strict=True):
                assert (mine is None) == (truth is None), (name, d.bounds[name],
                                                           oracle.bounds[name])
                if mine is not None and truth is not None:
                    assert abs(mine - truth) <= d.tolerance, (name, d.bounds[name],
                                                              oracle.bounds[name])

    @invariant()
    def animation_satisfies_every_row(self) -> None:
        if self.s is None:
            return
        model = self.s.model
        assert evaluate(model.system, model.assignment()) == []


# No explain phase: it re-runs a failing sequence dozens of times (a minute or more here).
SESSION_SETTINGS = settings(max_examples=100 if THOROUGH else 10,
                            stateful_step_count=40 if THOROUGH else 12, deadline=None,
                            phases=(Phase.explicit, Phase.reuse, Phase.generate, Phase.shrink))
TestSession = SessionMachine.TestCase
TestSession.settings = SESSION_SETTINGS


def test_snapshot_sees_a_changed_bound() -> None:
    """The byte comparison would notice a refusal that changed one domain's end."""
    s = Session(generate_scene(30, seed=3), BACKEND)
    before = snapshot(s)
    name, (lo, hi) = next((n, b) for n, b in s.domains.bounds.items() if b[0] != b[1])
    assert lo is not None
    shifted = replace(s.domains, bounds={**s.domains.bounds, name: (lo + Fraction(1, 10**9),
                                                                    hi)})
    assert domains_text(shifted, s.model.system) != before[1]
