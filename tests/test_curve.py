"""The one piecewise-linear interpolation of the package, and its frame grid."""

from __future__ import annotations

from fractions import Fraction as F

import pytest

from fesinc.errors import ModelError
from fesinc.io import load
from fesinc.model.curve import MAX_FRAMES, frame_times, sample_parameter, value_at

from .conftest import EXAMPLES


def test_values_between_and_beyond_the_control_points() -> None:
    model = load(EXAMPLES / "smile.json")
    cps = model.cps_by_parameter["mouth_l_y"]  # (0.5, 0) (0.9, 0.6) (1.9, 0.5) (2.5, 0)
    assert value_at(cps, F(7, 10)) == F(3, 10)
    assert value_at(cps, F(14, 10)) == F(11, 20)
    assert value_at(cps, F(0)) == 0 and value_at(cps, F(4)) == 0  # ends are held
    assert value_at((), F(1), default=F(1, 3)) == F(1, 3)
    assert sample_parameter(model, "mouth_l_y", [F(9, 10), F(22, 10)]) == [F(3, 5), F(1, 4)]


def test_frame_grid_and_its_limit() -> None:
    model = load(EXAMPLES / "smile.json")
    times = frame_times(model)
    assert len(times) == 101 and times[1] == F(1, 25) and times[-1] == 4
    with pytest.raises(ModelError, match=r"more than the 10,000,000 frames"):
        frame_times(model, fps=F(MAX_FRAMES))
