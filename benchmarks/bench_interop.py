"""Interop timings: importing (read + optimal fit) the project's files, fitting long takes,
exporting glTF.

Run with ``python -m pytest benchmarks/bench_interop.py --benchmark-only``.
"""

from __future__ import annotations

import math
import random
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

from fesinc.interop import import_recording
from fesinc.interop.fit import fit_polyline
from fesinc.interop.gltf import gltf_bytes

DATA = Path(__file__).resolve().parent.parent / "tests" / "data"


@pytest.mark.benchmark(group="import")
@pytest.mark.parametrize("tolerance", ["0", "0.25%", "1%"])
def test_import_fap(benchmark: Any, tolerance: str) -> None:
    model, report = benchmark(import_recording, DATA / "fap-xface" / "anger.fap", tolerance)
    assert report.cps == len(model.control_points)


@pytest.mark.benchmark(group="import")
def test_import_live_link_face(benchmark: Any) -> None:
    model, _ = benchmark(import_recording, DATA / "arkit" / "smile-blink.csv", "0.01")
    assert len(model.parameters) == 61


def _take(kind: str, n: int) -> list[Fraction]:
    rng = random.Random(n)
    if kind == "hold":  # jitter inside the tolerance: every cone stays open (the worst case)
        return [Fraction(f"{0.01 + 0.004 * rng.random():.8f}") for _ in range(n)]
    return [Fraction(f"{0.5 + 0.4 * math.sin(k / 90) + 0.003 * rng.random():.8f}")
            for k in range(n)]


@pytest.mark.benchmark(group="fit a long channel")
@pytest.mark.parametrize("kind", ["hold", "motion"])
@pytest.mark.parametrize("n", [1000, 6000])
def test_fit_long_take(benchmark: Any, kind: str, n: int) -> None:
    ys = _take(kind, n)
    fit = benchmark(fit_polyline, list(range(n)), ys, Fraction(1, 100))
    assert fit.max_error <= Fraction(1, 100)


@pytest.mark.benchmark(group="export")
def test_export_gltf(benchmark: Any) -> None:
    model, _ = import_recording(DATA / "fap-xface" / "anger.fap", "0.25%")
    data, report = benchmark(gltf_bytes, model)
    assert report.keyframes > 0 and data[:4] == b"glTF"
