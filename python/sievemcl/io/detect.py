"""One entry point for recorded logs of any format: :func:`read_log`, and the sniffing rules.

:func:`sniff_format` tells the formats apart by the path and the first records:

- ``"bag"``: a ``.bag`` file (ROS 1) or a folder holding ``metadata.yaml`` (ROS 2); the bag
  reader judges the contents.
- ``"carmen"``: the first record word (of the first 200 lines, after blank and ``#`` lines) is
  a CARMEN message name (``FLASER``, ``RLASER``, ``ROBOTLASER1``, ``ODOM``, ``PARAM``, ``SYNC``,
  ``TRUEPOS``).
- ``"wean"``: it is ``O`` or ``L``, the records of the CMU Wean Hall logs.

A file that starts with gzip's magic bytes is read through gzip (whatever its name), as the
readers read it, and only as far as the sniffing needs.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from sievemcl.errors import ConfigError, LogError
from sievemcl.io.bag.read import read_bag
from sievemcl.io.carmen import read_carmen
from sievemcl.io.log import RecordedLog, TextLines
from sievemcl.io.wean import read_wean_log, read_wean_map

__all__ = ["FORMATS", "read_log", "read_map", "sniff_format"]

#: The values of :func:`read_log`'s ``format`` (``auto`` sniffs, :func:`sniff_format`).
FORMATS = ("auto", "carmen", "wean", "bag")

_READERS = {"carmen": read_carmen, "wean": read_wean_log, "bag": read_bag}
_CARMEN_WORDS = ("FLASER", "RLASER", "ROBOTLASER1", "ODOM", "PARAM", "SYNC", "TRUEPOS")
_SNIFF_LINES = 200


def sniff_format(path: str | os.PathLike[str]) -> str:
    """``"carmen"``, ``"wean"`` or ``"bag"``: the format of the log at ``path`` by the rules of
    the module docstring.

    Raises :class:`sievemcl.LogError` naming the file when it cannot be read or none fits.
    """
    src = os.fspath(path)
    p = Path(src)
    if (p.suffix == ".bag" and p.is_file()) or (p.is_dir() and (p / "metadata.yaml").is_file()):
        return "bag"
    # The readers' own streaming (gzip by its magic bytes, bounded lines, a byte-order mark
    # dropped); a FIFO or a device is refused, a truncated gzip stream a LogError.
    for _, line in zip(range(_SNIFF_LINES), TextLines(src), strict=False):
        word = line.split(maxsplit=1)[0] if line.strip() else ""
        if not word or word.startswith("#"):
            continue
        if word in _CARMEN_WORDS:
            return "carmen"
        if word in ("O", "L"):
            return "wean"
    raise LogError(
        f"{src}: not a CARMEN log (no FLASER/ROBOTLASER1/ODOM record) nor a Wean Hall log "
        f"(no O/L record) in its first {_SNIFF_LINES} lines; pass --format (format= in Python)"
    )


def read_log(
    path: str | os.PathLike[str], format: str = "auto", *, first: int | None = None, **kwargs: Any
) -> RecordedLog:
    """Reads a CARMEN log, a CMU Wean Hall log or a ROS 1 / ROS 2 bag into a
    :class:`~sievemcl.io.RecordedLog`.

    ``format``: one of :data:`FORMATS`; ``"auto"`` (the default) sniffs it
    (:func:`sniff_format`), ``"carmen"`` reads with :func:`~sievemcl.io.read_carmen`,
    ``"wean"`` with :func:`~sievemcl.io.read_wean_log`, ``"bag"`` with
    :func:`~sievemcl.io.read_bag`. ``kwargs`` go to that reader (a keyword it does not take is a
    ``TypeError``, as in a direct call). ``first``: only the first ``first`` scans, read (and
    decompressed) no further than they need; every reader takes it.

    Raises :class:`sievemcl.LogError` naming the file: an unknown ``format``, a file that cannot
    be read or whose format none of the rules recognises, and every error of the reader.
    """
    src = os.fspath(path)
    if format not in FORMATS:
        raise LogError(f"{src}: format {format!r}: expected one of {', '.join(FORMATS)}")
    fmt = sniff_format(src) if format == "auto" else format
    reader: Any = _READERS[fmt]
    log: RecordedLog = reader(src, first=first, **kwargs)
    return log


def read_map(path: str | os.PathLike[str]) -> Any:
    """The map at ``path``: a map_server ``.yaml`` (:meth:`sievemcl.OccupancyGrid.from_yaml`) or a
    BeeSoft ``.dat[.gz]`` map (:func:`read_wean_map`), told apart by the name; what
    ``sievemcl localize --map`` and ``sievemcl accuracy`` read. Another name raises
    :class:`sievemcl.ConfigError`."""
    from sievemcl.maps import OccupancyGrid

    name = os.fspath(path).lower()
    if name.endswith((".yaml", ".yml")):
        return OccupancyGrid.from_yaml(path)
    if name.endswith((".dat", ".dat.gz")):
        return read_wean_map(path)
    raise ConfigError(f"{os.fspath(path)}: expected a map_server .yaml or a BeeSoft .dat[.gz] map")
