"""The C3Net training loop (the paper's recipe), single process or DDP under ``torchrun``.

Euclidean loss (mean over the batch of the per-sample L2 distance), Adam at 1e-3, learning rate
halved on a validation plateau (or ``schedule="cosine"``: one cosine decay over the whole run after a
short linear warm-up), optionally an exponential moving average of the weights (``ema``: validation,
``best.pt`` and the exported model use the averaged weights), balanced batches drawn on the fly by
:class:`WindowSampler`,
bf16 autocast on CPU for the training step (validation and export stay fp32). Every epoch writes
``last.pt`` (with the optimizer state, for ``--resume``), ``best.pt`` (lowest validation loss),
``history.json``/``history.csv`` and ``curves.png`` into the output folder.

Determinism: sample ``g`` of the run is drawn from ``numpy.random.default_rng([seed, g])``, so the
data do not depend on the number of loader workers or on resuming.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import os
import platform
import time
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
from torch.utils.data import DataLoader, Dataset, Sampler

from uav_lab.training.data import VAL_CATEGORY_WEIGHTS, DataSpec, SamplerConfig, WindowSampler, build_sampler
from uav_tracker.errors import ConfigError
from uav_tracker.model.checkpoint import load_checkpoint, save_checkpoint
from uav_tracker.model.config import C3NetConfig
from uav_tracker.model.network import C3Net, count_macs, parameter_count
from uav_tracker.model.preprocess import preprocess

log = logging.getLogger(__name__)

VAL_SEED_OFFSET = 1_000_000_007
SCHEDULES = ("plateau", "cosine")


def ema_decay(decay: float, n_averaged: int) -> float:
    """The average's decay after ``n_averaged`` updates: ramped up as ``(1 + n) / (10 + n)`` to ``decay``.

    Without the ramp the first thousand steps' average is dominated by the initial weights and batch-norm
    statistics (a running variance of 1 where the trained one is 0.01), and validation judges a broken network.
    """
    return min(decay, (1.0 + n_averaged) / (10.0 + n_averaged))


def ema_avg_fn(decay: float) -> Any:
    """``AveragedModel``'s ``avg_fn`` for an exponential moving average with :func:`ema_decay`'s ramp."""

    def avg(averaged: torch.Tensor, current: torch.Tensor, num_averaged: torch.Tensor | int) -> torch.Tensor:
        d = ema_decay(decay, int(num_averaged))
        return averaged * d + current * (1.0 - d)

    return avg


def cosine_factor(step: int, total: int, warmup: int, floor: float = 0.01) -> float:
    """The learning-rate multiplier at ``step`` of ``total``: linear warm-up to 1, then cosine down to ``floor``."""
    if warmup > 0 and step < warmup:
        return (step + 1) / warmup
    t = min(1.0, (step - warmup) / max(1, total - warmup))
    return floor + (1.0 - floor) * 0.5 * (1.0 + math.cos(math.pi * t))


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
        return torch.from_numpy(preprocess(s.image)[0]), torch.from_numpy(target)


class EpochSampler(Sampler[int]):
    """Indices ``epoch * n + k`` for ``k`` in this rank's shard (``k = rank, rank + world, ...``)."""

    def __init__(self, n: int, rank: int = 0, world: int = 1) -> None:
        self.n, self.rank, self.world, self.epoch = n, rank, world, 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __iter__(self) -> Iterator[int]:
        base = self.epoch * self.n
        return iter(range(base + self.rank, base + self.n, self.world))

    def __len__(self) -> int:
        return len(range(self.rank, self.n, self.world))


@dataclass
class ValSet:
    """Fixed validation windows (BGR uint8), labels and whether each has a visible target."""

    images: np.ndarray
    labels: np.ndarray
    empty: np.ndarray


def build_val_set(sampler: WindowSampler, n: int, seed: int) -> ValSet:
    """Draw ``n`` fixed windows (no augmentation) from ``sampler``."""
    imgs, labels, empty = [], [], []
    for i in range(n):
        s = sampler(np.random.default_rng([seed, VAL_SEED_OFFSET + i]))
        imgs.append(s.image)
        labels.append(s.label)
        empty.append(s.category == "empty")
    return ValSet(np.stack(imgs), np.stack(labels).astype(np.float32), np.asarray(empty, bool))


@torch.no_grad()
def predict_images(model: C3Net, images: np.ndarray, device: torch.device, batch: int = 64) -> np.ndarray:
    """fp32 predictions ``Nx2`` for BGR uint8 images ``NxHxWx3``."""
    model.eval()
    out = []
    for i in range(0, len(images), batch):
        x = np.concatenate([preprocess(im) for im in images[i : i + batch]])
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


def _dist_info() -> tuple[int, int, int]:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local = int(os.environ.get("LOCAL_RANK", "0"))
    return rank, world, local


