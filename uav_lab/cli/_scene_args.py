"""The SCENE arguments shared by every subcommand that reads a scene (scene, dataset, sitl, replay, explain)."""

from __future__ import annotations

import argparse

from sitl.flavours import FLAVOUR_NAMES
from sitl.scenes import ANNOTATION_CHOICES, SceneSpec

SCENE_HELP = """SCENE is one of:
  synthetic                       the procedural plaza (--seed, --frames)
  synthetic-stranding             its lost-target scenario: a group is followed out of the frame while
                                  others stay in the middle (--seed, --frames; default 1400 = 200 s)
  aerial[-PATH][:SEED[:FRAMES[:ALT]]]
                                  the procedural aerial world: a gimbal camera on a vehicle flying over a
                                  park with people, 10-50 m up (ALT, default 30). PATH: hover, orbit or
                                  transit (default: hover, orbit, transit, a third each). --gt FILE adds
                                  real top-down tracks (MOT form, e.g. SDD hyang-video7 gt_pedestrian.txt)
  DIR                             a MOT folder (img/ + gt.txt)
  DIR                             an OTB/UAV123 folder (groundtruth_rect.txt, images in img/ or beside it)
  VIDEO --gt gt.txt               a video file with MOT-format ground truth
  FILE.xml --images DIR           PETS2009 / CVML XML annotations + image folder
  FILE.txt --images DIR           VisDrone-MOT annotations, or an x,y,w,h box file (UAV123 anno/), + image folder

Annotation (--annotation): 'multi' scenes box every person in view; 'single' scenes (OTB, UAV123) box
ONE labelled target per frame while others walk unlabelled, so only that target is scored (kept in
view %, its distance from the centre). auto: single for x,y,w,h box files and for MOT folders that
keep groundtruth_rect.txt or original_groundtruth_rect.txt beside gt.txt (the shared UAV123 folders),
multi otherwise.
"""


def add_scene_arguments(parser: argparse.ArgumentParser, *, positional: bool = True, optional: bool = False) -> None:
    """Add ``SCENE`` (or ``--scene`` if not ``positional``), ``--gt``, ``--images``, ``--seed``, ``--frames``.

    ``optional``: a positional ``SCENE`` that may be left out (None), for the caller to check.
    """
    if positional:
        parser.add_argument(
            "scene", metavar="SCENE", nargs="?" if optional else None, help="'synthetic' or a path (see below)"
        )
    else:
        parser.add_argument(
            "--scene", default="synthetic", metavar="SCENE", help="'synthetic' (default) or a path (see below)"
        )
    g = parser.add_argument_group("scene")
    g.add_argument("--gt", metavar="GT_TXT", help="MOT gt.txt for a video scene")
    g.add_argument("--images", metavar="DIR", help="image folder for a PETS XML or VisDrone scene")
    g.add_argument("--seed", type=int, default=0, help="seed of the synthetic scene (default 0)")
    g.add_argument(
        "--frames", type=int, default=None, metavar="N", help="length of the synthetic scene in frames (default 600)"
    )
    g.add_argument(
        "--annotation",
        choices=ANNOTATION_CHOICES,
        default="auto",
        help="how the scene is annotated: multi (every person boxed), single (one labelled target per frame; "
        "metrics score only it) or auto (default: see below)",
    )
    g.add_argument(
        "--fps",
        type=float,
        default=None,
        metavar="HZ",
        help="frame rate of an image-folder scene (default: seqinfo.ini, else 7 for MOT/PETS, 25 VisDrone, "
        "30 OTB/UAV123 box files; the shared UAV123 folders are the 10 fps release: --fps 10)",
    )


def scene_spec_from_args(args: argparse.Namespace) -> SceneSpec:
    """The :class:`SceneSpec` named by the arguments of :func:`add_scene_arguments`."""
    return SceneSpec(
        source=args.scene,
        gt=args.gt,
        images=args.images,
        seed=args.seed,
        frames=args.frames,
        annotation=getattr(args, "annotation", "auto"),
        fps=getattr(args, "fps", None),
    )


def add_vehicle_arguments(p: argparse.ArgumentParser) -> None:
    """The simulated vehicle: autopilot flavour, gimbal model, camera FoV and initial gimbal angles."""
    p.add_argument(
        "--flavour",
        choices=FLAVOUR_NAMES,
        default="ardupilot",
        help="autopilot whose gimbal semantics to simulate (default ardupilot)",
    )
    p.add_argument(
        "--gimbal",
        choices=("ideal", "realistic"),
        default="ideal",
        help="gimbal model: ideal (angle reached by the next frame) or realistic (latency, lag, slew limit)",
    )
    p.add_argument("--fov-h", type=float, default=60.0, help="virtual camera horizontal FoV [deg] (default 60)")
    p.add_argument(
        "--initial-pitch",
        type=float,
        default=0.0,
        help="initial gimbal pitch [deg], from the scene's home (default 0: the centre; aerial: the mount's "
        "look-down pitch, -55)",
    )
    p.add_argument(
        "--initial-yaw", type=float, default=0.0, help="initial gimbal yaw [deg], from the home (default 0: centre)"
    )
