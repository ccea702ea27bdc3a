"""The one fit loop that trains every network here (C3Net, the PDN), single process or DDP under ``torchrun``.

What differs per network is a :class:`FitTask` (its data, network, optimizer, schedule, loss and
validation); what a run is is :class:`FitSettings`. :func:`fit` does the rest the same way for all:

* seed torch and numpy, let the task read its data, build the network, the optimizer and the schedule
  (:mod:`uav_lab.training.schedules`: per step, or on a plateau of the monitored value), optionally an
  exponential moving average of the weights (validation and ``best.pt`` use the averaged weights);
* per epoch: batches of the task's dataset, item ``g`` of epoch ``e`` at index ``e * epoch_samples + k``
  (:class:`EpochSampler`), so the data depend neither on the number of loader workers nor on resuming;
  bf16 autocast on CPU for the forward pass where asked (validation stays fp32), an optional gradient
  norm clip, then validation on the main process;
* every epoch writes ``last.pt`` (weights + :class:`~uav_lab.training.checkpoint.TrainingState`),
  ``last_ema.pt`` with an EMA, ``best.pt`` when the monitored value improved (strictly) and the task's
  history files, all in the one checkpoint format (:mod:`uav_tracker.model.checkpoint`);
* ``resume``: continue from ``out/last.pt`` (any format written so far) at the epoch after the one it
  holds, with its optimizer, schedule, EMA, best value, history and torch RNG state; a resumed run ends
  with the weights an uninterrupted one would have (``tests/uav_lab/training/test_fit.py``).
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
from torch.utils.data import DataLoader, Dataset, Sampler

from uav_lab.training.checkpoint import TrainingState
from uav_lab.training.schedules import Schedule, StepSchedule, ema_avg_fn
from uav_tracker.errors import ConfigError, ModelError
from uav_tracker.model.checkpoint import cpu_state, read_checkpoint, write_checkpoint
from uav_tracker.model.network import count_macs, parameter_count

log = logging.getLogger(__name__)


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


@dataclass(frozen=True, kw_only=True)
class FitSettings:
    """How long and where one run trains, and what it keeps; each network's config fills it from its CLI flags."""

    out: Path
    epochs: int
    batch: int
    lr: float
    """The optimizer's learning rate (a step schedule's ``lr0``)."""
    seed: int
    epoch_samples: int
    """Dataset indices per epoch (split over the processes): an epoch is ``ceil(epoch_samples / world / batch)``
    steps, or ``max_steps`` if fewer."""
    max_steps: int | None = None
    workers: int = 1
    resume: bool = False
    device: str = "cpu"
    distributed: bool = False
    """Data-parallel when ``torchrun`` set ``WORLD_SIZE`` > 1 (else the run ignores it)."""
    bf16: bool = False
    """bf16 autocast for the CPU forward pass of the training step."""
    clip_grad_norm: float | None = None
    ema: float | None = None
    """Decay of an exponential moving average of the weights and batch-norm statistics, or None."""
    progress: bool = True
    progress_label: str = "epoch"
    progress_leave: bool = True

    def __post_init__(self) -> None:
        for name in ("epochs", "batch", "epoch_samples"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)}")


