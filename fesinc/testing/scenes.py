"""Generated scenes: consistent animations of any size with every constraint type.

Benchmarks and scale tests need models far larger than the hand-written
examples, built the way an animator builds them: expression blocks (smiles,
blinks, brow raises, as in ``tools/make_examples.py``) repeated along a
timeline on several characters' parameters, a few links between expressions
and between characters (so that the constraint graph has components larger
than one block), and some freezes. Every value is a short decimal, and the
animation satisfies every row exactly (checked with :func:`evaluate` before the
model is returned), so the scene is consistent by construction.
"""

from __future__ import annotations

import math
import os
import random
from dataclasses import replace
from fractions import Fraction
from functools import cache
from typing import TYPE_CHECKING

from fesinc.model.animation import ControlPoint, Model, Parameter
from fesinc.model.constraints import (
    Constraint,
    Duration,
    Linear,
    RelativeDuration,
    RelativeValue,
    Speed,
    TimeRange,
    ValueChange,
    ValueRange,
)
from fesinc.model.interval import Interval
from fesinc.model.linear import evaluate
from fesinc.model.numbers import NumberLike, to_fraction

if TYPE_CHECKING:
    from fesinc.interop.recording import Recording

__all__ = ["BENCHMARK_SIZES", "generate_chain_scene", "generate_scene", "recording_scene"]

BENCHMARK_SIZES = (16, 100, 400, 1000, 4000)
"""The scene sizes the benchmarks use (control points)."""

PERIOD = Fraction(4)  # one cycle of expressions on a character's timeline, in seconds
CYCLES_PER_CHARACTER = 5
CHANNELS = ("mouth_l_x", "mouth_l_y", "mouth_r_x", "mouth_r_y", "eyelid_l_close",
            "eyelid_r_close", "brow_l_raise", "brow_r_raise")


def _f(text: str | int) -> Fraction:
    return Fraction(text)


def _iv(lo: Fraction | str | int | None, hi: Fraction | str | int | None) -> Interval:
    return Interval(None if lo is None else Fraction(lo), None if hi is None else Fraction(hi))


