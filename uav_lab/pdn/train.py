"""Training the PDN on the same windows and split as C3Net (``uav-tracker train-pdn``).

The windows come from :class:`uav_lab.training.data.WindowSampler` (the same sources, clean-plate
empties, copy-paste and photometric augmentation as C3Net), with every visible person's box.
AdamW, warm-up + cosine decay, batch 32, fp32. Every epoch writes ``last.pt`` (optimizer state, for
``--resume``), ``best.pt`` (highest validation AP@0.5), ``history.json`` and, at the end,
``pdn.onnx`` exported from the best weights. Sample ``g`` is drawn from ``default_rng([seed, g])``
as for C3Net, so the data do not depend on resuming.
"""

from __future__ import annotations

import json
import logging
import math
import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from uav_lab.pdn.average_precision import ApResult, average_precision
from uav_lab.pdn.network import Pdn, PdnConfig, PdnExport
from uav_lab.pdn.targets import encode, pdn_loss
from uav_lab.training.data import DataSpec, SamplerConfig, WindowSampler, build_sampler
from uav_lab.training.train import EpochSampler
from uav_tracker.errors import ConfigError
from uav_tracker.model.network import count_macs, parameter_count
from uav_tracker.model.preprocess import preprocess
from uav_tracker.perception.pdn import OUTPUTS, decode

log = logging.getLogger(__name__)

VAL_SEED_OFFSET = 2_000_000_011


@dataclass(frozen=True, kw_only=True)
class PdnTrainConfig:
    """A PDN training run; saved into the checkpoints."""

    data: tuple[DataSpec, ...]
    val: tuple[DataSpec, ...] = ()
    plates: tuple[DataSpec, ...] = ()
    out: Path = Path("runs/pdn")
    epochs: int = 20
    batch: int = 32
    lr: float = 2e-3
    seed: int = 0
    samples_per_epoch: int = 3200
    val_samples: int = 300
    workers: int = 1
    threads: int | None = None
    resume: bool = False
    max_steps: int | None = None
    model: PdnConfig = field(default_factory=PdnConfig)
    sampler: SamplerConfig = field(default_factory=lambda: SamplerConfig(category_weights=(0.2, 0.35, 0.45)))
    progress: bool = True

    def __post_init__(self) -> None:
        if not self.data:
            raise ConfigError("train-pdn needs at least one --data source")
        for name in ("epochs", "batch", "samples_per_epoch"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)}")
        if any(s.kind == "dataset" for s in self.data):
            raise ConfigError("train-pdn needs scene sources with boxes (MOT folders, synthetic); dataset "
                              "folders hold labels only")

    def summary(self) -> dict[str, Any]:
        return {"data": [s.name for s in self.data], "val": [s.name for s in self.val],
                "plates": [s.name for s in self.plates], "epochs": self.epochs, "batch": self.batch, "lr": self.lr,
                "seed": self.seed, "samples_per_epoch": self.samples_per_epoch, "val_samples": self.val_samples}


class BoxWindowDataset(Dataset):
    """Item ``g``: a window from ``default_rng([seed, g])`` with its encoded targets."""

    def __init__(self, sampler: WindowSampler, seed: int, grid_wh: tuple[int, int]) -> None:
        self.sampler, self.seed, self.grid_wh = sampler, seed, grid_wh

    def __len__(self) -> int:
        return 2**62

    def __getitem__(self, g: int) -> tuple[torch.Tensor, ...]:
        s = self.sampler(np.random.default_rng([self.seed, int(g)]))
        heat, size, off, mask = encode(s.boxes, self.grid_wh)
        return (torch.from_numpy(preprocess(s.image)[0]), torch.from_numpy(heat), torch.from_numpy(size),
                torch.from_numpy(off), torch.from_numpy(mask))


@dataclass
class BoxWindows:
    """Fixed labelled windows (BGR uint8) and their visible people's boxes."""

    images: np.ndarray
    boxes: list[np.ndarray]


def draw_windows(sampler: WindowSampler, n: int, seed: int) -> BoxWindows:
    """``n`` fixed windows of ``sampler`` (give it an ``augment=False`` config for evaluation)."""
    imgs, boxes = [], []
    for i in range(n):
        s = sampler(np.random.default_rng([seed, VAL_SEED_OFFSET + i]))
        imgs.append(s.image)
        boxes.append(s.boxes)
    return BoxWindows(np.stack(imgs), boxes)


