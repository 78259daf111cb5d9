"""The real Live Link Face take (tests/data/livelinkface, MIT): 60-fps timecodes, a row every
second frame; its import through the free-vertex fit; timecodes that step by 2."""

from __future__ import annotations

import itertools
from collections import Counter
from fractions import Fraction
from pathlib import Path

import pytest

from fesinc.interop import import_recording, read_recording
from fesinc.interop.arkit import BLENDSHAPES, ROTATIONS, parse_arkit
from fesinc.interop.recording import to_model
from fesinc.model.curve import sample_parameter
from fesinc.model.linear import evaluate

TAKE = Path(__file__).resolve().parent / "data" / "livelinkface" / "alex_rom_4.csv"


@pytest.fixture(scope="module")
def head(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The take's first 301 lines (header + 10 s of rows) as a file of its own."""
    lines = TAKE.read_text(encoding="utf-8").splitlines(keepends=True)
    path = tmp_path_factory.mktemp("llf") / "head.csv"
    path.write_text("".join(lines[:301]), encoding="utf-8")
    return path


def test_the_real_take_reads_whole() -> None:
    rec = read_recording(TAKE)
    assert rec.fps == 60 and any("inferred" in n for n in rec.notes)
    assert [t.name for t in rec.tracks] == [*BLENDSHAPES, *ROTATIONS]
    frames = [f for f, _ in rec.tracks[0].samples]
    assert len(frames) == 3809 and frames[0] == 0 and rec.frames == frames[-1] + 1 == 7620
    steps = Counter(b - a for a, b in itertools.pairwise(frames))
    assert steps[2] == 3805 and set(steps) == {1, 2, 4}  # two dropped rows, one late one
    first = next(t for t in rec.tracks if t.name == "eyeBlinkLeft").samples[0]
    assert first == (0, Fraction("0.1824302822"))  # the exact decimal


@pytest.mark.parametrize("on_samples", [False, True], ids=["free", "on-samples"])
def test_ten_seconds_of_the_take_fit_within_tolerance(head: Path, on_samples: bool) -> None:
    model, report = import_recording(head, "0.5%", on_samples=on_samples)
    assert not evaluate(model.system, model.assignment())
    rec = read_recording(head)
    assert model.fps == 60 and report.samples == 61 * 300
    for tr in rec.tracks:
        frames = [f for f, _ in tr.samples]
        curve = sample_parameter(model, tr.name, [Fraction(f, 60) for f in frames])
        p = model.parameter[tr.name]
        allowed = (p.hi - p.lo) / 200
        assert max(abs(c - v) for c, (_, v) in zip(curve, tr.samples, strict=True)) <= allowed
    if not on_samples:
        _, ons = import_recording(head, "0.5%", on_samples=True)
        assert report.cps < ons.cps
        for name in ("jawOpen", "headYaw"):
            by = {p.name: p for p in report.parameters}
            assert by[name].cps <= {p.name: p for p in ons.parameters}[name].cps



def test_the_compiled_fit_of_a_whole_take_runs_in_this_process(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """232 000 samples fit faster here than a pool of processes starts and loads the
    compiled search, so none is started (the Python search still uses one)."""
    pytest.importorskip("numba")
    import concurrent.futures

    from fesinc.interop import recording

    rec = read_recording(TAKE)
    assert sum(len(t.samples) for t in rec.tracks) > recording.PARALLEL_SAMPLES

    def no_pool(*args: object, **kwargs: object) -> None:
        raise AssertionError("a process pool was started")

    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", no_pool)
    _, report = to_model(rec, "0.5%")
    assert report.cps < report.samples
    with pytest.raises(AssertionError, match="pool"):
        to_model(rec, "0.5%", on_samples=True)

def _rows(frames: list[int], rate: int) -> str:
    lines = ["Timecode,BlendShapeCount,JawOpen"]
    for k, f in enumerate(frames):
        s, ff = divmod(f, rate)
        lines.append(f"00:00:{s:02d}:{ff:02d}.000,1,{k % 5 / 4}")
    return "\n".join(lines) + "\n"


def test_timecodes_stepping_by_two_keep_the_rate_and_the_spacing() -> None:
    frames = list(range(40, 140, 2))  # 60-fps timecodes, a row every second frame
    rec = parse_arkit(_rows(frames, 60))
    assert rec.fps == 60
    assert [f for f, _ in rec.tracks[0].samples] == [f - 40 for f in frames]
    model, report = to_model(rec, "0")
    assert report.max_error == 0 and model.duration == Fraction(frames[-1] - 40, 60)
    # every CP on the 60-fps grid; min_gap 1/60 holds
    assert all((c.t * 60).denominator == 1 for c in model.control_points)
    # at 30 fps given explicitly, frame 58 of a second cannot be: one clear error
    from fesinc.errors import FormatError

    with pytest.raises(FormatError, match="not below the frame rate 30"):
        parse_arkit(_rows(frames, 60), fps=30)


@pytest.mark.parametrize(("rate", "step"), [(60, 12), (60, 2), (50, 2), (30, 3), (24, 1),
                                            (120, 4), (25, 5)])
def test_the_rate_is_the_one_that_keeps_the_step_across_seconds(rate: int, step: int) -> None:
    frames = list(range(step, 4 * rate, step))  # rows every STEP frames, over 4 seconds
    rec = parse_arkit(_rows(frames, rate))
    assert rec.fps == rate, (rate, step)
    spacing = {b - a for a, b in itertools.pairwise(f for f, _ in rec.tracks[0].samples)}
    assert spacing == {step}