class _Builder:
    """Accumulates CPs and constraints; ``cps`` maps id -> (parameter, t, v)."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.cps: dict[str, tuple[str, Fraction, Fraction]] = {}
        self.constraints: list[Constraint] = []
        self.frozen: list[str] = []

    def cp(self, cid: str, parameter: str, t: Fraction, v: Fraction) -> None:
        self.cps[cid] = (parameter, t, v)

    def t(self, cid: str) -> Fraction:
        return self.cps[cid][1]

    def v(self, cid: str) -> Fraction:
        return self.cps[cid][2]

    def add(self, c: Constraint) -> None:
        self.constraints.append(c)

    def jitter(self, steps: int = 2) -> Fraction:
        """A small time shift, a multiple of 0.04 s (one frame at 25 fps)."""
        return Fraction(self.rng.randint(-steps, steps), 25)


def _smile(b: _Builder, p: str, ch: str, start: Fraction) -> tuple[str, str]:
    """The paper's trapezoid on four mouth channels; returns (first CP, peak CP)."""
    peak = b.rng.choice((_f("0.5"), _f("0.6"), _f("0.7")))
    apply = b.rng.choice((_f("0.32"), _f("0.4"), _f("0.48")))
    times = [start, start + apply, start + apply + 1, start + apply + _f("1.6")]
    yv = [_f(0), peak, peak - _f("0.1"), _f(0)]
    for side in ("l", "r"):
        for k in range(4):
            b.cp(f"{p}{side}y{k}", f"{ch}mouth_{side}_y", times[k], yv[k])
            b.cp(f"{p}{side}x{k}", f"{ch}mouth_{side}_x", times[k], yv[k] / 2)
    lo_start = max(_f(0), start - _f("0.2"))
    b.add(TimeRange(id=f"{p}start", interval=_iv(lo_start, start + _f("0.3")), cp=f"{p}ly0"))
    b.add(ValueRange(id=f"{p}rest0", interval=_iv(0, 0), cp=f"{p}ly0"))
    b.add(ValueRange(id=f"{p}rest3", interval=_iv(0, 0), cp=f"{p}ly3"))
    b.add(ValueRange(id=f"{p}peak", interval=_iv("0.3", "0.8"), cp=f"{p}ly1"))
    b.add(Duration(id=f"{p}apply", interval=_iv("0.2", "0.6"), from_cp=f"{p}ly0",
                   to_cp=f"{p}ly1"))
    b.add(Duration(id=f"{p}hold", interval=_iv("0.5", None), from_cp=f"{p}ly1",
                   to_cp=f"{p}ly2"))
    b.add(ValueChange(id=f"{p}sag", interval=_iv("-0.2", 0), from_cp=f"{p}ly1",
                      to_cp=f"{p}ly2"))
    b.add(RelativeDuration(id=f"{p}relax", interval=_iv(1, 2), span=(f"{p}ly2", f"{p}ly3"),
                           relative_to=(f"{p}ly0", f"{p}ly1")))
    b.add(Speed(id=f"{p}rise", interval=_iv(None, "2.5"), from_cp=f"{p}ly0", to_cp=f"{p}ly1"))
    b.add(Speed(id=f"{p}fall", interval=_iv("-1.5", None), from_cp=f"{p}ly2", to_cp=f"{p}ly3"))
    # "the held value stays 1 to 1.5 times as far below the top as the peak": a ratio whose
    # denominator v_ly1 - 1 is negative (sign "-").
    b.add(RelativeValue(id=f"{p}droop", interval=_iv(1, "1.5"), cp=f"{p}ly2", p=_f(1),
                        relative_to=f"{p}ly1", q=_f(1), sign=-1))
    for k in range(4):
        for a, c, name in (("ly", "ry", "sync"), ("ly", "lx", "xsync"), ("ry", "rx", "rxsync")):
            b.add(Linear(id=f"{p}{name}{k}", interval=_iv(0, 0),
                         terms=((f"{p}{a}{k}.t", _f(1)), (f"{p}{c}{k}.t", _f(-1)))))
    for k in (1, 2):
        b.add(RelativeValue(id=f"{p}sym{k}", interval=_iv("9/10", "11/10"), cp=f"{p}ry{k}",
                            p=_f(0), relative_to=f"{p}ly{k}", q=_f(0)))
        b.add(RelativeValue(id=f"{p}widen{k}", interval=_iv("0.3", "0.7"), cp=f"{p}lx{k}",
                            p=_f(0), relative_to=f"{p}ly{k}", q=_f(0)))
        b.add(RelativeValue(id=f"{p}rwiden{k}", interval=_iv("0.3", "0.7"), cp=f"{p}rx{k}",
                            p=_f(0), relative_to=f"{p}ry{k}", q=_f(0)))
    for side in ("lx", "rx", "ry"):
        for k in (0, 3):
            b.add(ValueRange(id=f"{p}{side}rest{k}", interval=_iv(0, 0), cp=f"{p}{side}{k}"))
    return f"{p}ly0", f"{p}ly1"


def _blink(b: _Builder, p: str, ch: str, at: Fraction) -> tuple[str, str]:
    times = [at, at + _f("0.08"), at + _f("0.16"), at + _f("0.32")]
    values = [_f(0), _f(1), _f(1), _f(0)]
    for side in ("l", "r"):
        for k in range(4):
            b.cp(f"{p}{side}{k}", f"{ch}eyelid_{side}_close", times[k], values[k])
    b.add(Duration(id=f"{p}close", interval=_iv("0.04", "0.12"), from_cp=f"{p}l0",
                   to_cp=f"{p}l1"))
    b.add(Duration(id=f"{p}shut", interval=_iv(0, "0.12"), from_cp=f"{p}l1", to_cp=f"{p}l2"))
    b.add(RelativeDuration(id=f"{p}open", interval=_iv("1.5", 3), span=(f"{p}l2", f"{p}l3"),
                           relative_to=(f"{p}l0", f"{p}l1")))
    b.add(ValueRange(id=f"{p}full", interval=_iv("0.9", 1), cp=f"{p}l1"))
    # both lids together nearly shut: a general linear row (not a difference)
    b.add(Linear(id=f"{p}lids", interval=_iv("1.8", 2),
                 terms=((f"{p}l1.v", _f(1)), (f"{p}r1.v", _f(1)))))
    for k in range(4):
        b.add(Linear(id=f"{p}sync{k}", interval=_iv(0, 0),
                     terms=((f"{p}l{k}.t", _f(1)), (f"{p}r{k}.t", _f(-1)))))
        b.add(ValueChange(id=f"{p}same{k}", interval=_iv("-0.05", "0.05"), from_cp=f"{p}l{k}",
                          to_cp=f"{p}r{k}"))
    return f"{p}l0", f"{p}l1"


