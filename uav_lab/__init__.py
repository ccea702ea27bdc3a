"""The lab: what runs on the ground with both the onboard stack and the simulator.

``uav_lab`` depends on :mod:`uav_tracker` (onboard) and :mod:`sitl` (simulator); neither of them
imports it. It holds the closed-loop replay, training and evaluation of C3Net, the closed-loop
benchmark and the CLI commands that drive them, which it adds to ``uav-tracker`` through the
``uav_tracker.commands`` entry point (so an onboard-only install simply lacks them).
"""

from uav_tracker import __version__

__all__ = ["__version__"]