def train(cfg: TrainConfig) -> dict[str, Any]:
    """Run the training described by ``cfg``; returns the final summary (best epoch, metrics, wall time)."""
    rank, world, local_rank = _dist_info()
    distributed = world > 1
    if cfg.device.startswith("cuda"):
        if not torch.cuda.is_available():
            raise ConfigError("--device cuda given but no CUDA device is available")
        device = torch.device("cuda", local_rank) if distributed else torch.device(cfg.device)
    else:
        device = torch.device("cpu")
    if distributed and not dist.is_initialized():
        dist.init_process_group(backend="nccl" if device.type == "cuda" else "gloo")
    is_main = rank == 0
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    out = Path(cfg.out)
    if is_main:
        out.mkdir(parents=True, exist_ok=True)

    t_load = time.perf_counter()
    bundle = build_sampler(cfg.data, config=cfg.sampler, copy_paste=cfg.copy_paste, extra_plates=cfg.plates)
    val_set = None
    if is_main and cfg.val and cfg.val_samples > 0:
        val_cfg = replace(cfg.sampler, augment=False, paste_fraction=0.0, category_weights=VAL_CATEGORY_WEIGHTS)
        vb = build_sampler(cfg.val, config=val_cfg, copy_paste=False)
        val_set = build_val_set(vb.sampler, cfg.val_samples, cfg.seed)
    log.info("data ready in %.1f s", time.perf_counter() - t_load)

    model = C3Net(cfg.model).to(device)
    if cfg.presence_only:
        for name, p in model.named_parameters():
            p.requires_grad_(name.startswith("presence_head."))
    if cfg.freeze_bn:
        for m in _batch_norms(model):
            for p in m.parameters():
                p.requires_grad_(False)
    optimizer = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=cfg.lr)
    steps_per_epoch = math.ceil(cfg.samples_per_epoch / max(1, world) / cfg.batch)
    if cfg.max_steps is not None:
        steps_per_epoch = min(steps_per_epoch, cfg.max_steps)
    scheduler: Any
    if cfg.schedule == "cosine":
        total, warm = steps_per_epoch * cfg.epochs, round(steps_per_epoch * cfg.warmup_epochs)
        scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda k: cosine_factor(k, total, warm))
    else:
        scheduler = torch.optim.lr_scheduler.ReduceLROnPlateau(optimizer, factor=0.5, patience=cfg.plateau_patience)
    ema = None
    if cfg.ema is not None:
        from torch.optim.swa_utils import AveragedModel

        # its first update copies the weights as they are then (after --init or the first step), a resume loads it
        ema = AveragedModel(model, avg_fn=ema_avg_fn(cfg.ema), use_buffers=True)
    history: list[dict[str, Any]] = []
    start_epoch, best_loss, wall_before = 0, math.inf, 0.0
    last_path, best_path = out / "last.pt", out / "best.pt"
    if cfg.resume and last_path.is_file():
        ck = load_checkpoint(last_path, with_training=True)
        model.load_state_dict(ck.model.state_dict())
        tr = ck.training or {}
        optimizer.load_state_dict(tr["optimizer"])
        scheduler.load_state_dict(tr["scheduler"])
        start_epoch = int(tr["epoch"]) + 1
        history = list(tr.get("history", []))
        best_loss = float(tr.get("best_loss", math.inf))
        wall_before = float(tr.get("wall_s", 0.0))
        if "torch_rng" in tr:
            torch.set_rng_state(tr["torch_rng"])
        if ema is not None and "ema" in tr:
            ema.load_state_dict(tr["ema"])
        log.info("resumed from %s at epoch %d", last_path, start_epoch + 1)
    elif cfg.resume:
        log.warning("--resume: %s not found, starting fresh", last_path)
    if cfg.init is not None and start_epoch == 0:
        init_state = load_checkpoint(cfg.init).model.state_dict()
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

    net: torch.nn.Module = model
    if distributed:
        ids = [device.index] if device.type == "cuda" else None
        net = torch.nn.parallel.DistributedDataParallel(model, device_ids=ids)

    sampler = EpochSampler(cfg.samples_per_epoch, rank, world)
    loader = DataLoader(
        WindowDataset(bundle.sampler, cfg.seed), batch_size=cfg.batch, sampler=sampler, num_workers=cfg.workers,
        persistent_workers=cfg.workers > 0, drop_last=False,
    )
    use_bf16 = device.type == "cpu" and (cpu_has_bf16() if cfg.bf16 is None else cfg.bf16)
    log.info("training step precision: %s", "bf16 autocast" if use_bf16 else "fp32")
    meta_base = {
        "train": cfg.summary(),
        "parameters": parameter_count(model),
        "macs": count_macs(model, cfg.model.input_size),
        "machine": f"{platform.machine()} {platform.processor() or ''} {os.cpu_count()} cpus".strip(),
        "torch": str(torch.__version__),
        "world_size": world,
        "cutouts": bundle.cutouts,
        "plates": bundle.plates,
    }
    t0 = time.perf_counter()
    summary: dict[str, Any] = {}
    for epoch in range(start_epoch, cfg.epochs):
        sampler.set_epoch(epoch)
        net.train()
        if cfg.presence_only:  # frozen layers stay in eval mode: batch norm keeps its statistics, no dropout
            for m in model.modules():
                if m is not model and not any(m is x for x in model.presence_head.modules()):  # type: ignore[union-attr]
                    m.eval()
        if cfg.freeze_bn:
            for m in _batch_norms(model):
                m.eval()
        t_ep = time.perf_counter()
        losses = []
        it = loader
        bar = None
        if is_main and cfg.progress:
            from tqdm import tqdm

            bar = tqdm(loader, desc=f"epoch {epoch + 1}/{cfg.epochs}", leave=True, dynamic_ncols=True)
            it = bar
        for step, (x, y) in enumerate(it):
            if cfg.max_steps is not None and step >= cfg.max_steps:
                break
            x, y = x.to(device, non_blocking=True), y.to(device, non_blocking=True)
            with torch.autocast(device_type="cpu", dtype=torch.bfloat16, enabled=use_bf16):
                pred = net(x)
            loss = c3net_loss(pred.float(), y, cfg.presence_weight)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            if ema is not None:
                ema.update_parameters(model)
            if cfg.schedule == "cosine":
                scheduler.step()
            losses.append(float(loss.detach()))
            if bar is not None:
                bar.set_postfix(loss=f"{np.mean(losses[-50:]):.4f}", lr=f"{optimizer.param_groups[0]['lr']:.1e}")
        train_loss = float(np.mean(losses)) if losses else math.nan
        if distributed:
            t = torch.tensor([train_loss], dtype=torch.float64)
            dist.all_reduce(t)
            train_loss = float(t.item()) / world
        metrics: dict[str, float] = {}
        judged = model if ema is None else ema.module  # the weights validation, best.pt and export use
        if is_main and val_set is not None:
            metrics = validation_metrics(predict_images(judged, val_set.images, device), val_set, cfg.presence_weight)
        val_loss = metrics.get("val_loss", train_loss)
        if distributed:
            t = torch.tensor([val_loss], dtype=torch.float64)
            dist.broadcast(t, src=0)
            val_loss = float(t.item())
        lr = optimizer.param_groups[0]["lr"]
        if cfg.schedule == "plateau":
            scheduler.step(val_loss)
        row = {"epoch": epoch + 1, "train_loss": train_loss, **metrics, "lr": lr,
               "epoch_s": time.perf_counter() - t_ep}
        history.append(row)
        if bar is not None:
            bar.set_postfix(loss=f"{train_loss:.4f}", val=f"{val_loss:.4f}")
            bar.close()
        if is_main:
            wall = wall_before + time.perf_counter() - t0
            improved = val_loss < best_loss
            best_loss = min(best_loss, val_loss)
            meta = {**meta_base, "epoch": epoch + 1, "metrics": row, "wall_s": wall}
            training = {
                "optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(), "epoch": epoch,
                "history": history, "best_loss": best_loss, "wall_s": wall, "torch_rng": torch.get_rng_state(),
            }
            if ema is not None:
                training["ema"] = ema.state_dict()
            save_checkpoint(last_path, model, metadata=meta, training=training)
            if ema is not None:
                save_checkpoint(out / "last_ema.pt", judged, metadata={**meta, "ema": cfg.ema})
            if improved:
                save_checkpoint(best_path, judged, metadata={**meta, "ema": cfg.ema})
            write_history(out, history)
            log.info("epoch %d: %s%s", epoch + 1, {k: round(v, 4) for k, v in row.items() if isinstance(v, float)},
                     " (best)" if improved else "")
            summary = {"best_loss": best_loss, "epochs": epoch + 1, "wall_s": wall, "last": row}
        if distributed:
            dist.barrier()
    if distributed:
        dist.destroy_process_group()
    return summary


