"""C3Net checkpoints: config dict + state_dict + metadata in one ``.pt`` file.

A checkpoint rebuilds its network from the saved config alone (no training code needed).
Training checkpoints (``last.pt``) add a ``training`` entry (optimizer, scheduler, epoch, history)
that :func:`load_checkpoint` ignores.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from uav_tracker.errors import ModelError
from uav_tracker.model.config import C3NetConfig
from uav_tracker.model.network import C3Net

FORMAT = "c3net-checkpoint/1"


@dataclass
class Checkpoint:
    """A loaded checkpoint: the rebuilt network (eval mode, CPU), its config and metadata."""

    model: C3Net
    config: C3NetConfig
    metadata: dict[str, Any] = field(default_factory=dict)
    training: dict[str, Any] | None = None


def save_checkpoint(
    path: str | Path,
    model: C3Net,
    *,
    metadata: dict[str, Any] | None = None,
    training: dict[str, Any] | None = None,
) -> Path:
    """Write ``model`` (config + fp32 weights) and ``metadata`` atomically to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().to("cpu", torch.float32) if v.is_floating_point() else v.detach().cpu()
             for k, v in model.state_dict().items()}
    blob: dict[str, Any] = {
        "format": FORMAT,
        "config": model.config.to_dict(),
        "state_dict": state,
        "metadata": dict(metadata or {}),
    }
    if training is not None:
        blob["training"] = training
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(blob, tmp)
    tmp.replace(path)
    return path


def load_checkpoint(path: str | Path, *, map_location: str = "cpu", with_training: bool = False) -> Checkpoint:
    """Rebuild the network saved in ``path``; ModelError naming the path when it cannot."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: checkpoint not found")
    try:
        with torch.serialization.safe_globals([torch.torch_version.TorchVersion]):
            blob = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as e:
        raise ModelError(f"{path}: cannot read checkpoint ({type(e).__name__}: {e})") from e
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        fmt = blob.get("format") if isinstance(blob, dict) else type(blob).__name__
        raise ModelError(f"{path}: not a C3Net checkpoint (format {fmt})")
    try:
        config = C3NetConfig.from_dict(blob["config"])
        model = C3Net(config)
        model.load_state_dict(blob["state_dict"])
    except Exception as e:
        raise ModelError(f"{path}: checkpoint does not match its config ({e})") from e
    model.eval()
    return Checkpoint(
        model=model, config=config, metadata=dict(blob.get("metadata", {})),
        training=blob.get("training") if with_training else None,
    )
