"""Procedural PETS-like plaza generator: layout, background, crowd, people, scene."""

from sitl.scenes.synth.config import SyntheticConfig
from sitl.scenes.synth.scene import SyntheticScene

__all__ = ["SyntheticConfig", "SyntheticScene"]
