"""The exception hierarchy of sievemcl.

Every error raised on bad input is a :class:`SievemclError`; the specific classes are also
:class:`ValueError`, so ``except ValueError`` keeps working for callers that do not know ours.
"""

from __future__ import annotations


class SievemclError(Exception):
    """Base class of every sievemcl error."""


class MapError(SievemclError, ValueError):
    """A map file or occupancy grid is invalid (the message names the file and the field)."""


class ConfigError(SievemclError, ValueError):
    """A configuration value is invalid (the message names the key)."""


class ScanError(SievemclError, ValueError):
    """A laser scan is invalid (the message names the field)."""


class LogError(SievemclError, ValueError):
    """A log or bag file is invalid or truncated (the message names the file and the record)."""


class WorldError(SievemclError, ValueError):
    """A simulator world description is invalid (the message names the object and the field)."""


__all__ = ["SievemclError", "MapError", "ConfigError", "ScanError", "LogError", "WorldError"]
