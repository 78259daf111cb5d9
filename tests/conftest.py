"""Shared test settings: one hypothesis profile so the whole suite stays within minutes."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# The default profile is derandomized so that CI's run time and answers are reproducible;
# FESINC_HYPOTHESIS=thorough explores ten times as many fresh random examples.
settings.register_profile(
    "default", max_examples=40, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile(
    "thorough", max_examples=400, deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile(os.environ.get("FESINC_HYPOTHESIS", "default"))

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


@pytest.fixture(autouse=True)
def _no_backend_env(monkeypatch: pytest.MonkeyPatch) -> None:
    """Tests choose backends explicitly; a developer's FESINC_BACKEND must not leak in."""
    monkeypatch.delenv("FESINC_BACKEND", raising=False)
