"""ARKit blendshape CSV as written by Epic's Live Link Face app: read into a recording.

Layout: a header ``Timecode,BlendShapeCount,EyeBlinkLeft,...`` then one row per
frame, ``Timecode`` as ``HH:MM:SS:FF.fff`` (``FF`` the frame within the second at
the app's frame rate, ``.fff`` a sub-frame phase), ``BlendShapeCount`` an integer,
then one number per column.

- Blendshape columns are matched to the 52 ARKit names case-insensitively
  (``EyeBlinkLeft`` = ``eyeBlinkLeft``) and become parameters named in ARKit's own
  camelCase spelling, range ``[0, 1]`` (widened to any recorded value outside it).
- The nine rotation columns (``HeadYaw``, ``HeadPitch``, ``HeadRoll``,
  ``LeftEyeYaw``, ... ``RightEyeRoll``) become ``headYaw`` ... ``rightEyeRoll`` with
  values as written (radians in the app's current versions), default range ``[-1, 1]``
  widened to the recorded values.
- Any other column is not imported and is named in the report's notes.
- Times: the timecode is read as a frame count, ``((HH*60 + MM)*60 + SS)*fps + FF``
  (the sub-frame phase is dropped: one row is one frame), relative to the first row.
  ``fps`` is given by the caller (``fesinc import --fps``) or inferred: of the usual
  rates (24, 25, 30, 48, 50, 60, 120) above every ``FF`` seen, the one under which the
  rows' frame steps are most regular (the smallest of equals), 60 (the app's default)
  when the take is too short to show a second's wrap.
"""

from __future__ import annotations

import csv
import io
import os
import re
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from fesinc.errors import FormatError
from fesinc.interop.recording import Recording, Sample, ScaledRun, Track
from fesinc.model.numbers import MAX_MAGNITUDE

#: The 52 ARKit blendshapes (ARFaceAnchor.BlendShapeLocation), in Live Link Face's order.
BLENDSHAPES: tuple[str, ...] = (
    "eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft",
    "eyeSquintLeft", "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight",
    "eyeLookOutRight", "eyeLookUpRight", "eyeSquintRight", "eyeWideRight", "jawForward",
    "jawRight", "jawLeft", "jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthRight",
    "mouthLeft", "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight",
    "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft", "mouthStretchRight",
    "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper", "mouthPressLeft",
    "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft",
    "mouthUpperUpRight", "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft",
    "browOuterUpRight", "cheekPuff", "cheekSquintLeft", "cheekSquintRight", "noseSneerLeft",
    "noseSneerRight", "tongueOut",
)
#: Head and eye rotations Live Link Face appends after the blendshapes.
ROTATIONS: tuple[str, ...] = (
    "headYaw", "headPitch", "headRoll", "leftEyeYaw", "leftEyePitch", "leftEyeRoll",
    "rightEyeYaw", "rightEyePitch", "rightEyeRoll",
)
USUAL_RATES = (24, 25, 30, 48, 50, 60, 120)
DEFAULT_FPS = 60

_CANONICAL = {n.lower(): n for n in (*BLENDSHAPES, *ROTATIONS)}
_TIMECODE = re.compile(r"^(\d+):(\d\d):(\d\d)[:;](\d+)(?:\.(\d+))?$")


def _fail(source: str, line: int, message: str) -> FormatError:
    return FormatError(message, file=source, path=f"line {line}")


def read_arkit(path: str | os.PathLike[str], fps: int | None = None) -> Recording:
    """Read a Live Link Face CSV file (see the module docstring)."""
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", file=str(path)) from None
    except UnicodeDecodeError as exc:
        raise FormatError(f"not UTF-8 text ({exc.reason})", file=str(path)) from None
    return parse_arkit(text, str(path), Path(path).stem, fps)


