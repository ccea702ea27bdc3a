"""Scene loaders and the procedural generator, and :func:`open_scene` that picks one from a CLI spec."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sitl.scene import Scene
from uav_tracker.errors import DataError


@dataclass(frozen=True, kw_only=True)
class SceneSpec:
    """How the CLI names a scene.

    ``source`` is a path (MOT folder, video file, PETS XML, VisDrone annotation file) or ``synthetic``.
    ``gt`` is a MOT gt.txt for a video; ``images`` the image folder for XML / VisDrone annotations.
    ``seed``/``frames`` configure the synthetic generator.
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
    path = Path(spec.source)
    if not path.exists():
        raise DataError(f"{path}: no such file or folder (expected a MOT folder, a video, a PETS XML or 'synthetic')")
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