def _brow(b: _Builder, p: str, ch: str, at: Fraction) -> tuple[str, str]:
    peak = b.rng.choice((_f("0.6"), _f("0.7"), _f("0.8")))
    times = [at, at + _f("0.3"), at + _f("1.3"), at + _f("1.8")]
    values = [_f(0), peak, peak - _f("0.1"), _f(0)]
    for side in ("l", "r"):
        for k in range(4):
            b.cp(f"{p}{side}{k}", f"{ch}brow_{side}_raise", times[k], values[k])
    b.add(Speed(id=f"{p}up", interval=_iv(1, 4), from_cp=f"{p}l0", to_cp=f"{p}l1"))
    b.add(Duration(id=f"{p}hold", interval=_iv("0.6", "1.5"), from_cp=f"{p}l1", to_cp=f"{p}l2"))
    b.add(RelativeValue(id=f"{p}sym", interval=_iv("0.8", 1), cp=f"{p}r1", p=_f(0),
                        relative_to=f"{p}l1", q=_f(0)))
    b.add(ValueChange(id=f"{p}ease", interval=_iv("-0.2", 0), from_cp=f"{p}l1", to_cp=f"{p}l2"))
    for k in range(4):
        b.add(Duration(id=f"{p}sync{k}", interval=_iv(0, "0.04"), from_cp=f"{p}l{k}",
                       to_cp=f"{p}r{k}"))
    return f"{p}l0", f"{p}l1"


# (builder, offset within the cycle, CPs it adds)
_SCHEDULE = ((_smile, "s", _f("0.4"), 16), (_blink, "b", _f("1.5"), 8),
             (_brow, "r", _f("2.0"), 8), (_blink, "e", _f("3.2"), 8))


def _link(b: _Builder, cid: str, first: str, then: str) -> None:
    """A duration between two expressions that the current animation satisfies with slack."""
    d = b.t(then) - b.t(first)
    lo = d - _f("0.2") * b.rng.randint(1, 3)
    hi = None if b.rng.random() < 0.3 else d + _f("0.2") * b.rng.randint(1, 3)
    b.add(Duration(id=cid, interval=_iv(lo, hi), from_cp=first, to_cp=then))


def generate_scene(n_cps: int, *, seed: int = 0, freezes: bool = True) -> Model:
    """A consistent scene of about ``n_cps`` control points (deterministic per ``seed``).

    Characters of eight channels each carry cycles of smile, blink, brow raise and
    blink (40 CPs per cycle, five cycles per character); consecutive expressions
    and the characters' first smiles are linked by duration constraints (most of
    them), and when ``freezes`` is set some CPs and coordinates are frozen at their
    current values. Every constraint type appears once the scene has a smile and a
    blink; the types and infinite ends all appear from 16 CPs on (the smile alone).
    Parameters' neutral end points fill what the expressions leave of ``n_cps``.

    Parameters
    ----------
    n_cps
        About how many control points (positive).
    seed
        The random seed; the same seed gives the same scene.
    freezes
        Freeze some CPs and coordinates.

    Returns
    -------
    Model
        A model whose animation satisfies all its constraints.

    Raises
    ------
    ValueError
        ``n_cps`` is not positive.

    Examples
    --------
    >>> from fesinc.testing.scenes import generate_scene
    >>> scene = generate_scene(100, seed=1)
    >>> len(scene.control_points), evaluate(scene.system, scene.assignment())
    (100, [])
    """
    if n_cps < 1:
        raise ValueError(f"n_cps must be positive, got {n_cps}")
    rng = random.Random(seed)
    b = _Builder(rng)
    blocks = 0
    cycle = 0
    first_smiles: list[tuple[str, str]] = []  # (first CP, peak CP) of each character's smile
    previous: tuple[str, str] | None = None
    characters = 0
    while True:
        ch_index, local = divmod(cycle, CYCLES_PER_CHARACTER)
        ch = f"c{ch_index}_"
        offset = PERIOD * local
        for build, tag, at, size in _SCHEDULE:
            if blocks and len(b.cps) + size > n_cps:
                break
            prefix = f"{ch}{tag}{local}_"
            start = offset + at + b.jitter()
            first, peak = build(b, prefix, ch, start)
            characters = max(characters, ch_index + 1)
            if local == 0 and tag == "s":
                if first_smiles and rng.random() < 0.7:
                    _link(b, f"{ch}cue", first_smiles[-1][1], first)
                first_smiles.append((first, peak))
            elif previous is not None and rng.random() < 0.8:
                _link(b, f"{prefix}after", previous[1], first)
            previous = (first, peak)
            if freezes:
                roll = rng.random()
                if tag == "s" and roll < 0.25:
                    b.frozen.append(f"{first}.t")
                elif tag in ("b", "e") and roll < 0.15:
                    b.frozen.append(first)
                elif tag == "r" and roll < 0.15:
                    b.frozen.append(f"{peak}.v")
            blocks += 1
        else:
            cycle += 1
            if local == CYCLES_PER_CHARACTER - 1:
                previous = None
            continue
        break
    if freezes and not b.frozen:  # small scenes: still one freeze, on the first expression
        b.frozen.append(f"{next(iter(b.cps))}.t")
    duration = PERIOD * min(cycle + 1, CYCLES_PER_CHARACTER) + 1
    return _finish(b, n_cps, characters, duration, f"generated scene ({{cps}} CPs, seed {seed})")


