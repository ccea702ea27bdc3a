"""C3Net's training (the paper's recipe): its config, loss, windows and validation, run by the one fit loop.

Euclidean loss (mean over the batch of the per-sample L2 distance), Adam at 1e-3, learning rate
halved on a validation plateau (or ``schedule="cosine"``: one cosine decay over the whole run after a
short linear warm-up), optionally an exponential moving average of the weights (``ema``: validation,
``best.pt`` and the exported model use the averaged weights), balanced batches drawn on the fly by
:class:`WindowSampler`, bf16 autocast on CPU for the training step (validation and export stay fp32).
:func:`uav_lab.training.fit.fit` runs it (single process or DDP under ``torchrun``): every epoch writes
``last.pt`` (with the optimizer state, for ``--resume``), ``best.pt`` (lowest validation loss),
``history.json``/``history.csv`` and ``curves.png`` into the output folder.

Determinism: sample ``g`` of the run is drawn from ``numpy.random.default_rng([seed, g])``, so the
data do not depend on the number of loader workers or on resuming.
"""

from __future__ import annotations

import logging
import math
import os
import platform
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from uav_lab.training.data import (
    VAL_CATEGORY_WEIGHTS,
    DataBundle,
    DataSpec,
    SamplerConfig,
    WindowSampler,
    build_sampler,
)
from uav_lab.training.fit import FitSettings, FitTask, fit
from uav_lab.training.history import write_history
from uav_lab.training.schedules import PlateauSchedule, Schedule, StepSchedule, cosine_factor
from uav_tracker.errors import ConfigError
from uav_tracker.model.checkpoint import C3NET_KIND, load_checkpoint
from uav_tracker.model.config import C3NetConfig
from uav_tracker.model.network import C3Net
from uav_tracker.model.preprocess import preprocess

log = logging.getLogger(__name__)

VAL_SEED_OFFSET = 1_000_000_007
SCHEDULES = ("plateau", "cosine")


@dataclass(frozen=True, kw_only=True)
class TrainConfig:
    """Everything a training run needs; saved into the checkpoints' metadata."""

    data: tuple[DataSpec, ...]
    val: tuple[DataSpec, ...] = ()
    plates: tuple[DataSpec, ...] = ()
    """Scenes used only for their clean plate (empty backgrounds)."""
    out: Path = Path("runs/c3net")
    epochs: int = 20
    batch: int = 32
    lr: float = 1e-3
    seed: int = 0
    samples_per_epoch: int = 3200
    val_samples: int = 400
    device: str = "cpu"
    bf16: bool | None = None
    """bf16 autocast for the CPU training step; None = only where the CPU has native bf16 (AVX512-BF16/AMX)."""
    workers: int = 1
    resume: bool = False
    init: Path | None = None
    """Start from these weights (a ``.pt`` checkpoint; weights only: fresh optimizer, scheduler and history)."""
    plateau_patience: int = 2
    """Epochs without a better validation loss before the learning rate is halved (never stops training)."""
    presence_weight: float = 0.2
    """Weight of the presence head's binary cross-entropy beside the Euclidean loss (models with presence)."""
    presence_only: bool = False
    """Train the presence head alone: every other weight and batch-norm statistic stays as ``init`` left it,
    so the displacement output is bit-for-bit the initial model's."""
    freeze_bn: bool = False
    """Batch norm keeps the statistics and scales of ``init`` (eval mode, no gradient): a fine-tune on new
    data (aerial windows) then cannot shift the normalisation the old data's features rely on."""
    schedule: str = "plateau"
    """``plateau`` (halve on a validation plateau) or ``cosine`` (per-step cosine decay to ``lr * 0.01`` over
    every epoch, after ``warmup_epochs`` of linear warm-up)."""
    warmup_epochs: float = 1.0
    ema: float | None = None
    """Decay of an exponential moving average of the weights and batch-norm statistics (e.g. 0.999), or None."""
    max_steps: int | None = None
    """Stop each epoch after this many steps (tests, smoke runs)."""
    copy_paste: bool = True
    model: C3NetConfig = field(default_factory=C3NetConfig)
    sampler: SamplerConfig = field(default_factory=SamplerConfig)
    progress: bool = True

    def __post_init__(self) -> None:
        if not self.data:
            raise ConfigError("training needs at least one --data source")
        for name in ("epochs", "batch", "samples_per_epoch"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)}")
        if self.presence_only and not self.model.presence:
            raise ConfigError("presence_only needs a model with the presence output (--presence)")
        if self.freeze_bn and self.init is None:
            raise ConfigError("freeze_bn keeps the initial model's batch norm: it needs --init")
        if self.val_samples < 0 or self.workers < 0:
            raise ConfigError("val_samples and workers must be >= 0")
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise ConfigError(f"lr must be positive, got {self.lr}")
        if self.device not in ("cpu", "cuda") and not self.device.startswith("cuda:"):
            raise ConfigError(f"device must be cpu or cuda, got {self.device!r}")
        if self.schedule not in SCHEDULES:
            raise ConfigError(f"schedule must be one of {SCHEDULES}, got {self.schedule!r}")
        if self.ema is not None and not 0.0 < self.ema < 1.0:
            raise ConfigError(f"ema decay must be in (0, 1), got {self.ema}")
        if self.warmup_epochs < 0:
            raise ConfigError(f"warmup_epochs must be >= 0, got {self.warmup_epochs}")

    def summary(self) -> dict[str, Any]:
        """JSON-able description (for metadata and the model card)."""
        d = asdict(self)
        d["data"] = [s.name for s in self.data]
        d["val"] = [s.name for s in self.val]
        d["plates"] = [s.name for s in self.plates]
        d["out"] = str(self.out)
        d["init"] = None if self.init is None else str(self.init)
        d["model"] = self.model.to_dict()
        return d


