"""LaserScan validation: bad metadata or ranges raise ScanError (a ValueError) naming the field."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sievemcl
from sievemcl import LaserScan, ScanError


def test_flags_valid_max_range_and_invalid() -> None:
    s = LaserScan(np.array([1.0, np.nan, np.inf, 8.0, 0.01, -np.inf, 7.99]), -1.0, 0.1, 0.05, 8.0)
    assert s.valid.tolist() == [True, False, False, False, False, False, True]
    assert s.max_range.tolist() == [False, False, True, True, False, False, False]
    assert len(s) == 7
    assert s.ranges.dtype == np.float32
    assert np.allclose(s.angles, -1.0 + 0.1 * np.arange(7))
    assert s.base_from_laser == (0.0, 0.0, 0.0)


def test_base_from_laser_is_kept() -> None:
    s = LaserScan([1.0, 2.0], 0.0, 0.5, 0.0, 5.0, base_from_laser=(0.2, -0.1, math.pi / 2))
    assert s.base_from_laser == pytest.approx((0.2, -0.1, math.pi / 2))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"angle_increment": 0.0}, "angle_increment"),
        ({"angle_increment": math.nan}, "angle_increment"),
        ({"angle_min": math.inf}, "angle_min"),
        ({"range_min": -1.0}, "range_min"),
        ({"range_max": 0.0}, "range_max"),
        ({"base_from_laser": (0.0, math.nan, 0.0)}, "base_from_laser"),
    ],
)
def test_bad_metadata(kwargs: dict[str, object], field: str) -> None:
    args: dict[str, object] = {
        "ranges": [1.0, 2.0],
        "angle_min": 0.0,
        "angle_increment": 0.1,
        "range_min": 0.0,
        "range_max": 5.0,
    }
    args.update(kwargs)
    with pytest.raises(ScanError, match=field):
        LaserScan(**args)  # type: ignore[arg-type]


def test_empty_scan() -> None:
    with pytest.raises(ScanError, match="ranges"):
        LaserScan(np.array([], dtype=np.float32), 0.0, 0.1, 0.0, 5.0)


@pytest.mark.parametrize("ranges", [np.array([1 + 2j]), np.zeros((2, 2))], ids=["complex", "2d"])
def test_wrong_dtype_or_shape(ranges: object) -> None:
    with pytest.raises(ScanError, match="ranges"):
        LaserScan(ranges, 0.0, 0.1, 0.0, 5.0)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "ranges",
    [None, "1 2", np.array(["a", "b"]), [object()], [1.0, None]],
    ids=["none", "text", "str", "object", "holding-none"],
)
def test_what_is_no_numbers_is_a_type_error(ranges: object) -> None:
    """No numbers at all is a wrong Python type, a TypeError naming the field, as for the
    filter's arguments (issue 28, 12: ``LaserScan(None, ...)`` read "got dtype kind 'O'")."""
    with pytest.raises(TypeError, match="ranges: expected real numbers") as e:
        LaserScan(ranges, 0.0, 0.1, 0.0, 5.0)  # type: ignore[arg-type]
    assert not isinstance(e.value, ScanError)
    assert len(LaserScan(np.array([1, 2], dtype=object), 0.0, 0.1, 0.0, 5.0)) == 2


def test_scan_error_is_value_error() -> None:
    with pytest.raises(ValueError):
        LaserScan([1.0], 0.0, 0.0, 0.0, 5.0)
    assert issubclass(sievemcl.ScanError, sievemcl.SievemclError)