def _outward(lo: Fraction, hi: Fraction) -> Interval:
    """``[lo, hi]`` widened to two decimals (short numbers, still containing both)."""
    return Interval(Fraction(math.floor(lo * 100), 100), Fraction(math.ceil(hi * 100), 100))


def _ratio_interval(r: Fraction) -> Interval:
    """An interval of short decimals around a positive ratio: ``[0.8 r, 1.25 r]`` widened."""
    return _outward(r * _f("0.8"), r * _f("1.25"))


def _tie(b: _Builder, prefix: str, before: tuple[str, str], now: tuple[str, str]) -> None:
    """Tie expression ``now`` to the earlier ``before`` (each ``(first CP, peak CP)``) the
    way the animation satisfies: its rise lasts a ratio of the earlier one's, its peak is
    a ratio of the earlier peak."""
    (f0, p0), (f1, p1) = before, now
    rise = (b.t(p1) - b.t(f1)) / (b.t(p0) - b.t(f0))
    b.add(RelativeDuration(id=f"{prefix}tempo", interval=_ratio_interval(rise), span=(f1, p1),
                           relative_to=(f0, p0)))
    b.add(RelativeValue(id=f"{prefix}level", interval=_ratio_interval(b.v(p1) / b.v(p0)),
                        cp=p1, p=_f(0), relative_to=p0, q=_f(0)))


def generate_chain_scene(n_cps: int, *, seed: int = 0, freezes: bool = False) -> Model:
    """A consistent long take of about ``n_cps`` CPs whose expressions form one chain.

    One character's cycles of smile, blink, brow raise and blink (as in
    :func:`generate_scene`, 40 CPs per 4-second cycle) follow each other over the whole
    take, however long: each expression starts a duration after the previous one's peak,
    its rise lasts a ratio of the previous expression's rise (``relative_duration``)
    and its peak is a ratio of the previous peak (``relative_value``). So the
    constraint graph is one component from the first CP to the last, and the relative
    timing runs through all of it: the case where domains cost the most (the issue 12
    benchmark). With ``freezes``, the first CP's time and every tenth
    expression's peak value are frozen. Parameters' neutral end points fill what the
    expressions leave of ``n_cps``.

    Parameters
    ----------
    n_cps
        About how many control points (positive).
    seed
        The random seed; the same seed gives the same scene.
    freezes
        Freeze a few coordinates (they cut the chain where they sit).

    Returns
    -------
    Model
        A model whose animation satisfies all its constraints.

    Raises
    ------
    ValueError
        ``n_cps`` is not positive.

    Examples
    --------
    >>> from fesinc.testing.scenes import generate_chain_scene
    >>> take = generate_chain_scene(100, seed=1)
    >>> len(take.control_points), evaluate(take.system, take.assignment())
    (100, [])
    """
    if n_cps < 1:
        raise ValueError(f"n_cps must be positive, got {n_cps}")
    b = _Builder(random.Random(seed))
    done: list[tuple[str, str]] = []  # (first CP, peak CP) of every expression so far
    cycle = 0
    while True:
        for build, tag, at, size in _SCHEDULE:
            if done and len(b.cps) + size > n_cps:
                break
            prefix = f"c0_{tag}{cycle}_"
            now = build(b, prefix, "c0_", PERIOD * cycle + at + b.jitter())
            if done:
                _link(b, f"{prefix}after", done[-1][1], now[0])
                _tie(b, prefix, done[-1], now)
            if freezes and len(done) % 10 == 0:
                b.frozen.append(f"{now[1]}.v")
            done.append(now)
        else:
            cycle += 1
            continue
        break
    if freezes:
        b.frozen.append(f"{next(iter(b.cps))}.t")
    return _finish(b, n_cps, 1, PERIOD * (cycle + 1) + 1,
                   f"long take ({{cps}} CPs in one chain, seed {seed})")


