"""The autopilot flavours the SITL simulates: one :class:`FlavourRules` class each, and the one registry.

:data:`FLAVOURS` is the only place the flavour list lives: configs, the CLI ``--flavour`` choices
and the bench all read it. A new flavour is one new class and one line here.
"""

from __future__ import annotations

from sitl.flavours.ardupilot import ArduPilotRules
from sitl.flavours.base import Decision, FlavourRules
from sitl.flavours.px4 import Px4Rules
from uav_tracker.errors import ConfigError

FLAVOURS: dict[str, type[FlavourRules]] = {
    ArduPilotRules.name: ArduPilotRules,
    Px4Rules.name: Px4Rules,
}
FLAVOUR_NAMES: tuple[str, ...] = tuple(FLAVOURS)
"""The flavour names, for ``choices=`` and messages ("ardupilot" first: the default)."""


def check_flavour(name: str) -> None:
    """ConfigError unless ``name`` is a flavour in :data:`FLAVOURS`."""
    if name not in FLAVOURS:
        raise ConfigError(f"flavour must be one of {', '.join(FLAVOUR_NAMES)}; got {name!r}")


def rules_for(name: str) -> FlavourRules:
    """The rules of flavour ``name``; ConfigError for an unknown name."""
    check_flavour(name)
    return FLAVOURS[name]()


__all__ = [
    "FLAVOURS",
    "FLAVOUR_NAMES",
    "ArduPilotRules",
    "Decision",
    "FlavourRules",
    "Px4Rules",
    "check_flavour",
    "rules_for",
]