class FitTask(ABC):
    """What one network brings to :func:`fit`: its data, network, optimizer, schedule, loss and validation."""

    kind: str
    """The checkpoint ``kind`` (``"c3net"``, ``"pdn"``)."""
    monitor_mode: str = "min"
    """Whether a lower (``"min"``) or higher (``"max"``) :meth:`monitored` value is better."""

    @abstractmethod
    def prepare(self, is_main: bool) -> None:
        """Read the data (after seeding; validation data only where ``is_main``)."""

    @abstractmethod
    def build_model(self) -> torch.nn.Module:
        """A fresh network, the parameters that must not learn already ``requires_grad_(False)``."""

    @abstractmethod
    def model_config(self, model: torch.nn.Module) -> dict[str, Any]:
        """The architecture config saved with the weights (rebuilds the network)."""

    def same_network(self, saved: dict[str, Any], model: torch.nn.Module) -> bool:
        """Whether a checkpoint's architecture config ``saved`` is ``model``'s (any format's spelling of it)."""
        return self.full_config(saved) == self.model_config(model)

    def full_config(self, saved: dict[str, Any]) -> dict[str, Any]:
        """A checkpoint's architecture config with the defaults of keys it predates filled in (by default as saved)."""
        return saved

    def initialise(self, model: torch.nn.Module) -> None:
        """Weights to start from on a fresh start (not on a resume); by default the random initialisation."""
        return

    @abstractmethod
    def optimizer(self, params: list[torch.nn.Parameter]) -> torch.optim.Optimizer:
        """The optimizer over the trainable ``params``."""

    @abstractmethod
    def schedule(self, steps_per_epoch: int) -> Schedule:
        """The learning-rate schedule of a run of ``steps_per_epoch``-step epochs."""

    @abstractmethod
    def dataset(self) -> Dataset:
        """Item ``g`` (any index) -> a tuple ``(input, *targets)`` of tensors."""

    @abstractmethod
    def loss(self, output: Any, targets: Sequence[torch.Tensor]) -> tuple[torch.Tensor, dict[str, float]]:
        """The loss to minimise and named parts of it to log (``train_<name>``, means over the epoch)."""

    def train_mode(self, model: torch.nn.Module) -> None:
        """Called after ``model.train()`` every epoch: put the layers that must stay as they are in eval mode."""
        return

    @abstractmethod
    def validate(self, model: torch.nn.Module, device: torch.device) -> dict[str, float]:
        """Validation metrics (``val_*``) of ``model`` (the EMA weights with an EMA); ``{}`` without validation."""

    @abstractmethod
    def monitored(self, row: dict[str, Any]) -> float:
        """The value ``best.pt`` is chosen by (and a plateau schedule watches) from an epoch's history row."""

    def metadata(self, model: torch.nn.Module, world: int) -> dict[str, Any]:
        """What every checkpoint's metadata says about the run beside the epoch and its metrics."""
        return {}

    def describe(self, row: dict[str, Any]) -> str:
        """An epoch's history row for the log."""
        return str({k: round(v, 4) for k, v in row.items() if isinstance(v, float)})

    def write_history(self, out: Path, history: Sequence[dict[str, Any]]) -> None:
        """The per-epoch history files in ``out`` (by default ``history.json``)."""
        (out / "history.json").write_text(json.dumps(list(history), indent=1))


@dataclass(frozen=True)
class FitResult:
    """What a run did: its history (resumed epochs included), the best monitored value, the wall time."""

    history: list[dict[str, Any]]
    best_metric: float
    wall_s: float
    epochs_run: int
    """Epochs this call trained (0 when a resumed run had nothing left to do)."""
    is_main: bool


def _dist_info() -> tuple[int, int, int]:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local = int(os.environ.get("LOCAL_RANK", "0"))
    return rank, world, local


def _device(settings: FitSettings, distributed: bool, local_rank: int) -> torch.device:
    if settings.device.startswith("cuda"):
        if not torch.cuda.is_available():
            raise ConfigError("--device cuda given but no CUDA device is available")
        return torch.device("cuda", local_rank) if distributed else torch.device(settings.device)
    return torch.device("cpu")