def eval_sampler_config(base: SamplerConfig | None = None) -> SamplerConfig:
    """Windows as the camera sees them: no augmentation, no copy-paste, a fixed category mix."""
    return replace(base or SamplerConfig(), augment=False, paste_fraction=0.0, category_weights=(0.2, 0.4, 0.4))


@torch.no_grad()
def evaluate_ap(model: Pdn, windows: BoxWindows, score_threshold: float = 0.05) -> ApResult:
    """AP of the torch model on ``windows`` (decoded exactly like the ONNX detector, before NMS)."""
    model.eval()
    export = PdnExport(model).eval()
    dets, scores = [], []
    for i in range(0, len(windows.images), 64):
        x = torch.from_numpy(np.concatenate([preprocess(im) for im in windows.images[i : i + 64]]))
        peaks, size, off = (t.numpy() for t in export(x))
        for k in range(len(peaks)):
            b, s = decode(peaks[k], size[k], off[k], score_threshold)
            dets.append(b)
            scores.append(s)
    return average_precision(windows.boxes, dets, scores)


def export_onnx(model: Pdn, path: Path) -> None:
    """``path`` <- the ONNX graph of :class:`PdnExport` (opset 17, dynamic batch, input ``image``)."""
    model.eval()
    w, h = model.config.input_size
    path.parent.mkdir(parents=True, exist_ok=True)
    axes = {"image": {0: "batch"}} | {o: {0: "batch"} for o in OUTPUTS}
    torch.onnx.export(PdnExport(model).eval(), (torch.zeros(1, 3, h, w),), str(path), input_names=["image"],
                      output_names=list(OUTPUTS), opset_version=17, dynamic_axes=axes, do_constant_folding=True,
                      dynamo=False)


def save(path: Path, model: Pdn, meta: dict[str, Any], training: dict[str, Any] | None = None) -> None:
    """Weights + config + metadata (+ optimizer state for ``last.pt``), written atomically."""
    tmp = path.with_suffix(".tmp")
    torch.save({"kind": "pdn", "config": model.config.to_dict(), "state_dict": model.state_dict(), "meta": meta,
                "training": training}, tmp)
    tmp.replace(path)


def load(path: Path) -> tuple[Pdn, dict[str, Any]]:
    """A PDN and its checkpoint dict from ``path``."""
    ck = torch.load(path, map_location="cpu", weights_only=False)
    if ck.get("kind") != "pdn":
        raise ConfigError(f"{path}: not a PDN checkpoint")
    model = Pdn(PdnConfig.from_dict(ck["config"]))
    model.load_state_dict(ck["state_dict"])
    return model, ck