def write_history(out: Path, history: Sequence[dict[str, Any]]) -> None:
    """``history.json``, ``history.csv`` and ``curves.png`` (train/val loss, errors, lr) in ``out``."""
    (out / "history.json").write_text(json.dumps(list(history), indent=1))
    keys: list[str] = []
    for row in history:
        keys += [k for k in row if k not in keys]
    with (out / "history.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(history)
    plot_curves(history, out / "curves.png")


def plot_curves(history: Sequence[dict[str, Any]], path: Path) -> None:
    """Learning curves PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = [r["epoch"] for r in history]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    axes[0].plot(ep, [r["train_loss"] for r in history], "o-", label="train")
    if any("val_loss" in r for r in history):
        axes[0].plot(ep, [r.get("val_loss", np.nan) for r in history], "o-", label="validation")
    axes[0].set_title("Euclidean loss")
    axes[0].legend()
    for k in ("val_mean_x", "val_mean_y", "val_empty_max_abs"):
        if any(k in r for r in history):
            axes[1].plot(ep, [r.get(k, np.nan) for r in history], "o-", label=k.removeprefix("val_"))
    axes[1].set_title("validation error")
    axes[1].legend()
    axes[2].semilogy(ep, [r["lr"] for r in history], "o-")
    axes[2].set_title("learning rate")
    for a in axes:
        a.set_xlabel("epoch")
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
