"""uav-tracker: onboard gimbal controller that keeps people in view with C3Net.

The loop: ``frames -> C3Net -> WMA -> angles -> MAVLink -> gimbal -> next frame``.
"""

__version__ = "0.1.0"