def _optimizer(model: Pdn, lr: float, total_steps: int) -> tuple[torch.optim.Optimizer, Any]:
    """AdamW with a 5 % linear warm-up, then cosine decay to 2 % of ``lr`` at ``total_steps``.

    The schedule is a function of the step only, so ``--resume`` with more ``--epochs`` stretches it.
    """
    optimizer = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=1e-4)
    warm = max(1, total_steps // 20)

    def factor(step: int) -> float:
        if step < warm:
            return (step + 1) / warm
        t = min(1.0, (step - warm) / max(1, total_steps - warm))
        return 0.02 + 0.98 * 0.5 * (1.0 + math.cos(math.pi * t))

    return optimizer, torch.optim.lr_scheduler.LambdaLR(optimizer, factor)


def train_pdn(cfg: PdnTrainConfig) -> dict[str, Any]:
    """Run the training; returns the summary (best epoch, its AP, wall time)."""
    if cfg.threads is not None:
        torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    t_load = time.perf_counter()
    bundle = build_sampler(cfg.data, config=cfg.sampler, extra_plates=cfg.plates)
    val = None
    if cfg.val and cfg.val_samples > 0:
        vb = build_sampler(cfg.val, config=eval_sampler_config(cfg.sampler), copy_paste=False)
        val = draw_windows(vb.sampler, cfg.val_samples, cfg.seed)
    log.info("data ready in %.1f s", time.perf_counter() - t_load)

    model = Pdn(cfg.model)
    steps_per_epoch = math.ceil(cfg.samples_per_epoch / cfg.batch)
    if cfg.max_steps is not None:
        steps_per_epoch = min(steps_per_epoch, cfg.max_steps)
    total_steps = cfg.epochs * steps_per_epoch
    optimizer, scheduler = _optimizer(model, cfg.lr, total_steps)
    history: list[dict[str, Any]] = []
    start_epoch, best_ap, wall_before = 0, -1.0, 0.0
    last_path, best_path = out / "last.pt", out / "best.pt"
    if cfg.resume and last_path.is_file():
        model, ck = load(last_path)
        tr = ck["training"]
        optimizer, scheduler = _optimizer(model, cfg.lr, total_steps)
        optimizer.load_state_dict(tr["optimizer"])
        start_epoch, history = int(tr["epoch"]) + 1, list(tr["history"])
        # the schedule is a function of the step: continue it at the steps done, whatever --epochs is now
        for group in optimizer.param_groups:
            group["initial_lr"] = cfg.lr
        scheduler.last_epoch = start_epoch * steps_per_epoch - 1
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "scheduler.step() before optimizer.step()": on purpose
            scheduler.step()
        best_ap, wall_before = float(tr["best_ap"]), float(tr["wall_s"])
        log.info("resumed from %s at epoch %d", last_path, start_epoch + 1)
    elif cfg.resume:
        log.warning("--resume: %s not found, starting fresh", last_path)

    meta_base = {"train": cfg.summary(), "parameters": parameter_count(model),
                 "macs": count_macs(model, cfg.model.input_size), "torch": str(torch.__version__)}
    log.info("PDN: %d parameters, %.1f M MACs", meta_base["parameters"], meta_base["macs"] / 1e6)
    ep_sampler = EpochSampler(steps_per_epoch * cfg.batch)
    loader = DataLoader(BoxWindowDataset(bundle.sampler, cfg.seed, cfg.model.grid_size), batch_size=cfg.batch,
                        sampler=ep_sampler, num_workers=cfg.workers, persistent_workers=cfg.workers > 0)
    t_start = time.perf_counter()
    for epoch in range(start_epoch, cfg.epochs):
        ep_sampler.set_epoch(epoch)
        model.train()
        sums: dict[str, float] = {"loss": 0.0, "heat": 0.0, "size": 0.0, "offset": 0.0}
        n = 0
        t_ep = time.perf_counter()
        it = loader
        if cfg.progress:
            from tqdm import tqdm

            it = tqdm(loader, total=steps_per_epoch, desc=f"pdn epoch {epoch + 1}/{cfg.epochs}", leave=False)
        for step, (x, heat, size, off, mask) in enumerate(it):
            if step >= steps_per_epoch:
                break
            loss, parts = pdn_loss(model(x), heat, size, off, mask)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            optimizer.step()
            scheduler.step()
            sums["loss"] += float(loss.detach())
            for k, v in parts.items():
                sums[k] += v
            n += 1
        row: dict[str, Any] = {"epoch": epoch + 1, "lr": optimizer.param_groups[0]["lr"],
                               **{f"train_{k}": v / max(n, 1) for k, v in sums.items()},
                               "epoch_s": time.perf_counter() - t_ep}
        if val is not None:
            row.update({f"val_{k}": v for k, v in evaluate_ap(model, val).to_dict().items()})
        history.append(row)
        wall = wall_before + time.perf_counter() - t_start
        score = row.get("val_ap50", -row["train_loss"])
        is_best = score > best_ap
        if is_best:
            best_ap = score
            save(best_path, model, {**meta_base, "epoch": epoch + 1, "metrics": row})
        save(last_path, model, {**meta_base, "epoch": epoch + 1, "metrics": row},
             {"optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(), "epoch": epoch,
              "history": history, "best_ap": best_ap, "wall_s": wall})
        (out / "history.json").write_text(json.dumps(history, indent=1))
        log.info("epoch %d: loss %.3f (heat %.3f size %.3f offset %.3f)%s %.0f s%s", epoch + 1, row["train_loss"],
                 row["train_heat"], row["train_size"], row["train_offset"],
                 f" val AP50 {row['val_ap50']:.3f} AP {row['val_ap']:.3f}" if "val_ap50" in row else "",
                 row["epoch_s"], " (best)" if is_best else "")
    best, ck = load(best_path)
    export_onnx(best, out / "pdn.onnx")
    summary = {"best_epoch": ck["meta"]["epoch"], "best": ck["meta"]["metrics"], "onnx": str(out / "pdn.onnx"),
               "wall_s": wall_before + time.perf_counter() - t_start, **meta_base}
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=str))
    return summary
