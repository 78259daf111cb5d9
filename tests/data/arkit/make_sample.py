"""Regenerate ``smile-blink.csv``: a 3-second synthetic Live Link Face take (60 fps).

Authored for the fesinc tests (not a recording): a smile that rises and holds, two
blinks, a little jaw motion, a brow raise, a slow head turn, and a faint
deterministic jitter on every other channel, written with 8 decimals like the app.
Run ``python tests/data/arkit/make_sample.py`` from the repository root.
"""

from __future__ import annotations

import math
import random
from pathlib import Path

from fesinc.interop.arkit import BLENDSHAPES, ROTATIONS

FPS = 60
FRAMES = 180
START = (14, 3, 52, 28)  # HH, MM, SS, FF: the take starts mid-second


def ease(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return 0.5 - 0.5 * math.cos(math.pi * x)


def blink(t: float, at: float) -> float:
    d = abs(t - at)
    return max(0.0, 1.0 - d / 0.1)


def channel(name: str, t: float, rng: random.Random) -> float:
    if name.startswith("mouthSmile"):
        return 0.8 * ease((t - 0.4) / 0.5) - 0.5 * ease((t - 2.3) / 0.5)
    if name.startswith("eyeBlink"):
        return 0.05 + 0.9 * (blink(t, 0.9) + blink(t, 2.1))
    if name == "jawOpen":
        return 0.15 + 0.1 * math.sin(2 * math.pi * 1.5 * t) if 1.2 < t < 2.0 else 0.05
    if name == "browInnerUp":
        return 0.6 * ease((t - 0.2) / 0.4) * (1 - ease((t - 1.6) / 0.6))
    if name == "headYaw":
        return 0.25 * math.sin(2 * math.pi * t / 6)
    if name == "headPitch":
        return -0.05 + 0.03 * math.sin(2 * math.pi * t / 3)
    if name in ROTATIONS:
        return 0.02 * math.sin(2 * math.pi * t / 4 + len(name))
    return 0.01 + 0.004 * rng.random()


def main() -> None:
    rng = random.Random(7)
    pascal = [n[0].upper() + n[1:] for n in (*BLENDSHAPES, *ROTATIONS)]
    lines = [",".join(["Timecode", "BlendShapeCount", *pascal])]
    h, m, s, ff = START
    for k in range(FRAMES):
        t = k / FPS
        sub = rng.randint(0, 999)
        values = [f"{channel(n, t, rng):.8f}" for n in (*BLENDSHAPES, *ROTATIONS)]
        lines.append(",".join([f"{h:02d}:{m:02d}:{s:02d}:{ff:02d}.{sub:03d}", "61", *values]))
        ff += 1
        if ff == FPS:
            ff, s = 0, s + 1
    Path(__file__).with_name("smile-blink.csv").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
