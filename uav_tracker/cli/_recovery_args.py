"""Lost-target recovery options shared by ``run`` and ``replay`` (:mod:`uav_tracker.recovery`)."""

from __future__ import annotations

import argparse

from uav_tracker.recovery import ON_LOST, RecoveryConfig
from uav_tracker.types import AngleCommand

_DEFAULT = RecoveryConfig()


def add_recovery_arguments(p: argparse.ArgumentParser) -> None:
    """``--on-lost``, ``--lost-after``, ``--presence-threshold``, ``--home``, ``--slew-rate``."""
    g = p.add_argument_group(
        "lost-target recovery",
        "what the gimbal does when the steering method sees nobody: its presence output\n"
        "below the threshold (the oracle: no target visible; hog/tinyyolo: no confirmed\n"
        "track). A method without a presence output (a two-output C3Net, static) never\n"
        "counts as lost.",
    )
    g.add_argument(
        "--on-lost",
        choices=ON_LOST,
        default=_DEFAULT.on_lost,
        help="after --lost-after seconds with nobody in view: hold (stay where it points), home (slew back to "
        "the home attitude) or scan (sweep yaw between the gimbal's limits at the home pitch); steering "
        f"resumes, the smoothing reset, as soon as a target is seen (default {_DEFAULT.on_lost})",
    )
    g.add_argument(
        "--lost-after",
        type=float,
        default=_DEFAULT.lost_after_s,
        metavar="SECONDS",
        help="frame time (simulated time in the SITL) with nobody in view before the target counts as lost "
        f"(default {_DEFAULT.lost_after_s:g})",
    )
    g.add_argument(
        "--presence-threshold",
        type=float,
        default=_DEFAULT.presence_threshold,
        metavar="P",
        help=f"a presence below P in (0, 1] means nobody in view (default {_DEFAULT.presence_threshold:g})",
    )
    g.add_argument(
        "--home",
        type=float,
        nargs=2,
        default=None,
        metavar=("PITCH", "YAW"),
        help="home attitude [deg] for --on-lost home (and the pitch of scan) (default: the attitude at start)",
    )
    g.add_argument(
        "--slew-rate",
        type=float,
        default=_DEFAULT.slew_rate_deg_s,
        metavar="DEG_S",
        help=f"largest rate per axis of a home or scan slew [deg/s] (default {_DEFAULT.slew_rate_deg_s:g})",
    )


def recovery_config_from_args(args: argparse.Namespace) -> RecoveryConfig:
    """The :class:`RecoveryConfig` the options describe (validated by the dataclass)."""
    home = None if args.home is None else AngleCommand(pitch_deg=args.home[0], yaw_deg=args.home[1])
    return RecoveryConfig(
        on_lost=args.on_lost,
        lost_after_s=args.lost_after,
        presence_threshold=args.presence_threshold,
        home=home,
        slew_rate_deg_s=args.slew_rate,
    )
