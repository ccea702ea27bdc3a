"""The PDN network (torch): RGB ``Nx3x240x320`` in [0, 1] -> heatmap, box size and offset at stride 8.

Backbone: C3Net's stride-4/2/2 layout with more filters (24-32-48-64-64-64, conv + BN + ReLU), so
it is "slightly larger" than C3Net's feature extractor, as the paper's PDN is. The 15x20 top map
is upsampled to 30x40 and fused with the stride-8 map (a one-level FPN), because S2L2's people are
25-45 px wide at 320x240 and stand close together: a stride-16 grid would put two of them in one
cell. Head (anchor-free, CenterNet, Zhou et al. 2019): per cell the probability that a person's
box centre falls in it (sigmoid), the box size as ``log(w / 8), log(h / 8)``, and the centre's
offset inside the cell in [0, 1].
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
from torch import nn

STRIDE = 8
"""Output cell size in input pixels."""


@dataclass(frozen=True, kw_only=True)
class PdnConfig:
    """Layer widths of the PDN."""

    channels: tuple[int, ...] = (24, 32, 48, 64, 64, 64)
    """Backbone blocks: 5x5/4, 3x3/2 (the stride-8 map), 3x3/2, then 3x3/1 at stride 16."""
    fuse_channels: int = 32
    input_size: tuple[int, int] = (320, 240)
    prior: float = 0.01
    """Initial heatmap probability (focal-loss bias init)."""

    def __post_init__(self) -> None:
        if len(self.channels) < 4 or any(c <= 0 for c in self.channels):
            raise ValueError(f"channels needs at least 4 positive widths, got {self.channels}")
        w, h = self.input_size
        if w % 16 or h % 16:
            raise ValueError(f"input_size {self.input_size} must be divisible by 16")

    @property
    def grid_size(self) -> tuple[int, int]:
        """Output grid ``(width, height)``."""
        return self.input_size[0] // STRIDE, self.input_size[1] // STRIDE

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> PdnConfig:
        return cls(channels=tuple(d["channels"]), fuse_channels=int(d["fuse_channels"]),
                   input_size=tuple(d["input_size"]), prior=float(d.get("prior", 0.01)))


def _block(cin: int, cout: int, kernel: int, stride: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, kernel, stride=stride, padding=(kernel - 1) // 2, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class Pdn(nn.Module):
    """Person-centre detector. ``forward`` returns ``(heatmap logits Nx1xHxW, size Nx2xHxW, offset Nx2xHxW)``."""

    def __init__(self, config: PdnConfig | None = None) -> None:
        super().__init__()
        self.config = config or PdnConfig()
        c = self.config.channels
        self.stem = nn.Sequential(_block(3, c[0], 5, 4), _block(c[0], c[1], 3, 2))  # stride 8
        layers = [_block(c[1], c[2], 3, 2)] + [_block(c[i - 1], c[i], 3, 1) for i in range(3, len(c))]
        self.top = nn.Sequential(*layers)  # stride 16
        f = self.config.fuse_channels
        self.up = nn.Upsample(scale_factor=2, mode="nearest")
        self.fuse = nn.Sequential(_block(c[-1] + c[1], f, 1, 1), _block(f, f, 3, 1))
        self.heatmap = nn.Conv2d(f, 1, 1)
        self.size = nn.Conv2d(f, 2, 1)
        self.offset = nn.Conv2d(f, 2, 1)
        nn.init.constant_(self.heatmap.bias, -math.log((1 - self.config.prior) / self.config.prior))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        s8 = self.stem(x)
        top = self.top(s8)
        y = self.fuse(torch.cat([self.up(top), s8], dim=1))
        return self.heatmap(y), self.size(y), torch.sigmoid(self.offset(y))


class PdnExport(nn.Module):
    """What ``models/pdn.onnx`` computes: the heatmap as probabilities and its 3x3 local maxima."""

    def __init__(self, net: Pdn) -> None:
        super().__init__()
        self.net = net
        self.pool = nn.MaxPool2d(3, stride=1, padding=1)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        logits, size, offset = self.net(x)
        heat = torch.sigmoid(logits)
        peaks = heat * (heat == self.pool(heat)).to(heat.dtype)  # non-maxima zeroed (CenterNet's NMS)
        return peaks, size, offset
