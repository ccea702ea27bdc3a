"""``uav-tracker train`` and ``uav-tracker evaluate``: train C3Net; still-image error tables."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

TRAIN_EPILOG = """examples:
  # the shipped model's recipe (S2L2 early frames + generator; S2L2 later frames for validation)
  uav-tracker train --data ../shared/data/PETS2009/S2L2@0:290 --data synthetic:1 \\
      --val ../shared/data/PETS2009/S2L2@300:360 --out runs/c3net --epochs 20 --seed 0
  uav-tracker train --data DATASET_DIR@train --val DATASET_DIR@val --out runs/ds --resume
  # aerial fine-tune: the generated aerial world beside the pole-camera sources (see models/MODEL_CARD.md)
  uav-tracker train --init models/c3net.pt --presence --data ../shared/data/PETS2009/S2L2@0:290 \\
      --data synthetic:1:150 --data aerial-orbit:1:300:15 --data aerial-hover:2:300:40 --aerial-share 0.3 ...
  torchrun --nproc_per_node 2 -m uav_tracker train --data synthetic --out runs/ddp --epochs 1
  # domain-randomised generator worlds (one world per seed; pin the version, here 2, to reproduce a run)
  uav-tracker train --data ../shared/data/PETS2009/S2L2@0:290 --data synthetic-dr:1:150:2 \\
      --data synthetic-dr:2:150:2 --val synthetic:100:60 --out runs/dr
  uav-tracker scene preview synthetic-dr:3 --frame 40 --out dr3.png      # look at one
  # choose a recipe by leave-one-sequence-out validation: one fold per real sequence (here two)
  uav-tracker train --loso --data ../shared/data/PETS2009/S2L2@0:290 --data ../shared/data/PETS2009/S1L1-1@0:140 \
      --data synthetic:1:150 --data synthetic-dr:301:40:2 --out runs/loso-share45 --epochs 12 --resume