def _timecode(text: str, source: str, line: int) -> tuple[int, int, int, int]:
    m = _TIMECODE.match(text.strip())
    if not m:
        raise _fail(source, line, f"timecode {text!r} is not HH:MM:SS:FF.fff")
    h, mi, s, ff = (int(m.group(k)) for k in range(1, 5))
    if mi >= 60 or s >= 60:
        raise _fail(source, line, f"timecode {text!r} has minutes or seconds >= 60")
    return h, mi, s, ff


_DECIMAL = re.compile(r"(-?)(\d+)(?:\.(\d+))?")
_TENS = [10**k for k in range(40)]


def _number(cell: str, source: str, line: int, column: str) -> Fraction:
    """A cell's exact value; plain decimals (what the app writes) on a fast path."""
    m = _DECIMAL.fullmatch(cell)
    if m is not None and len(m.group(3) or "") < len(_TENS):
        sign, whole, frac = m.groups()
        digits = frac or ""
        x = Fraction(int(sign + whole + digits), _TENS[len(digits)])
    else:
        try:
            x = Fraction(cell)
        except (ValueError, ZeroDivisionError):
            raise _fail(source, line, f"column {column} value {cell!r} is not a "
                                      "number") from None
    if abs(x.numerator) > MAX_MAGNITUDE * x.denominator:  # ranges widen to the recording
        raise _fail(source, line, f"column {column} value {cell} is too large "
                                  "(numbers must lie within ±1e15)")
    return x


def _cell(cell: str, seen: dict[str, Fraction], source: str, line: int,
          column: str) -> Fraction:
    x = seen.get(cell)
    if x is None:
        x = seen[cell] = _number(cell.strip(), source, line, column)
    return x


_PLAIN = re.compile(r"-?\d+(?:\.\d+)?(?:,-?\d+(?:\.\d+)?)*")


def _decimals(cells: Sequence[str]) -> tuple[Any, int] | None:
    """A column of plain decimals (what the app writes) as exact int64 numerators over
    one power of ten, parsed by numpy; ``None`` for anything else (or too many digits,
    or beyond ±1e15), which the cell-by-cell reader handles."""
    if not _PLAIN.fullmatch(",".join(cells)):
        return None
    text = np.asarray(cells)
    dot = np.strings.find(text, ".")
    length = np.strings.str_len(text)
    places = np.where(dot >= 0, length - dot - 1, 0)
    most = int(places.max())
    if int(np.where(dot >= 0, dot, length).max()) + most > 18:  # int64 holds 18 digits
        return None
    nums = np.strings.replace(text, ".", "").astype(np.int64) \
        * np.power(10, most - places, dtype=np.int64)
    den = 10**most
    if int(np.abs(nums).max()) > MAX_MAGNITUDE * den:
        return None
    return nums, den


