"""Scene loaders and the procedural generator, and :func:`open_scene` that picks one from a CLI spec."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sitl.scene import Scene
from uav_tracker.errors import DataError

STRANDING = "synthetic-stranding"
"""The scene name of the generator's lost-target scenario."""


@dataclass(frozen=True, kw_only=True)
class SceneSpec:
    """How the CLI names a scene.

    ``source`` is a path (MOT folder, video file, PETS XML, VisDrone annotation file), ``synthetic``
    (the procedural plaza) or ``synthetic-stranding`` (its lost-target scenario,
    :mod:`sitl.scenes.synth.stranding`).
    ``gt`` is a MOT gt.txt for a video; ``images`` the image folder for XML / VisDrone annotations.
    ``seed``/``frames`` configure the synthetic generator (default frames: 600; stranding: 1400).
    """

    source: str
    gt: str | None = None
    images: str | None = None
    seed: int = 0
    frames: int | None = None


def open_scene(spec: SceneSpec) -> Scene:
    """Open the scene named by ``spec``; raise :class:`DataError` naming the file when it cannot."""
    if spec.source == "synthetic":
        from sitl.scenes.synthetic import SyntheticConfig, SyntheticScene

        cfg = SyntheticConfig(seed=spec.seed, frames=spec.frames or SyntheticConfig().frames)
        return SyntheticScene(cfg)
    if spec.source == STRANDING:
        from sitl.scenes.synth.stranding import STRANDING_FRAMES
        from sitl.scenes.synthetic import SyntheticConfig, SyntheticScene

        return SyntheticScene(
            SyntheticConfig(seed=spec.seed, frames=spec.frames or STRANDING_FRAMES, scenario="stranding")
        )
    path = Path(spec.source)
    if not path.exists():
        raise DataError(
            f"{path}: no such file or folder (expected a MOT folder, a video, a PETS XML, 'synthetic' or '{STRANDING}')"
        )
    if path.is_dir():
        from sitl.scenes.mot import MotScene

        return MotScene(path)
    suffix = path.suffix.lower()
    if suffix == ".xml":
        from sitl.scenes.pets import PetsXmlScene

        if spec.images is None:
            raise DataError(f"{path}: a PETS XML scene needs --images DIR")
        return PetsXmlScene(path, Path(spec.images))
    if suffix == ".txt" and spec.images is not None:
        from sitl.scenes.visdrone import VisDroneScene

        return VisDroneScene(path, Path(spec.images))
    from sitl.scenes.video import VideoScene

    if spec.gt is None:
        raise DataError(f"{path}: a video scene needs --gt gt.txt (MOT format)")
    return VideoScene(path, Path(spec.gt))
