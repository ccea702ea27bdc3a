"""C3Net (torch): conv feature extractor + the activity-map controller."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from uav_tracker.model.config import C3NetConfig


class ConvBlock(nn.Sequential):
    """Conv + ReLU + batch norm (the paper's block order)."""

    def __init__(self, cin: int, cout: int, kernel: int, stride: int) -> None:
        super().__init__(
            nn.Conv2d(cin, cout, kernel, stride=stride, padding=(kernel - 1) // 2, bias=True),
            nn.ReLU(inplace=True),
            nn.BatchNorm2d(cout),
        )


class C3Net(nn.Module):
    """C3Net: RGB ``Nx3xHxW`` in [0, 1] -> ``Nx2`` normalised displacement in [-1, 1].

    With ``config.frames == 2`` the input is ``Nx6xHxW``: the current frame, then the previous one.

    With ``config.presence`` the output is ``Nx3``: the displacement and the probability that at
    least one target is visible (sigmoid of a second head on the activity map).

    After :meth:`forward`, ``last_activity`` holds the ``NxHaxWa`` activity map (B5 mean x B6 mean)
    and ``last_features`` the per-block maps, for explanations.
    """

    def __init__(self, config: C3NetConfig | None = None) -> None:
        super().__init__()
        self.config = config or C3NetConfig()
        cfg = self.config
        blocks: list[nn.Module] = []
        cin = cfg.in_channels
        for cout, k, s in zip(cfg.channels, cfg.kernels, cfg.strides):
            blocks.append(ConvBlock(cin, cout, k, s))
            cin = cout
        self.blocks = nn.ModuleList(blocks)
        self.feature_dropout = nn.Dropout(cfg.dropout_features)
        aw, ah = cfg.activity_size()
        layers: list[nn.Module] = []
        din = aw * ah
        for d in cfg.dense:
            layers += [nn.Linear(din, d), nn.LeakyReLU(cfg.leaky_slope), nn.Dropout(cfg.dropout_dense)]
            din = d
        layers += [nn.Linear(din, 2), nn.Tanh()]
        self.head = nn.Sequential(*layers)
        self.presence_head: nn.Module | None = None
        if cfg.presence:
            self.presence_head = nn.Sequential(
                nn.Linear(aw * ah, cfg.presence_hidden), nn.LeakyReLU(cfg.leaky_slope),
                nn.Linear(cfg.presence_hidden, 1),
            )
        sizes = cfg.feature_sizes()
        self._resize_b5 = sizes[-2] != sizes[-1]
        self.keep_maps = False
        self.last_activity: torch.Tensor | None = None
        self.last_features: list[torch.Tensor] = []

    def activity(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """The activity map ``NxHaxWa`` and every block's output."""
        feats = []
        for i, block in enumerate(self.blocks, start=1):
            x = block(x)
            if i == self.config.dropout_after:
                x = self.feature_dropout(x)
            feats.append(x)
        b5 = feats[-2].mean(dim=1, keepdim=True)
        b6 = feats[-1].mean(dim=1, keepdim=True)
        if self._resize_b5:
            b5 = F.interpolate(b5, size=b6.shape[-2:], mode="bilinear", align_corners=False)
        return (b5 * b6)[:, 0], feats

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        act, feats = self.activity(x)
        if self.keep_maps:
            self.last_activity = act
            self.last_features = feats
        flat = act.flatten(1)
        out = self.head(flat)
        if self.presence_head is None:
            return out
        return torch.cat([out, torch.sigmoid(self.presence_head(flat))], dim=1)


def parameter_count(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def count_macs(model: nn.Module, input_size_wh: tuple[int, int] = (320, 240)) -> int:
    """Multiply-accumulates of one forward pass at batch 1, counted on conv and linear layers with hooks."""
    total = 0

    def conv_hook(m: nn.Conv2d, _inp: tuple[torch.Tensor, ...], out: torch.Tensor) -> None:
        nonlocal total
        kh, kw = m.kernel_size
        total += out.numel() * (m.in_channels // m.groups) * kh * kw

    def linear_hook(m: nn.Linear, _inp: tuple[torch.Tensor, ...], out: torch.Tensor) -> None:
        nonlocal total
        total += out.numel() * m.in_features

    handles = []
    for m in model.modules():
        if isinstance(m, nn.Conv2d):
            handles.append(m.register_forward_hook(conv_hook))
        elif isinstance(m, nn.Linear):
            handles.append(m.register_forward_hook(linear_hook))
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            model(torch.zeros(1, _in_channels(model), input_size_wh[1], input_size_wh[0]))
    finally:
        for h in handles:
            h.remove()
        model.train(was_training)
    return total


def _in_channels(model: nn.Module) -> int:
    """The input channels of ``model``'s first convolution (3 for any network that is not a C3Net)."""
    cfg = getattr(model, "config", None)
    return cfg.in_channels if isinstance(cfg, C3NetConfig) else 3