"""

EVAL_EPILOG = """examples:
  uav-tracker evaluate models/c3net.onnx --data ../shared/data/PETS2009/S2L2@370:436 \\
      --data ../shared/data/MOT15/TUD-Stadtmitte --data synthetic:900 --json
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train", help="train C3Net on scenes / datasets", description=__doc__, epilog=TRAIN_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--data", action="append", required=True, metavar="SPEC",
                   help="training source: MOT folder[@START:END], synthetic[:SEED[:FRAMES]], "
                        "synthetic-dr[:SEED[:FRAMES[:VERSION]]] (domain-randomised generator worlds: street-level "
                        "to elevated cameras, person scale, density, motion blur; version 2 adds lighting, occluders, "
                        "shop fronts, splitting groups; VERSION default the latest, 2), "
                        "synthetic-stranding:SEED[:FRAMES] (the stranding scenario's close, standing people; "
                        "seed 0 is the suite's and refused), "
                        "aerial[-PATH][:SEED[:FRAMES[:ALT]]] (the aerial world, gimbal pointed by the sampler) or "
                        "DATASET_DIR[@SPLIT] (repeatable)")
    p.add_argument("--val", action="append", default=[], metavar="SPEC", help="validation source (same forms)")
    p.add_argument("--plates", action="append", default=[], metavar="SPEC",
                   help="scene used only for its clean plate (empty background), repeatable")
    p.add_argument("--out", type=Path, required=True, help="output folder (last.pt, best.pt, history, curves.png)")
    p.add_argument("--epochs", type=int, default=20, help="number of epochs (default 20)")
    p.add_argument("--batch", type=int, default=32, help="batch size per process (default 32)")
    p.add_argument("--lr", type=float, default=1e-3, help="Adam learning rate (default 1e-3)")
    p.add_argument("--seed", type=int, default=0, help="seed for data and weights (default 0)")
    p.add_argument("--samples-per-epoch", type=int, default=3200, help="windows per epoch (default 3200)")
    p.add_argument("--val-samples", type=int, default=400, help="fixed validation windows (default 400)")
    p.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    p.add_argument("--precision", choices=("auto", "bf16", "fp32"), default="auto",
                   help="CPU training step: bf16 autocast or fp32; auto = bf16 only where the CPU has native bf16 "
                        "(emulated bf16 is ~10x slower)")
    p.add_argument("--workers", type=int, default=1, help="data loader processes (default 1)")
    p.add_argument("--resume", action="store_true", help="continue from OUT/last.pt")
    p.add_argument("--init", type=Path, default=None, metavar="CHECKPOINT",
                   help="start from these .pt weights (weights only; ignored when --resume finds OUT/last.pt)")
    p.add_argument("--max-steps", type=int, default=None, help="stop each epoch after N steps (smoke tests)")
    p.add_argument("--empty-fraction", type=float, default=0.3, help="share of empty windows (default 0.3)")
    p.add_argument("--paste-fraction", type=float, default=0.3,
                   help="share of non-empty windows made by copy-paste onto clean plates (default 0.3)")
    p.add_argument("--close-paste-fraction", type=float, default=0.25,
                   help="share of pasted windows whose people are 1.4-2.6x their source size, much closer to the "
                        "camera than in the source scene (default 0.25; the rest 0.6-1.5x)")
    p.add_argument("--vegetation-fraction", type=float, default=0.0,
                   help="share of windows given 1-3 procedural shrubs, flowering bushes, hedges or flower beds "
                        "where they cover no labelled person, as distractors (default 0)")
    p.add_argument("--no-copy-paste", action="store_true", help="disable copy-paste augmentation")
    p.add_argument("--window-scale", default="0.5,1.6", metavar="LO,HI",
                   help="training window width relative to 320 px, drawn log-uniform (zoom; labels stay exact). "
                        "Below 0.5 people grow taller than the window, as they are at street level (default 0.5,1.6)")
    p.add_argument("--synthetic-share", type=float, default=0.4,
                   help="share of samples from generated scenes when real scenes are present too (default 0.4)")
    p.add_argument("--fixed-share", type=float, default=None,
                   help="share of samples from dataset folders (e.g. mined hard negatives) beside scenes "
                        "(default: a folder counts as one more real source)")
    p.add_argument("--freeze-bn", action="store_true",
                   help="with --init: batch norm keeps the initial model's statistics and scales (fine-tunes on new "
                        "data without shifting the old data's normalisation)")
    p.add_argument("--aerial-share", type=float, default=0.3,
                   help="share of samples from aerial sources beside the other sources (default 0.3)")
    p.add_argument("--presence", action="store_true",
                   help="add the presence output (P(a target is visible), BCE beside the Euclidean loss); with "
                        "--init from a two-output model the presence head starts fresh")
    p.add_argument("--presence-weight", type=float, default=0.2, help="weight of the presence BCE (default 0.2)")
    p.add_argument("--presence-only", action="store_true",
                   help="train only the presence head (with --presence --init MODEL): the displacement output stays "
                        "exactly the initial model's")
    p.add_argument("--plateau-patience", type=int, default=2,
                   help="epochs without a better validation loss before the learning rate halves (default 2); "
                        "it never stops training")
    p.add_argument("--schedule", choices=("plateau", "cosine"), default="plateau",
                   help="learning rate: plateau (halve after --plateau-patience epochs without a better validation "
                        "loss; default) or cosine (one cosine decay to 1%% over --epochs after --warmup-epochs)")
    p.add_argument("--warmup-epochs", type=float, default=1.0, help="cosine: linear warm-up epochs (default 1)")
    p.add_argument("--ema", type=float, default=None, metavar="DECAY",
                   help="keep an exponential moving average of the weights (e.g. 0.999); validation, best.pt and "
                        "last_ema.pt use it")
    p.add_argument("--channels", default=None, metavar="C1,...,C6",
                   help="filters per conv block (default the shipped 16,24,32,48,48,48); a wider network for the "
                        "capacity sweep")
    p.add_argument("--frames", type=int, choices=(1, 2), default=1,
                   help="frames the network sees: 1 (default) or 2, the current frame and the previous one (6 input "
                        "channels), so it can see what moves. Training draws each window with its source's previous "
                        "frame, seen before the camera moved; --init from a one-frame model starts the previous "
                        "frame's weights at 0")
    p.add_argument("--loso", action="store_true",
                   help="leave-one-sequence-out validation of this recipe: one training per held-out sequence "
                        "(default every real MOT sequence among --data), on every other source, scored on the "
                        "held-out one after the fixed budget; folds in OUT/loso-NAME/, the table in OUT/loso.md "
                        "and OUT/loso.json. --val is not used. Compare recipes by the mean held-out error")
    p.add_argument("--hold-out", action="append", default=[], metavar="SPEC",
                   help="with --loso: the sources to hold out, one fold each (repeatable; each one of --data)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_train)

    m = sub.add_parser(
        "mine-negatives", help="hard negatives: the empty plate windows a model fires on, as a dataset folder",
        description="Draw many empty windows of the sources' clean plates, score them with the model (largest "
                    "|output|) and keep the worst as a dataset folder for `uav-tracker train --data DIR`.",
        epilog="example:\n  uav-tracker mine-negatives models/c3net.onnx --data ../shared/data/PETS2009/S2L2@0:290 "
               "--data synthetic:1:150 --plates ../shared/data/MOT15/TUD-Stadtmitte --out runs/hard-negatives",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    m.add_argument("model", nargs="?", default=None, help="model .onnx (default: the shipped models/c3net.onnx)")
    m.add_argument("--data", action="append", required=True, metavar="SPEC",
                   help="scene whose clean plate is mined: MOT folder[@START:END] or synthetic[:SEED[:FRAMES]]")
    m.add_argument("--plates", action="append", default=[], metavar="SPEC", help="more plates (repeatable)")
    m.add_argument("--out", type=Path, required=True, help="dataset folder to write (images/, labels.csv)")
    m.add_argument("--candidates", type=int, default=20000, help="empty windows to score (default 20000)")
    m.add_argument("--threshold", type=float, default=0.1, help="keep windows with |output| >= this (default 0.1)")
    m.add_argument("--keep", type=int, default=1500, help="at most this many, worst first (default 1500)")
    m.add_argument("--seed", type=int, default=0, help="seed of the window positions (default 0)")
    m.add_argument("--no-progress", action="store_true", help="no progress bar")
    m.set_defaults(func=_mine)

    e = sub.add_parser(
        "evaluate", help="still-image error table of a model (paper Table 2)", description=__doc__,
        epilog=EVAL_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    e.add_argument("model", nargs="?", default=None, help="model .onnx or .pt (default: the shipped models/c3net.onnx)")
    e.add_argument("--data", action="append", required=True, metavar="SPEC",
                   help="scene to evaluate: MOT folder[@START:END] or synthetic[:SEED[:FRAMES]] (repeatable)")
    e.add_argument("--windows", type=int, default=4, help="random camera windows per frame (default 4)")
    e.add_argument("--stride", type=int, default=2, help="use every N-th frame (default 2)")
    e.add_argument("--seed", type=int, default=123, help="seed of the window positions (default 123)")
    e.add_argument("--json", action="store_true", help="print JSON instead of the table")
    e.add_argument("--calibration", type=Path, default=None, metavar="PNG",
                   help="write the presence output's calibration plot (models with a presence output)")
    e.set_defaults(func=_evaluate)


def _pair(text: str, flag: str) -> tuple[float, float]:
    """``"LO,HI"`` as two floats (the config validates their range); ConfigError naming ``flag`` otherwise."""
    from uav_tracker.errors import ConfigError

    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError as e:
        raise ConfigError(f"{flag} must be two comma-separated numbers LO,HI, got {text!r}") from e
    return lo, hi


def _train(args: argparse.Namespace) -> int:
    from uav_lab.training.data import SamplerConfig, parse_data_spec
    from uav_lab.training.train import TrainConfig, train
    from uav_tracker.model.config import C3NetConfig

    empty = args.empty_fraction
    rest = 1.0 - empty
    model_cfg = C3NetConfig(presence=args.presence, frames=args.frames)
    if args.channels:
        from dataclasses import replace

        from uav_tracker.errors import ConfigError

        try:
            channels = tuple(int(c) for c in args.channels.split(","))
        except ValueError as e:
            raise ConfigError(f"--channels must be comma-separated integers, got {args.channels!r}") from e
        if len(channels) != len(model_cfg.channels):
            raise ConfigError(f"--channels needs {len(model_cfg.channels)} values, got {len(channels)}")
        model_cfg = replace(model_cfg, channels=channels)
    cfg = TrainConfig(
        data=tuple(parse_data_spec(s) for s in args.data),
        val=tuple(parse_data_spec(s) for s in args.val),
        plates=tuple(parse_data_spec(s) for s in args.plates),
        out=args.out, epochs=args.epochs, batch=args.batch, lr=args.lr, seed=args.seed,
        samples_per_epoch=args.samples_per_epoch, val_samples=args.val_samples, device=args.device,
        bf16=None if args.precision == "auto" else args.precision == "bf16",
        workers=args.workers, resume=args.resume, init=args.init, max_steps=args.max_steps,
        copy_paste=not args.no_copy_paste, progress=not args.no_progress,
        model=model_cfg, presence_weight=args.presence_weight, schedule=args.schedule,
        warmup_epochs=args.warmup_epochs, ema=args.ema,
        presence_only=args.presence_only, freeze_bn=args.freeze_bn,
        plateau_patience=args.plateau_patience,
        sampler=SamplerConfig(
            category_weights=(empty, rest * 3 / 7, rest * 4 / 7), paste_fraction=args.paste_fraction,
            fixed_share=args.fixed_share, aerial_share=args.aerial_share,
            close_paste_fraction=args.close_paste_fraction, synthetic_share=args.synthetic_share,
            vegetation_fraction=args.vegetation_fraction,
            window_scale_range=_pair(args.window_scale, "--window-scale"),
        ),
    )
    if args.hold_out and not args.loso:
        from uav_tracker.errors import ConfigError

        raise ConfigError("--hold-out chooses the folds of --loso: add --loso")
    if args.loso:
        from uav_lab.training.loso import run_loso

        result = run_loso(cfg, tuple(parse_data_spec(s) for s in args.hold_out))
        print(json.dumps({"folds": result["folds"], "mean": result["mean"]}, default=str))
        return 0
    summary = train(cfg)
    if summary:
        print(json.dumps(summary, default=str))
    return 0


def _mine(args: argparse.Namespace) -> int:
    import numpy as np

    from uav_lab.training.data import SamplerConfig, build_sampler, parse_data_spec
    from uav_lab.training.hard_negatives import mine, write_dataset
    from uav_tracker.model.predictor import load_predictor

    predictor = load_predictor(Path(args.model) if args.model else None, threads=2)
    specs = [parse_data_spec(s) for s in args.data]
    plates = [parse_data_spec(s) for s in args.plates]
    bundle = build_sampler(specs, config=SamplerConfig(augment=True), copy_paste=False, extra_plates=plates)
    found, scores = mine(predictor.predict_batch, bundle.sampler, candidates=args.candidates,
                         threshold=args.threshold, keep=args.keep, seed=args.seed, progress=not args.no_progress)
    meta = {"model": str(predictor.path), "model_hash": predictor.model_hash, "data": args.data, "plates": args.plates,
            "threshold": args.threshold, "seed": args.seed}
    write_dataset(args.out, found, scores, meta)
    print(json.dumps({"kept": len(found), "scored": len(scores), "p99": float(np.percentile(scores, 99))}))
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from uav_lab.training.data import parse_data_spec
    from uav_lab.training.still_error import EvalConfig, evaluate, format_table
    from uav_tracker.model.predictor import load_predictor

    path = Path(args.model) if args.model else None
    backend = "torch" if path is not None and path.suffix == ".pt" else "onnx"
    predictor = load_predictor(path, backend=backend, threads=2)
    cfg = EvalConfig(windows_per_frame=args.windows, stride=args.stride, seed=args.seed)
    results = [evaluate(predictor, parse_data_spec(s), cfg) for s in args.data]
    if args.calibration is not None:
        from uav_lab.training.still_error import plot_calibration

        plot_calibration(results, str(args.calibration))
    if args.json:
        print(json.dumps([r.as_dict() for r in results], indent=1))
    else:
        print(format_table(results))
    return 0