def fit(task: FitTask, settings: FitSettings, *, after_epoch: Callable[[int], None] | None = None) -> FitResult:
    """Train ``task``'s network as ``settings`` say; ``after_epoch(epoch)`` (1-based) runs after each epoch's files."""
    rank, world, local_rank = _dist_info() if settings.distributed else (0, 1, 0)
    distributed = world > 1
    device = _device(settings, distributed, local_rank)
    if distributed and not dist.is_initialized():
        dist.init_process_group(backend="nccl" if device.type == "cuda" else "gloo")
    is_main = rank == 0
    torch.manual_seed(settings.seed)
    np.random.seed(settings.seed)
    out = Path(settings.out)
    if is_main:
        out.mkdir(parents=True, exist_ok=True)
    t_load = time.perf_counter()
    task.prepare(is_main)
    log.info("data ready in %.1f s", time.perf_counter() - t_load)

    model = task.build_model().to(device)
    optimizer = task.optimizer([p for p in model.parameters() if p.requires_grad])
    steps_per_epoch = math.ceil(settings.epoch_samples / max(1, world) / settings.batch)
    if settings.max_steps is not None:
        steps_per_epoch = min(steps_per_epoch, settings.max_steps)
    schedule = task.schedule(steps_per_epoch)
    scheduler = schedule.build(optimizer)
    ema = None
    if settings.ema is not None:
        from torch.optim.swa_utils import AveragedModel

        # its first update copies the weights as they are then (after --init or the first step), a resume loads it
        ema = AveragedModel(model, avg_fn=ema_avg_fn(settings.ema), use_buffers=True)
    better = (lambda a, b: a < b) if task.monitor_mode == "min" else (lambda a, b: a > b)
    history: list[dict[str, Any]] = []
    start_epoch, wall_before = 0, 0.0
    best = math.inf if task.monitor_mode == "min" else -math.inf
    last_path, best_path = out / "last.pt", out / "best.pt"
    if settings.resume and last_path.is_file():
        state = _resume(task, last_path, model, optimizer, scheduler, schedule, ema, steps_per_epoch, settings, best)
        start_epoch, history, best, wall_before = state.epoch + 1, list(state.history), state.best_metric, state.wall_s
        log.info("resumed from %s at epoch %d", last_path, start_epoch + 1)
    else:
        if settings.resume:
            log.warning("--resume: %s not found, starting fresh", last_path)
        task.initialise(model)

    net: torch.nn.Module = model
    if distributed:
        ids = [device.index] if device.type == "cuda" else None
        net = torch.nn.parallel.DistributedDataParallel(model, device_ids=ids)
    sampler = EpochSampler(settings.epoch_samples, rank, world)
    loader = DataLoader(task.dataset(), batch_size=settings.batch, sampler=sampler, num_workers=settings.workers,
                        persistent_workers=settings.workers > 0, drop_last=False)
    use_bf16 = device.type == "cpu" and settings.bf16
    log.info("training step precision: %s", "bf16 autocast" if use_bf16 else "fp32")
    meta_base = {**task.metadata(model, world), "parameters": parameter_count(model),
                 "macs": count_macs(model, tuple(task.model_config(model)["input_size"])),
                 "torch": str(torch.__version__)}
    log.info("%s: %d parameters, %.1f M MACs", task.kind, meta_base["parameters"], meta_base["macs"] / 1e6)
    t0 = time.perf_counter()
    for epoch in range(start_epoch, settings.epochs):
        sampler.set_epoch(epoch)
        net.train()
        task.train_mode(model)
        t_ep = time.perf_counter()
        losses: list[float] = []
        parts: dict[str, list[float]] = {}
        it: Any = loader
        bar = None
        if is_main and settings.progress:
            from tqdm import tqdm

            bar = tqdm(loader, total=steps_per_epoch, desc=f"{settings.progress_label} {epoch + 1}/{settings.epochs}",
                       leave=settings.progress_leave, dynamic_ncols=True)
            it = bar
        for step, batch in enumerate(it):
            if step >= steps_per_epoch:
                break
            x, *targets = (t.to(device, non_blocking=True) for t in batch)
            with torch.autocast(device_type="cpu", dtype=torch.bfloat16, enabled=use_bf16):
                output = net(x)
            loss, named = task.loss(output, targets)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if settings.clip_grad_norm is not None:
                torch.nn.utils.clip_grad_norm_(model.parameters(), settings.clip_grad_norm)
            optimizer.step()
            if ema is not None:
                ema.update_parameters(model)
            if isinstance(schedule, StepSchedule):
                scheduler.step()
            losses.append(float(loss.detach()))
            for k, v in named.items():
                parts.setdefault(k, []).append(v)
            if bar is not None:
                bar.set_postfix(loss=f"{np.mean(losses[-50:]):.4f}", lr=f"{optimizer.param_groups[0]['lr']:.1e}")
        train_loss = float(np.mean(losses)) if losses else math.nan
        if distributed:
            t = torch.tensor([train_loss], dtype=torch.float64)
            dist.all_reduce(t)
            train_loss = float(t.item()) / world
        judged = model if ema is None else ema.module  # the weights validation, best.pt and export use
        metrics = task.validate(judged, device) if is_main else {}
        lr = optimizer.param_groups[0]["lr"]
        row: dict[str, Any] = {"epoch": epoch + 1, "train_loss": train_loss,
                               **{f"train_{k}": float(np.mean(v)) for k, v in parts.items()}, **metrics, "lr": lr}
        value = task.monitored(row)
        if distributed:
            t = torch.tensor([value], dtype=torch.float64)
            dist.broadcast(t, src=0)
            value = float(t.item())
        if not isinstance(schedule, StepSchedule):
            scheduler.step(value)
        row["epoch_s"] = time.perf_counter() - t_ep
        history.append(row)
        if bar is not None:
            bar.set_postfix(loss=f"{train_loss:.4f}", val=f"{value:.4f}")
            bar.close()
        if is_main:
            wall = wall_before + time.perf_counter() - t0
            improved = better(value, best)
            best = value if improved else best
            meta = {**meta_base, "epoch": epoch + 1, "metrics": row, "wall_s": wall}
            state = TrainingState(epoch=epoch, optimizer=optimizer.state_dict(), scheduler=scheduler.state_dict(),
                                  best_metric=best, history=history, wall_s=wall,
                                  ema=None if ema is None else ema.state_dict(), torch_rng=torch.get_rng_state())
            config = task.model_config(model)
            write_checkpoint(last_path, kind=task.kind, config=config, state_dict=cpu_state(model), metadata=meta,
                             training=state.to_dict())
            judged_meta = {**meta, "ema": settings.ema}
            if ema is not None:
                write_checkpoint(out / "last_ema.pt", kind=task.kind, config=config, state_dict=cpu_state(judged),
                                 metadata=judged_meta)
            if improved:
                write_checkpoint(best_path, kind=task.kind, config=config, state_dict=cpu_state(judged),
                                 metadata=judged_meta)
            task.write_history(out, history)
            log.info("epoch %d: %s%s", epoch + 1, task.describe(row), " (best)" if improved else "")
        if distributed:
            dist.barrier()
        if after_epoch is not None:
            after_epoch(epoch + 1)
    if distributed:
        dist.destroy_process_group()
    return FitResult(history=history, best_metric=best, wall_s=wall_before + time.perf_counter() - t0,
                     epochs_run=max(0, settings.epochs - start_epoch), is_main=is_main)


