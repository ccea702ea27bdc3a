"""Training targets and loss of the PDN (CenterNet: focal loss on a Gaussian heatmap, L1 on size/offset)."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from uav_lab.pdn.network import STRIDE

SIGMA_FRACTION = 0.15
"""Gaussian sigma of a person's heatmap peak, as a fraction of the box width / height (in cells)."""
MIN_SIGMA_CELLS = 0.6


def encode(boxes_xywh: np.ndarray, grid_wh: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Heatmap ``1xHxW``, size ``2xHxW`` (log cells), offset ``2xHxW`` and mask ``HxW`` of one window's boxes."""
    gw, gh = grid_wh
    heat = np.zeros((1, gh, gw), np.float32)
    size = np.zeros((2, gh, gw), np.float32)
    off = np.zeros((2, gh, gw), np.float32)
    mask = np.zeros((gh, gw), np.float32)
    ys, xs = np.mgrid[0:gh, 0:gw].astype(np.float32)
    for x, y, w, h in np.asarray(boxes_xywh, np.float32).reshape(-1, 4):
        if w < 2 or h < 2:
            continue
        cx, cy = (x + w / 2) / STRIDE, (y + h / 2) / STRIDE
        ix, iy = min(int(cx), gw - 1), min(int(cy), gh - 1)
        sx = max(SIGMA_FRACTION * w / STRIDE, MIN_SIGMA_CELLS)
        sy = max(SIGMA_FRACTION * h / STRIDE, MIN_SIGMA_CELLS)
        g = np.exp(-((xs - ix) ** 2) / (2 * sx * sx) - ((ys - iy) ** 2) / (2 * sy * sy))
        np.maximum(heat[0], g, out=heat[0])
        heat[0, iy, ix] = 1.0
        size[:, iy, ix] = (np.log(w / STRIDE), np.log(h / STRIDE))
        off[:, iy, ix] = (cx - ix, cy - iy)
        mask[iy, ix] = 1.0
    return heat, size, off, mask


def focal_loss(logits: torch.Tensor, target: torch.Tensor, alpha: float = 2.0, beta: float = 4.0) -> torch.Tensor:
    """CenterNet's penalty-reduced focal loss, normalised by the number of people (at least 1)."""
    p = torch.sigmoid(logits).clamp(1e-4, 1 - 1e-4)
    pos = target.eq(1.0).float()
    neg = 1.0 - pos
    pos_loss = torch.log(p) * (1 - p) ** alpha * pos
    neg_loss = torch.log(1 - p) * p**alpha * (1 - target) ** beta * neg
    n = pos.sum().clamp(min=1.0)
    return -(pos_loss.sum() + neg_loss.sum()) / n


def pdn_loss(out: tuple[torch.Tensor, torch.Tensor, torch.Tensor], heat: torch.Tensor, size: torch.Tensor,
             off: torch.Tensor, mask: torch.Tensor, size_weight: float = 1.0) -> tuple[torch.Tensor, dict[str, float]]:
    """Total loss and its parts (``heat``, ``size``, ``offset``) for one batch."""
    logits, psize, poff = out
    lh = focal_loss(logits, heat)
    m = mask.unsqueeze(1)
    n = m.sum().clamp(min=1.0)
    ls = (F.l1_loss(psize, size, reduction="none") * m).sum() / n
    lo = (F.l1_loss(poff, off, reduction="none") * m).sum() / n
    total = lh + size_weight * ls + lo
    return total, {"heat": float(lh.detach()), "size": float(ls.detach()), "offset": float(lo.detach())}