def parse_arkit(text: str, source: str = "<string>", name: str = "",
                fps: int | None = None) -> Recording:
    """Parse Live Link Face CSV text; every error names ``source`` and the line."""
    if fps is not None and (not isinstance(fps, int) or fps <= 0):
        raise FormatError(f"fps must be a positive integer (a timecode rate), got {fps!r}",
                          file=source, path="fps")
    rows = list(csv.reader(io.StringIO(text)))
    numbered = [(k, r) for k, r in enumerate(rows, start=1) if any(c.strip() for c in r)]
    if not numbered:
        raise FormatError("empty file: expected a header 'Timecode,BlendShapeCount,...'",
                          file=source)
    hline, header = numbered[0]
    cols = [c.strip() for c in header]
    lower = [c.lower() for c in cols]
    for required in ("Timecode", "BlendShapeCount"):
        if required.lower() not in lower:
            raise _fail(source, hline, f"missing column '{required}' in the header (is this "
                                       "a Live Link Face CSV?)")
    seen: dict[str, int] = {}
    for k, c in enumerate(lower):
        if c in seen:
            raise _fail(source, hline, f"column '{cols[k]}' appears twice")
        seen[c] = k
    i_tc, i_count = seen["timecode"], seen["blendshapecount"]
    channels = [(k, _CANONICAL[c]) for k, c in enumerate(lower) if c in _CANONICAL]
    unknown = [cols[k] for k, c in enumerate(lower)
               if c not in _CANONICAL and k not in (i_tc, i_count)]
    if not channels:
        raise _fail(source, hline, "no ARKit blendshape column in the header")
    stamps: list[tuple[int, tuple[int, int, int, int]]] = []
    for line, row in numbered[1:]:
        if len(row) != len(cols):
            raise _fail(source, line, f"the row has {len(row)} fields but the header has "
                                      f"{len(cols)} columns (missing or extra column)")
        stamps.append((line, _timecode(row[i_tc], source, line)))
        try:
            int(row[i_count])
        except ValueError:
            raise _fail(source, line, f"BlendShapeCount {row[i_count]!r} is not an "
                                      "integer") from None
    if not stamps:
        raise _fail(source, hline, "no data rows after the header")
    rate = fps if fps is not None else _infer_fps(stamps)
    frames: list[int] = []
    for line, (h, mi, s, ff) in stamps:
        if ff >= rate:
            raise _fail(source, line, f"timecode frame {ff} is not below the frame rate "
                                      f"{rate} (give the take's rate with --fps)")
        f = ((h * 60 + mi) * 60 + s) * rate + ff
        if frames and f <= frames[-1]:
            raise _fail(source, line, f"timecode does not advance (frame {f} after "
                                      f"{frames[-1]} at {rate} fps)")
        frames.append(f)
    first = frames[0]
    at = np.asarray(frames, dtype=np.int64) - first
    tracks: list[Track] = []
    seen_values: dict[str, Fraction] = {}  # takes repeat values (0.0000000000): parse once
    columns = list(zip(*(row for _, row in numbered[1:]), strict=True))
    for k, pname in channels:
        cells = columns[k]
        scaled = _decimals(cells)
        run: Sequence[Sample]
        if scaled is not None:
            run = ScaledRun(at, *scaled)
        else:  # not all plain decimals: cell by cell (also for the error's line)
            run = tuple((f - first, _cell(cell, seen_values, source, line, cols[k]))
                        for f, cell, (line, _) in zip(frames, cells, numbered[1:],
                                                      strict=True))
        lo, hi = _range(pname)
        tracks.append(Track(name=pname, lo=lo, hi=hi, runs=(run,)))
    notes = []
    if fps is None:
        notes.append(f"fps {rate} inferred from the timecodes (override with --fps)")
    if unknown:
        notes.append("columns not imported (not ARKit blendshapes or rotations): "
                     + ", ".join(unknown))
    return Recording(name=name, source=source, fps=Fraction(rate),
                     frames=frames[-1] - first + 1, tracks=tuple(tracks), notes=tuple(notes))


def _infer_fps(stamps: list[tuple[int, tuple[int, int, int, int]]]) -> int:
    """The timecodes' rate: of the usual rates above every ``FF``, the one whose frames
    step most regularly across the seconds' wraps (rows every 12th frame of a 60-fps
    timecode never show an ``FF`` above 48, which 50 fps would also allow, but only 60
    keeps the step at 12 where the second wraps); the smallest of equals."""
    codes = np.asarray([tc for _, tc in stamps], dtype=np.int64)
    seconds = (codes[:, 0] * 60 + codes[:, 1]) * 60 + codes[:, 2]
    top = int(codes[:, 3].max())
    candidates = [r for r in USUAL_RATES if r > top] or [top + 1]
    if len(np.unique(seconds)) < 2:  # no wrap seen: cannot tell
        return max(DEFAULT_FPS, candidates[0])

    def regular(rate: int) -> int:
        steps = np.diff(seconds * rate + codes[:, 3])
        return int(np.unique(steps, return_counts=True)[1].max()) if len(steps) else 0

    return max(candidates, key=lambda r: (regular(r), -r))


def _range(pname: str) -> tuple[Fraction, Fraction]:
    """Blendshape weights lie in 0..1; head and eye rotations in -1..1."""
    return (Fraction(-1), Fraction(1)) if pname in ROTATIONS else (Fraction(0), Fraction(1))
