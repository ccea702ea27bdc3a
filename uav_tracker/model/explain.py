"""Explanations of a C3Net prediction: Grad-CAM for each output, the B5xB6 activity map, the motion arrow.

Grad-CAM (Selvaraju et al.) for a regression output: the block's feature maps weighted by the
spatially averaged gradient of that output, summed over channels. Here the signed map is kept
(red: evidence pushing the output positive, i.e. right / down; blue: negative), which is more
informative for a displacement than the usual ReLU-ed heat map.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from uav_tracker.errors import ConfigError
from uav_tracker.model.network import C3Net
from uav_tracker.model.preprocess import as_stills, preprocess


@dataclass(frozen=True)
class Explanation:
    """Prediction and maps of one frame (maps at input resolution, HxW float32)."""

    image_bgr: np.ndarray
    prediction: tuple[float, float]
    activity: np.ndarray
    gradcam_x: np.ndarray
    gradcam_y: np.ndarray
    block: int
    label: tuple[float, float] | None = None


def explain(model: C3Net, image_bgr: np.ndarray, *, block: int | None = None,
            label: tuple[float, float] | None = None) -> Explanation:
    """Grad-CAM of both outputs on conv block ``block`` (1-based; default the last) and the activity map."""
    n = len(model.blocks)
    block = n if block is None else block
    if not 1 <= block <= n:
        raise ConfigError(f"block must be in 1..{n}, got {block}")
    model = model.eval()
    w, h = model.config.input_size
    x = torch.from_numpy(as_stills(preprocess(image_bgr, size=(w, h)), model.config.frames))
    model.keep_maps = True
    try:
        out = model(x)
        act = model.last_activity
        feat = model.last_features[block - 1]
        cams = []
        for k in range(2):
            grads = torch.autograd.grad(out[0, k], feat, retain_graph=True)[0]
            weights = grads.mean(dim=(2, 3), keepdim=True)
            cam = (weights * feat).sum(dim=1, keepdim=True)
            cams.append(F.interpolate(cam, size=(h, w), mode="bilinear", align_corners=False)[0, 0])
    finally:
        model.keep_maps = False
    assert act is not None
    act_up = F.interpolate(act[:, None], size=(h, w), mode="bilinear", align_corners=False)[0, 0]
    disp = image_bgr if image_bgr.shape[:2] == (h, w) else _resize(image_bgr, (w, h))
    return Explanation(
        image_bgr=disp, prediction=(float(out[0, 0].detach()), float(out[0, 1].detach())),
        activity=act_up.detach().numpy().astype(np.float32),
        gradcam_x=cams[0].detach().numpy().astype(np.float32),
        gradcam_y=cams[1].detach().numpy().astype(np.float32),
        block=block, label=label,
    )


def _resize(img: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    import cv2

    return cv2.resize(img, size, interpolation=cv2.INTER_AREA)


def save_explanation_png(e: Explanation, path: str | Path, *, title: str = "") -> Path:
    """Input + predicted motion arrow | activity map | Grad-CAM x | Grad-CAM y, side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rgb = e.image_bgr[:, :, ::-1]
    h, w = rgb.shape[:2]
    cx, cy = w / 2, h / 2
    px, py = cx + e.prediction[0] * w / 2, cy + e.prediction[1] * h / 2
    fig, axes = plt.subplots(1, 4, figsize=(17, 3.7))
    axes[0].imshow(rgb)
    axes[0].annotate("", xy=(px, py), xytext=(cx, cy),
                     arrowprops={"arrowstyle": "->", "color": "yellow", "lw": 2.5})
    axes[0].plot([cx], [cy], "y+", ms=12)
    sub = f"predicted ({e.prediction[0]:+.2f}, {e.prediction[1]:+.2f})"
    if e.label is not None:
        lx, ly = cx + e.label[0] * w / 2, cy + e.label[1] * h / 2
        axes[0].plot([lx], [ly], "o", mfc="none", mec="cyan", ms=12, mew=2)
        sub += f"\ntruth ({e.label[0]:+.2f}, {e.label[1]:+.2f}) (cyan)"
    axes[0].set_title(f"input + motion arrow\n{sub}", fontsize=9)
    a = axes[1].imshow(e.activity, cmap="inferno")
    axes[1].set_title("activity map (mean B5 x mean B6)", fontsize=9)
    fig.colorbar(a, ax=axes[1], fraction=0.035)
    for ax, cam, name in ((axes[2], e.gradcam_x, "x (pan)"), (axes[3], e.gradcam_y, "y (tilt)")):
        lim = float(np.abs(cam).max()) or 1.0
        ax.imshow(rgb.mean(axis=2), cmap="gray", alpha=1.0)
        im = ax.imshow(cam, cmap="bwr", vmin=-lim, vmax=lim, alpha=0.6)
        ax.set_title(f"Grad-CAM {name}, block {e.block}\nred: pushes + (right/down), blue: -", fontsize=9)
        fig.colorbar(im, ax=ax, fraction=0.035)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
