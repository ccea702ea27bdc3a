"""The procedural aerial world: a textured ground seen through a gimbal camera on a flying vehicle.

Modules: :mod:`~sitl.scenes.aerial.ground` (layout and texture), :mod:`~sitl.scenes.aerial.projection`
(pinhole camera, pose, ground homography), :mod:`~sitl.scenes.aerial.path` (the vehicle's flight),
:mod:`~sitl.scenes.aerial.people` (walkers and real tracks), :mod:`~sitl.scenes.aerial.render`
(drawing a view), :mod:`~sitl.scenes.aerial.scene` (the scene and its camera view),
:mod:`~sitl.scenes.aerial.preview` (the top-down map), :mod:`~sitl.scenes.aerial.spec` (CLI names).
"""

from sitl.scenes.aerial.config import PATH_KINDS, AerialConfig
from sitl.scenes.aerial.scene import AerialScene, AerialView

__all__ = ["PATH_KINDS", "AerialConfig", "AerialScene", "AerialView"]