def _resume(task: FitTask, path: Path, model: torch.nn.Module, optimizer: torch.optim.Optimizer, scheduler: Any,
            schedule: Schedule, ema: Any, steps_per_epoch: int, settings: FitSettings,
            default_best: float) -> TrainingState:
    """Load ``path`` (a ``last.pt`` of any format) into the run; ModelError / ConfigError naming it when it cannot."""
    ck = read_checkpoint(path)
    if ck.kind != task.kind:
        raise ConfigError(f"--resume: {path} holds a {ck.kind} run, not a {task.kind} one")
    state = TrainingState.from_checkpoint(ck, path, default_best)
    if not task.same_network(ck.config, model):
        ours, saved = task.model_config(model), task.full_config(ck.config)
        diff = sorted(k for k in set(saved) | set(ours) if saved.get(k) != ours.get(k))
        raise ConfigError(f"--resume: {path} was trained with another network ({', '.join(diff) or 'config'} "
                          "differ)")
    try:
        model.load_state_dict(ck.state_dict)
        optimizer.load_state_dict(state.optimizer)
        if ema is not None and state.ema is not None:
            ema.load_state_dict(state.ema)
    except (RuntimeError, ValueError, KeyError) as e:
        raise ModelError(f"{path}: damaged checkpoint, its weights or optimizer state do not fit the network "
                         f"({type(e).__name__}: {e})") from e
    schedule.resume(scheduler, optimizer, state.scheduler, (state.epoch + 1) * steps_per_epoch, settings.lr)
    if state.torch_rng is not None:
        torch.set_rng_state(state.torch_rng)
    return state
