"""The procedural PETS-like generator (implementation in :mod:`sitl.scenes.synth`)."""

from sitl.scenes.synth.config import SyntheticConfig
from sitl.scenes.synth.scene import SyntheticScene

__all__ = ["SyntheticConfig", "SyntheticScene"]
