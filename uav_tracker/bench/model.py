"""``uav-tracker bench model``: parameters, MACs/frame, file size, batch-1 latency (torch, onnxruntime)."""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

EPILOG = """examples:
  uav-tracker bench model
  uav-tracker bench model --model models/c3net.onnx --checkpoint models/c3net.pt --iters 500 --json
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``bench model``."""
    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--model", type=Path, default=None, help="ONNX model (default: the shipped models/c3net.onnx)")
    parser.add_argument("--checkpoint", type=Path, default=None,
                        help="torch checkpoint (default: the shipped models/c3net.pt)")
    parser.add_argument("--iters", type=int, default=300, help="timed runs per backend/thread count (default 300)")
    parser.add_argument("--warmup", type=int, default=30, help="untimed runs first (default 30)")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="thread counts (default 1 2)")
    parser.add_argument("--no-torch", action="store_true", help="skip the torch backend")
    parser.add_argument("--json", action="store_true", help="print JSON")


def _time(fn, x: np.ndarray, iters: int, warmup: int) -> dict[str, float]:
    for _ in range(warmup):
        fn(x)
    ts = np.empty(iters)
    for i in range(iters):
        t = time.perf_counter()
        fn(x)
        ts[i] = time.perf_counter() - t
    p50 = float(np.percentile(ts, 50) * 1e3)
    return {"p50_ms": p50, "p99_ms": float(np.percentile(ts, 99) * 1e3), "mean_ms": float(ts.mean() * 1e3),
            "fps": 1e3 / p50}


def run_bench(args: argparse.Namespace) -> dict[str, Any]:
    """Measure and return the report."""
    from uav_tracker.model.predictor import DEFAULT_MODEL_PATH, DEFAULT_TORCH_MODEL_PATH, OnnxPredictor
    from uav_tracker.model.preprocess import Preprocessor, as_stills, preprocess

    onnx_path = args.model or DEFAULT_MODEL_PATH
    ck_path = args.checkpoint or DEFAULT_TORCH_MODEL_PATH
    rng = np.random.default_rng(0)
    frame = rng.integers(0, 256, size=(240, 320, 3), dtype=np.uint8)
    x = preprocess(frame)
    report: dict[str, Any] = {
        "onnx": str(onnx_path), "onnx_bytes": Path(onnx_path).stat().st_size,
        "machine": f"{platform.machine()} {platform.processor()}".strip(), "latency": {},
    }
    report["preprocess"] = _time(lambda f: preprocess(f), frame, args.iters, args.warmup)
    full = rng.integers(0, 256, size=(720, 1280, 3), dtype=np.uint8)
    report["preprocess_1280x720"] = _time(lambda f: preprocess(f), full, args.iters, args.warmup)
    report["preprocess_1280x720_buffered"] = _time(Preprocessor(), full, args.iters, args.warmup)
    for th in args.threads:
        p = OnnxPredictor(onnx_path, threads=th)
        report["latency"][f"onnxruntime_{th}t"] = _time(p.forward, as_stills(x, p.frames), args.iters, args.warmup)
    if not args.no_torch:
        import torch

        from uav_tracker.model.checkpoint import load_checkpoint
        from uav_tracker.model.network import count_macs, parameter_count

        ck = load_checkpoint(ck_path)
        model = ck.model.eval()
        report["checkpoint"] = str(ck_path)
        report["checkpoint_bytes"] = Path(ck_path).stat().st_size
        report["parameters"] = parameter_count(model)
        report["macs_per_frame"] = count_macs(model, ck.config.input_size)
        xt = torch.from_numpy(as_stills(x, ck.config.frames))
        before = torch.get_num_threads()
        try:
            for th in args.threads:
                torch.set_num_threads(th)
                with torch.inference_mode():
                    report["latency"][f"torch_{th}t"] = _time(lambda t: model(t), xt, args.iters, args.warmup)
        finally:
            torch.set_num_threads(before)
    return report


def main(args: argparse.Namespace) -> int:
    """Print the report (table or JSON)."""
    r = run_bench(args)
    if args.json:
        sys.stdout.write(json.dumps(r, indent=1) + "\n")
        return 0
    lines = [f"model: {r['onnx']} ({r['onnx_bytes'] / 1024:.0f} KiB)"]
    if "parameters" in r:
        lines.append(f"parameters: {r['parameters']:,}   MACs/frame: {r['macs_per_frame'] / 1e6:.1f} M   "
                     f"checkpoint: {r['checkpoint_bytes'] / 1024:.0f} KiB")
    lines.append(f"preprocess (resize+RGB+scale, 320x240): p50 {r['preprocess']['p50_ms']:.3f} ms; from 1280x720: "
                 f"p50 {r['preprocess_1280x720']['p50_ms']:.3f} ms, into reused buffers (the controller's) "
                 f"{r['preprocess_1280x720_buffered']['p50_ms']:.3f} ms")
    lines.append(f"{'backend':<18} {'p50 ms':>8} {'p99 ms':>8} {'frames/s':>9}")
    for name, t in r["latency"].items():
        lines.append(f"{name:<18} {t['p50_ms']:>8.3f} {t['p99_ms']:>8.3f} {t['fps']:>9.0f}")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