def euclidean_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean over the batch of the per-sample L2 distance (eps keeps the gradient finite at 0)."""
    return torch.sqrt(((pred[:, :2] - target[:, :2]) ** 2).sum(dim=1) + 1e-8).mean()


def presence_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Binary cross-entropy of the presence output (column 2) against "a target is visible" (target column 2)."""
    return torch.nn.functional.binary_cross_entropy(pred[:, 2].clamp(1e-6, 1 - 1e-6), target[:, 2])


def c3net_loss(pred: torch.Tensor, target: torch.Tensor, presence_weight: float) -> torch.Tensor:
    """The paper's Euclidean loss, plus the weighted presence BCE when the model has a presence output."""
    loss = euclidean_loss(pred, target)
    if pred.shape[1] > 2:
        loss = loss + presence_weight * presence_loss(pred, target)
    return loss


class WindowDataset(Dataset):
    """Map-style view of the sampler: item ``g`` is drawn from ``default_rng([seed, g])``."""

    def __init__(self, sampler: WindowSampler, seed: int) -> None:
        self.sampler = sampler
        self.seed = seed

    def __len__(self) -> int:  # the index space is unbounded; the sampler picks the indices
        return 2**62

    def __getitem__(self, g: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Image and target ``(x, y, visible)``: the label and 1 when at least one target is visible."""
        s = self.sampler(np.random.default_rng([self.seed, int(g)]))
        target = np.append(s.label, np.float32(s.category != "empty")).astype(np.float32)
        return torch.from_numpy(network_input(s.image, s.previous)[0]), torch.from_numpy(target)


def network_input(image: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """``1x3xHxW`` for one window, or ``1x6xHxW`` with its previous frame (the two-frame network's input)."""
    x = preprocess(image)
    return x if previous is None else np.concatenate([x, preprocess(previous)], axis=1)


@dataclass
class ValSet:
    """Fixed validation windows (BGR uint8), labels and whether each has a visible target."""

    images: np.ndarray
    labels: np.ndarray
    empty: np.ndarray
    previous: np.ndarray | None = None
    """Two-frame networks: each window's previous frame."""


def build_val_set(sampler: WindowSampler, n: int, seed: int) -> ValSet:
    """Draw ``n`` fixed windows (no augmentation) from ``sampler``."""
    imgs, labels, empty, previous = [], [], [], []
    for i in range(n):
        s = sampler(np.random.default_rng([seed, VAL_SEED_OFFSET + i]))
        imgs.append(s.image)
        labels.append(s.label)
        empty.append(s.category == "empty")
        previous.append(s.previous)
    pairs = np.stack(previous) if previous and previous[0] is not None else None
    return ValSet(np.stack(imgs), np.stack(labels).astype(np.float32), np.asarray(empty, bool), pairs)


@torch.no_grad()
def predict_images(model: C3Net, images: np.ndarray, device: torch.device, batch: int = 64,
                   previous: np.ndarray | None = None) -> np.ndarray:
    """fp32 predictions ``Nx2`` for BGR uint8 images ``NxHxWx3`` (with ``previous``: their previous frames)."""
    model.eval()
    out = []
    for i in range(0, len(images), batch):
        x = np.concatenate([network_input(im, None if previous is None else previous[i + j])
                            for j, im in enumerate(images[i : i + batch])])
        out.append(model(torch.from_numpy(x).to(device)).float().cpu().numpy())
    return np.concatenate(out) if out else np.zeros((0, 2), np.float32)


def validation_metrics(pred: np.ndarray, val: ValSet, presence_weight: float = 0.2) -> dict[str, float]:
    """Euclidean loss, per-component mean/max error on windows with targets, and max |output| on empty ones.

    With a presence output (``pred`` ``Nx3``): its BCE and accuracy at 0.5 too, and ``val_loss`` is
    the Euclidean loss plus ``presence_weight`` x BCE (the training objective).
    """
    presence = pred[:, 2] if pred.shape[1] > 2 else None
    pred = pred[:, :2]
    err = np.abs(pred - val.labels)
    full = ~val.empty
    euclid = float(np.sqrt(((pred - val.labels) ** 2).sum(1)).mean())
    m: dict[str, float] = {"val_loss": euclid}
    if presence is not None:
        seen = (~val.empty).astype(np.float64)
        p = np.clip(presence.astype(np.float64), 1e-6, 1 - 1e-6)
        bce = float(-(seen * np.log(p) + (1 - seen) * np.log(1 - p)).mean())
        m.update(val_euclidean=euclid, val_presence_bce=bce,
                 val_presence_acc=float(((presence >= 0.5) == (seen > 0.5)).mean()),
                 val_loss=euclid + presence_weight * bce)
    if full.any():
        m.update(val_mean_x=float(err[full, 0].mean()), val_mean_y=float(err[full, 1].mean()),
                 val_max_x=float(err[full, 0].max()), val_max_y=float(err[full, 1].max()))
    if val.empty.any():
        m["val_empty_max_abs"] = float(np.abs(pred[val.empty]).max())
    return m


def _batch_norms(model: torch.nn.Module) -> list[torch.nn.modules.batchnorm._BatchNorm]:
    return [m for m in model.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]


def cpu_has_bf16() -> bool:
    """True when the CPU has native bf16 matrix instructions (without them bf16 autocast is ~10x slower)."""
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return any(f in flags for f in ("avx512_bf16", "amx_bf16"))




class C3NetTask(FitTask):
    """C3Net for :func:`fit`: the window sampler's data, ``--init`` / presence-only / frozen batch norm, Adam."""

    kind = C3NET_KIND
    monitor_mode = "min"

    def __init__(self, cfg: TrainConfig) -> None:
        self.cfg = cfg
        self.bundle: DataBundle | None = None
        self.val_set: ValSet | None = None

    def prepare(self, is_main: bool) -> None:
        cfg = self.cfg
        sampler = replace(cfg.sampler, pairs=cfg.model.frames == 2)  # a two-frame network sees each window's previous
        self.bundle = build_sampler(cfg.data, config=sampler, copy_paste=cfg.copy_paste, extra_plates=cfg.plates)
        if is_main and cfg.val and cfg.val_samples > 0:
            val_cfg = replace(sampler, augment=False, paste_fraction=0.0, category_weights=VAL_CATEGORY_WEIGHTS)
            vb = build_sampler(cfg.val, config=val_cfg, copy_paste=False)
            self.val_set = build_val_set(vb.sampler, cfg.val_samples, cfg.seed)

    def build_model(self) -> C3Net:
        model = C3Net(self.cfg.model)
        if self.cfg.presence_only:
            for name, p in model.named_parameters():
                p.requires_grad_(name.startswith("presence_head."))
        if self.cfg.freeze_bn:
            for m in _batch_norms(model):
                for p in m.parameters():
                    p.requires_grad_(False)
        return model

    def model_config(self, model: torch.nn.Module) -> dict[str, Any]:
        return self.cfg.model.to_dict()

    def same_network(self, saved: dict[str, Any], model: torch.nn.Module) -> bool:
        try:
            return C3NetConfig.from_dict(saved) == self.cfg.model
        except ConfigError:
            return False

    def full_config(self, saved: dict[str, Any]) -> dict[str, Any]:
        try:
            return C3NetConfig.from_dict(saved).to_dict()
        except (ConfigError, TypeError):
            return saved

    def initialise(self, model: torch.nn.Module) -> None:
        """``--init``: its weights; a presence head the initial model lacks starts fresh."""
        cfg = self.cfg
        if cfg.init is None:
            return
        init_state = load_checkpoint(cfg.init).model.state_dict()
        first = "blocks.0.0.weight"
        w0 = init_state.get(first)
        if cfg.model.frames == 2 and w0 is not None and w0.shape[1] == 3:
            # a one-frame network grows a second frame's inputs, at zero: it starts as the one-frame network did
            init_state[first] = torch.cat([w0, torch.zeros_like(w0)], dim=1)
            log.info("--init %s: a one-frame network; the previous frame's input weights start at 0", cfg.init)
        new_head = cfg.model.presence and not any(k.startswith("presence_head.") for k in init_state)
        try:
            missing, _ = model.load_state_dict(init_state, strict=not new_head)
        except RuntimeError as e:  # another architecture: shapes or keys differ
            raise ConfigError(f"--init {cfg.init}: its network does not match the configured one ({e})") from e
        if new_head:
            if any(not k.startswith("presence_head.") for k in missing):
                raise ConfigError(f"--init {cfg.init}: its network does not match the configured one "
                                  f"(missing {missing})")
            log.info("initialised weights from %s; the presence head starts fresh", cfg.init)
        else:
            log.info("initialised weights from %s", cfg.init)

    def optimizer(self, params: list[torch.nn.Parameter]) -> torch.optim.Optimizer:
        return torch.optim.Adam(params, lr=self.cfg.lr)

    def schedule(self, steps_per_epoch: int) -> Schedule:
        cfg = self.cfg
        if cfg.schedule == "cosine":
            total, warm = steps_per_epoch * cfg.epochs, round(steps_per_epoch * cfg.warmup_epochs)
            return StepSchedule(lambda k: cosine_factor(k, total, warm))
        return PlateauSchedule(patience=cfg.plateau_patience)

    def dataset(self) -> Dataset:
        assert self.bundle is not None, "prepare() first"
        return WindowDataset(self.bundle.sampler, self.cfg.seed)

    def loss(self, output: Any, targets: Sequence[torch.Tensor]) -> tuple[torch.Tensor, dict[str, float]]:
        return c3net_loss(output.float(), targets[0], self.cfg.presence_weight), {}

    def train_mode(self, model: torch.nn.Module) -> None:
        if self.cfg.presence_only:  # frozen layers stay in eval mode: batch norm keeps its statistics, no dropout
            head = list(model.presence_head.modules())  # type: ignore[union-attr]
            for m in model.modules():
                if m is not model and not any(m is x for x in head):
                    m.eval()
        if self.cfg.freeze_bn:
            for m in _batch_norms(model):
                m.eval()

    def validate(self, model: torch.nn.Module, device: torch.device) -> dict[str, float]:
        if self.val_set is None:
            return {}
        pred = predict_images(model, self.val_set.images, device,  # type: ignore[arg-type]
                              previous=self.val_set.previous)
        return validation_metrics(pred, self.val_set, self.cfg.presence_weight)

    def monitored(self, row: dict[str, Any]) -> float:
        return float(row.get("val_loss", row["train_loss"]))

    def metadata(self, model: torch.nn.Module, world: int) -> dict[str, Any]:
        assert self.bundle is not None, "prepare() first"
        return {"train": self.cfg.summary(),
                "machine": f"{platform.machine()} {platform.processor() or ''} {os.cpu_count()} cpus".strip(),
                "world_size": world, "cutouts": self.bundle.cutouts, "plates": self.bundle.plates}

    def write_history(self, out: Path, history: Sequence[dict[str, Any]]) -> None:
        write_history(out, history)


def fit_settings(cfg: TrainConfig) -> FitSettings:
    """The fit loop's settings of a C3Net run."""
    return FitSettings(
        out=cfg.out, epochs=cfg.epochs, batch=cfg.batch, lr=cfg.lr, seed=cfg.seed,
        epoch_samples=cfg.samples_per_epoch, max_steps=cfg.max_steps, workers=cfg.workers, resume=cfg.resume,
        device=cfg.device, distributed=True, bf16=cpu_has_bf16() if cfg.bf16 is None else cfg.bf16,
        ema=cfg.ema, progress=cfg.progress,
    )


def train(cfg: TrainConfig, *, after_epoch: Callable[[int], None] | None = None) -> dict[str, Any]:
    """Run the training described by ``cfg``; returns the final summary (best loss, epochs, wall time).

    The summary is empty on the processes other than the first, and when a resumed run had nothing left to do.
    """
    result = fit(C3NetTask(cfg), fit_settings(cfg), after_epoch=after_epoch)
    if not result.is_main or result.epochs_run == 0:
        return {}
    return {"best_loss": result.best_metric, "epochs": result.history[-1]["epoch"], "wall_s": result.wall_s,
            "last": result.history[-1]}
