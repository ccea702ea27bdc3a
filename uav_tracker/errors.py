"""One exception root for the project; the CLI turns these into one-line errors."""

from __future__ import annotations


class UavTrackerError(Exception):
    """Root of every error this project raises on purpose."""


class ConfigError(UavTrackerError, ValueError):
    """A configuration value is invalid (names the value and why)."""


class DataError(UavTrackerError):
    """Input data (scene, annotations, images, dataset, log) is missing or malformed.

    The message names the file and, where it applies, the line.
    """


class FrameError(UavTrackerError, ValueError):
    """A frame cannot be used (wrong dtype, shape, size 0, ...)."""


class ModelError(UavTrackerError):
    """A model file cannot be loaded, or the model produced an unusable output (NaN)."""


class LinkError(UavTrackerError, ConnectionError):
    """The MAVLink link cannot be opened, or was lost."""


class GimbalRefusedError(UavTrackerError):
    """The gimbal manager refused a command (COMMAND_ACK DENIED/FAILED/UNSUPPORTED)."""


class TrackRequestError(UavTrackerError, ValueError):
    """A request to track (from the ground station) has unusable parameters (names the value and why)."""


class SourceError(UavTrackerError, ConnectionError):
    """A frame source cannot be opened or has ended."""


class LogError(UavTrackerError):
    """A flight log cannot be written or read."""


class MissingDependencyError(UavTrackerError, ImportError):
    """An optional dependency is not installed; the message gives the pip extra."""
