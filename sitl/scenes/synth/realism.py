"""A proxy check that the generated people look like people: OpenCV's HOG people detector.

The detector's linear SVM was trained on real photographs (INRIA person). Each annotated person
is cropped the way that detector expects (64x128, person ~96 px tall) and scored, and so are random
background crops of the same sizes. Compare the scores on a real scene (PETS) and on the generator::

    python -m sitl.scenes.synth.realism ../shared/data/PETS2009/S2L2 --seeds 0 1 2 3
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from sitl.scene import Scene


@dataclass(frozen=True, slots=True)
class HogScores:
    """HOG-SVM scores of person crops and of background crops (higher = more person-like)."""

    persons: np.ndarray
    background: np.ndarray

    @property
    def auc(self) -> float:
        """Probability that a person crop scores above a background crop."""
        if not len(self.persons) or not len(self.background):
            return float("nan")
        return float((self.persons[:, None] > self.background[None, :]).mean())

    def summary(self) -> str:
        p, n = self.persons, self.background
        return (
            f"persons {len(p):4d} median {np.median(p):+.2f} detected {(p > 0).mean():.2f} | "
            f"background {len(n):4d} median {np.median(n):+.2f} detected {(n > 0).mean():.2f} | AUC {self.auc:.3f}"
        )


def _crop(img: np.ndarray, cx: float, cy: float, person_h: float) -> np.ndarray | None:
    ch = person_h * 128 / 96.0
    cw = ch / 2
    x0, y0 = int(cx - cw / 2), int(cy - ch / 2)
    h, w = img.shape[:2]
    if x0 < 0 or y0 < 0 or x0 + cw > w or y0 + ch > h:
        return None
    return cv2.resize(img[y0 : int(y0 + ch), x0 : int(x0 + cw)], (64, 128), interpolation=cv2.INTER_LINEAR)


def hog_scores(scene: Scene, frames: Iterable[int], seed: int = 0) -> HogScores:
    """Score every fully visible annotated person and as many random background crops in ``frames``."""
    hog = cv2.HOGDescriptor()
    w = cv2.HOGDescriptor_getDefaultPeopleDetector().ravel()
    coef, bias = w[:-1], float(w[-1])
    rng = np.random.default_rng(seed)
    pos: list[float] = []
    neg: list[float] = []
    for f in frames:
        img = np.ascontiguousarray(scene.frame(f))
        ts = scene.targets(f)
        for t in ts:
            c = _crop(img, *t.box.centre, t.box.height)
            if c is not None:
                pos.append(float(hog.compute(c).ravel() @ coef + bias))
        for _ in range(len(ts)):
            hh = float(rng.choice([t.box.height for t in ts]))
            cx, cy = rng.uniform(0, img.shape[1]), rng.uniform(0, img.shape[0])
            if any(abs(cx - t.box.centre[0]) < t.box.width and abs(cy - t.box.centre[1]) < t.box.height for t in ts):
                continue
            c = _crop(img, cx, cy, hh)
            if c is not None:
                neg.append(float(hog.compute(c).ravel() @ coef + bias))
    return HogScores(persons=np.array(pos), background=np.array(neg))


def main(argv: list[str] | None = None) -> int:
    """Print HOG scores for a real MOT scene (optional) and synthetic seeds."""
    from sitl.scenes import SceneSpec, open_scene

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("real", nargs="?", help="a real scene (MOT folder) to compare with")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3], help="synthetic seeds")
    ap.add_argument("--frames", type=int, default=200, help="synthetic scene length (every 10th frame is used)")
    args = ap.parse_args(argv)
    if args.real:
        real = open_scene(SceneSpec(source=args.real))
        r = hog_scores(real, range(0, real.frame_count, max(1, real.frame_count // 20)))
        sys.stdout.write(f"{real.name:14s} {r.summary()}\n")
    for seed in args.seeds:
        s = open_scene(SceneSpec(source="synthetic", seed=seed, frames=args.frames))
        r = hog_scores(s, range(0, s.frame_count, 10))
        sys.stdout.write(f"{s.name:14s} {r.summary()}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