@cache
def _read(path: str) -> Recording:
    """A recording read once per path (recordings are immutable; parsing a take is slow)."""
    from fesinc.interop import read_recording

    return read_recording(path)


def _slice(recording: Recording, seconds: Fraction) -> Recording:
    """The first ``seconds`` of ``recording`` (every track's samples before that time)."""
    end = seconds * recording.fps
    tracks = []
    for tr in recording.tracks:
        runs = tuple(r for r in (tuple(x for x in run if x[0] < end) for run in tr.runs) if r)
        if runs:
            tracks.append(replace(tr, runs=runs))
    frames = min(recording.frames, math.ceil(end))
    return replace(recording, tracks=tuple(tracks), frames=frames)


def recording_scene(path: str | os.PathLike[str], seconds: NumberLike | None = None, *,
                    tolerance: str = "0.5%", on_samples: bool = True,
                    seed: int = 0) -> Model:
    """An imported recording with constraints added between its CPs (consistent).

    The take at ``path`` (a Live Link Face CSV or a FAP file, :mod:`fesinc.interop`),
    cut to its first ``seconds``, is fitted within ``tolerance`` (on the recorded
    samples by default: the faster fit), then constraints are drawn around what the
    animation does, as an animator constrains an imported take: durations, speeds and
    value changes between consecutive CPs of a channel, a few value and time ranges,
    ratios of consecutive spans, left/right channel pairs kept together in time and in
    proportion, and some general linear rows across channels. The animation satisfies
    every one, so the model is consistent; the same arguments give the same model.

    Parameters
    ----------
    path
        The recording.
    seconds
        How much of it to import from its start (``None``: all of it).
    tolerance
        The fit's tolerance (``"0.5%"`` of each range, or an absolute amount).
    on_samples
        Keep every CP on a recorded sample (faster than the default free fit).
    seed
        The random seed of the constraints drawn.

    Returns
    -------
    Model
        The imported animation with the constraints (``name`` says how many CPs).

    Examples
    --------
    >>> from fesinc.testing.scenes import recording_scene
    >>> take = recording_scene("tests/data/livelinkface/alex_rom_4.csv", 1)
    >>> take.constraints != () and evaluate(take.system, take.assignment()) == []
    True
    """
    from fesinc.interop import Tolerance, to_model

    recording = _read(os.fspath(path))
    if seconds is not None:
        recording = _slice(recording, to_fraction(seconds, "seconds"))
    model, _ = to_model(recording, Tolerance.parse(tolerance), on_samples, workers=1)
    constraints = _recorded_constraints(model, random.Random(seed))
    out = replace(model, name=f"{model.name} ({len(model.control_points)} CPs, "
                  f"{len(constraints)} constraints added, seed {seed})",
                  constraints=tuple(constraints))
    _check(out, "recording scene")
    return out


def _nearest(cps: tuple[ControlPoint, ...], t: Fraction) -> ControlPoint:
    return min(cps, key=lambda c: abs(c.t - t))


