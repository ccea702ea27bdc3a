"""Geometry shared by the onboard controller, training and the simulator.

* :mod:`~uav_tracker.geometry.image`: the control label, the field of view and paper Eq. 1;
* :mod:`~uav_tracker.geometry.angles`: wrapping angles (yaw in [-180, 180)), the short way round, the full circle;
* :mod:`~uav_tracker.geometry.rotations`: Euler angles <-> quaternions (MAVLink Z-Y-X, FRD);
* :mod:`~uav_tracker.geometry.boxes`: pixel boxes and annotated targets;
* :mod:`~uav_tracker.geometry.camera`: the virtual pan/tilt camera (a window in a larger frame);
* :mod:`~uav_tracker.geometry.truth`: which targets a view sees (the >50 % rule) and its label.

This package imports nothing from the simulator: ``sitl`` depends on it, never the reverse.
"""

from uav_tracker.geometry.image import (
    FieldOfView,
    angles_to_displacement,
    displacement_to_angles_deg,
    normalised_displacement,
    vertical_fov_deg,
)

__all__ = [
    "FieldOfView",
    "angles_to_displacement",
    "displacement_to_angles_deg",
    "normalised_displacement",
    "vertical_fov_deg",
]
