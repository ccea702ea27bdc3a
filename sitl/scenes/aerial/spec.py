"""How the command line names the aerial world: ``aerial[-PATH][:SEED[:FRAMES[:ALTITUDE_M]]]``.

``PATH`` is ``hover``, ``orbit`` or ``transit`` (default: the programme, hover then orbit then
transit); the fields after the name override ``--seed`` / ``--frames`` (e.g. ``aerial-orbit:3:300:20``
is seed 3, 300 frames, 20 m up).
"""

from __future__ import annotations

from dataclasses import dataclass

from sitl.scenes.aerial.config import PATH_KINDS, PathKind
from uav_tracker.errors import ConfigError

PREFIX = "aerial"


@dataclass(frozen=True, slots=True)
class AerialSpec:
    path: PathKind
    seed: int | None
    frames: int | None
    altitude_m: float | None


def is_aerial(source: str) -> bool:
    """True when ``source`` names the aerial world (not a file path)."""
    name = source.split(":", 1)[0]
    return name == PREFIX or (name.startswith(PREFIX + "-") and name[len(PREFIX) + 1 :] in PATH_KINDS)


def parse_aerial(source: str) -> AerialSpec:
    """Parse ``aerial[-PATH][:SEED[:FRAMES[:ALTITUDE_M]]]``; ConfigError naming the part that is wrong."""
    name, *fields = source.split(":")
    path: PathKind = "programme"
    if name != PREFIX:
        kind = name[len(PREFIX) + 1 :] if name.startswith(PREFIX + "-") else ""
        if kind not in PATH_KINDS:
            raise ConfigError(f"scene {source!r}: the aerial path must be one of {PATH_KINDS[1:]}, got {kind!r}")
        path = kind  # type: ignore[assignment]  # checked against PATH_KINDS
    if len(fields) > 3:
        raise ConfigError(f"scene {source!r}: expected aerial[-PATH][:SEED[:FRAMES[:ALTITUDE_M]]]")
    values: list[int | float | None] = [None, None, None]
    for i, (text, kind_name, conv) in enumerate(zip(fields, ("SEED", "FRAMES", "ALTITUDE_M"), (int, int, float))):
        if text == "":
            continue
        try:
            values[i] = conv(text)
        except ValueError:
            raise ConfigError(f"scene {source!r}: {kind_name} must be a number, got {text!r}") from None
    seed, frames, alt = values
    return AerialSpec(
        path=path,
        seed=None if seed is None else int(seed),
        frames=None if frames is None else int(frames),
        altitude_m=None if alt is None else float(alt),
    )


__all__ = ["AerialSpec", "is_aerial", "parse_aerial"]