def _recorded_constraints(model: Model, rng: random.Random) -> list[Constraint]:
    """Constraints around an imported animation's own values (see :func:`recording_scene`)."""
    out: list[Constraint] = []
    frame = 1 / model.fps
    tenth = _f("0.1")

    def cid() -> str:
        return f"rec{len(out)}"

    by = {p: cps for p, cps in model.cps_by_parameter.items() if cps}
    names = list(by)
    for name, cps in by.items():
        for k, c in enumerate(cps):
            roll = rng.random()
            if k + 1 < len(cps):
                d = cps[k + 1]
                dt, dv = d.t - c.t, d.v - c.v
                if roll < 0.25:
                    hi = None if rng.random() < 0.3 else dt + frame * rng.randint(1, 6)
                    out.append(Duration(id=cid(), interval=Interval(
                        max(frame, dt - frame * rng.randint(1, 6)), hi), from_cp=c.id,
                        to_cp=d.id))
                elif roll < 0.4:
                    iv = _outward(dv / dt - abs(dv / dt) / 2 - tenth,
                                  dv / dt + abs(dv / dt) / 2 + tenth)
                    if rng.random() < 0.3:
                        iv = Interval(iv.lo, None) if rng.random() < 0.5 else Interval(None, iv.hi)
                    out.append(Speed(id=cid(), interval=iv, from_cp=c.id, to_cp=d.id))
                elif roll < 0.5:
                    out.append(ValueChange(id=cid(), interval=_outward(dv - tenth / 2,
                                                                      dv + tenth / 2),
                                           from_cp=c.id, to_cp=d.id))
                elif roll < 0.55 and k > 0:
                    ratio = dt / (c.t - cps[k - 1].t)
                    out.append(RelativeDuration(id=cid(), interval=_ratio_interval(ratio),
                                                span=(c.id, d.id),
                                                relative_to=(cps[k - 1].id, c.id)))
            roll = rng.random()
            if roll < 0.04:
                out.append(ValueRange(id=cid(), interval=_outward(c.v - tenth, c.v + tenth),
                                      cp=c.id))
            elif roll < 0.06:
                out.append(TimeRange(id=cid(), interval=_outward(c.t - tenth, c.t + tenth),
                                     cp=c.id))
            elif roll < 0.08 and len(names) > 1:
                other = _nearest(by[rng.choice([n for n in names if n != name])], c.t)
                total = c.v + other.v
                out.append(Linear(id=cid(), interval=_outward(total - tenth, total + tenth),
                                  terms=((f"{c.id}.v", _f(1)), (f"{other.id}.v", _f(1)))))
        if name.endswith("Left") and f"{name[:-4]}Right" in by:
            right = by[f"{name[:-4]}Right"]
            for c in cps:
                if rng.random() >= 0.2:
                    continue
                r = _nearest(right, c.t)
                out.append(Duration(id=cid(), interval=_outward(r.t - c.t - tenth,
                                                               r.t - c.t + tenth),
                                    from_cp=c.id, to_cp=r.id))
                if abs(r.v) > _f("0.05") and c.v != 0 and rng.random() < 0.5:
                    sign = 1 if r.v > 0 else -1
                    ratio = c.v / r.v
                    iv = _ratio_interval(ratio) if ratio > 0 else _outward(ratio * _f("1.25"),
                                                                          ratio * _f("0.8"))
                    out.append(RelativeValue(id=cid(), interval=iv, cp=c.id, p=_f(0),
                                             relative_to=r.id, q=_f(0), sign=sign))
    return out


def _finish(b: _Builder, n_cps: int, characters: int, duration: Fraction, name: str) -> Model:
    """The model of ``b``'s expressions on ``characters`` characters' channels: every
    parameter that carries an expression gets neutral end points at 0 and ``duration``
    while ``n_cps`` allows; checked to satisfy every row. ``{cps}`` in ``name`` becomes
    the number of CPs."""
    params = []
    for c in range(characters):
        for pname in CHANNELS:
            lo = _f(0) if "eyelid" in pname else _f(-1)
            params.append(Parameter(name=f"c{c}_{pname}", lo=lo, hi=_f(1), neutral=_f(0)))
    times_of: dict[str, list[Fraction]] = {}  # the expressions' CP times per parameter
    for pn, t, _ in b.cps.values():
        times_of.setdefault(pn, []).append(t)
    for par in params:
        times = times_of.get(par.name)
        if times is None:
            continue
        for cid, t, ok in ((f"{par.name}_in", _f(0), min(times) > 0),
                           (f"{par.name}_out", duration, max(times) < duration)):
            if ok and len(b.cps) < n_cps:
                b.cp(cid, par.name, t, par.neutral)
    model = Model(
        name=name.format(cps=len(b.cps)), duration=duration,
        fps=_f(25), min_gap=_f("0.04"), parameters=tuple(p for p in params if p.name in times_of),
        control_points=tuple(ControlPoint(id=cid, parameter=par, t=t, v=v)
                             for cid, (par, t, v) in b.cps.items()),
        constraints=tuple(b.constraints), frozen=tuple(b.frozen))
    _check(model, "generated scene")
    return model


def _check(model: Model, what: str) -> None:
    """Raise when the animation of ``model`` breaks a row: a bug in the generator."""
    bad = evaluate(model.system, model.assignment())
    if bad:  # a bug in this generator, never a property of the input
        raise AssertionError(f"{what} violates {[(v.origin, v.amount) for v in bad]}")
