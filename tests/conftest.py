"""Shared pytest fixtures and helpers: the shared data, the optional test extras, and the
walled rooms many tests localize in.

Third-party data lives outside the repository, in ``../shared/data`` beside the clone (or where
``SIEVEMCL_SHARED_DATA`` points). A test that needs a shared file, or a test extra that is not
installed (``rosbags``, ``matplotlib``, ``distributed``), is skipped with the reason on a
developer's machine, but fails in CI: when the environment has ``CI=true`` (as GitHub Actions,
GitLab CI and most CI services set it), a run that silently skipped whole suites must not pass.
Use :func:`require_module` instead of ``pytest.importorskip``, and the :func:`shared_data` /
:func:`shared_file` fixtures for data.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, NoReturn

import pytest

if TYPE_CHECKING:
    import sievemcl

SHARED_DATA = Path(
    os.environ.get("SIEVEMCL_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)


def in_ci() -> bool:
    """Whether the environment says this run is CI: ``CI`` is ``true`` (or ``1``, ``yes``)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def missing(reason: str) -> NoReturn:
    """Skips the current test (or module, at import time) with ``reason``; fails it in CI."""
    if in_ci():
        pytest.fail(f"{reason} (CI=true: a missing test requirement fails)", pytrace=False)
    pytest.skip(reason, allow_module_level=True)


def require_module(name: str, extra: str | None = None) -> ModuleType:
    """The module ``name``, imported; :func:`missing` when it cannot be imported.

    ``extra``: the sievemcl extra that installs it, for the message. Replaces
    ``pytest.importorskip``, which skips in CI too.
    """
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        hint = f" (pip install 'sievemcl[{extra}]')" if extra else ""
        missing(f"{name} is not installed{hint}: {exc}")


def find_shared(rel: str = "", root: Path | None = None) -> Path:
    """The shared data folder (``rel`` empty) or the file ``rel`` in it; :func:`missing` when it
    is not there. ``root``: the shared data folder (default :data:`SHARED_DATA`)."""
    base = SHARED_DATA if root is None else root
    if not base.is_dir():
        missing(f"shared test data not found at {base} (set SIEVEMCL_SHARED_DATA)")
    if not rel:
        return base
    p = base / rel
    if not p.is_file():
        missing(f"shared data file {rel} not found in {base}")
    return p


@pytest.fixture
def shared_data() -> Path:
    """The shared data folder; skips the test when it is missing (fails it in CI)."""
    return find_shared()


@pytest.fixture
def shared_file() -> Callable[[str], Path]:
    """``get(rel)``: the file ``rel`` of the shared data folder; skips the test when it is
    missing (fails it in CI)."""
    return find_shared


def walled_grid(
    shape: tuple[int, int],
    resolution: float,
    *boxes: tuple[slice, slice],
    origin: tuple[float, float, float] | None = None,
) -> sievemcl.OccupancyGrid:
    """A room of ``shape`` (rows, cols) free cells of ``resolution`` [m] with walls one cell thick
    on its border, and each of ``boxes`` (``np.s_[rows, cols]`` of the data array) occupied;
    ``origin`` is :class:`sievemcl.OccupancyGrid`'s (default: its own)."""
    import numpy as np

    import sievemcl  # on use: the other helpers here work without the built extension

    data = np.zeros(shape, dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    for box in boxes:
        data[box] = 100
    return sievemcl.OccupancyGrid(data, resolution, origin)
