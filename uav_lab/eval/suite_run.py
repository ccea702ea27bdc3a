"""Run a fixed suite (:mod:`uav_lab.eval.suite`): every method on every scene, cached, timed alone.

The jobs are the evaluation's own (:class:`~uav_lab.eval.closed_loop.ClosedLoopJob` for every scene x
gimbal x method, :class:`~uav_lab.eval.still.StillJob` for every still source x method). A job whose
key (:func:`uav_lab.eval.cache.job_key`) is in the cache is not run again, so a candidate model costs
its own jobs only; the baselines' numbers come back from the cache as long as their code, weights and
scenes are unchanged. Table 4 (speed) is measured in every run, after the other jobs, one method at a
time in a fresh process.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

from uav_lab.eval.cache import ResultCache, job_key
from uav_lab.eval.closed_loop import ClosedLoopJob
from uav_lab.eval.config import EvalSettings, SceneRef
from uav_lab.eval.methods import base_method, steering_factory
from uav_lab.eval.runner import build_jobs, measure_table4, run_jobs
from uav_lab.eval.still import StillJob
from uav_lab.eval.suite import FINGERPRINTS, check_frozen

log = logging.getLogger(__name__)


def _scene_of(job: StillJob | ClosedLoopJob, scenes: tuple[SceneRef, ...]) -> SceneRef | None:
    if isinstance(job, ClosedLoopJob):
        return job.scene
    for s in scenes:
        if job.spec in s.still_specs():
            return s
    return None


def onnx_macs(path: str | Path) -> int | None:
    """Multiply-accumulates of one batch-1 inference of an ONNX model (Conv, Gemm, MatMul); None without ``onnx``."""
    try:
        import onnx
        from onnx import shape_inference
    except ImportError:
        return None
    model = onnx.load(str(path))
    inp = model.graph.input[0].type.tensor_type.shape.dim
    if inp and not inp[0].dim_value:
        inp[0].dim_value = 1  # dynamic batch: count one frame
    model = shape_inference.infer_shapes(model)
    shapes: dict[str, list[int]] = {}
    for vi in [*model.graph.input, *model.graph.value_info, *model.graph.output]:
        shapes[vi.name] = [d.dim_value for d in vi.type.tensor_type.shape.dim]
    inits = {t.name: list(t.dims) for t in model.graph.initializer}
    shapes.update(inits)
    total = 0
    for node in model.graph.node:
        if node.op_type == "Conv" and node.output[0] in shapes and node.input[1] in inits:
            out = shapes[node.output[0]]
            w = inits[node.input[1]]  # (Cout, Cin/groups, kh, kw)
            total += int(out[1] * out[2] * out[3]) * int(w[1] * w[2] * w[3])
        elif node.op_type in ("Gemm", "MatMul") and node.input[1] in inits:
            w = inits[node.input[1]]
            total += int(w[0] * w[1])
    return total


def run_suite(settings: EvalSettings, scenes: tuple[SceneRef, ...], missing: list[str], cache: ResultCache, *,
              progress: bool = True, argv: list[str] | None = None, frozen: Path = FINGERPRINTS) -> dict[str, Any]:
    """Run the suite; write ``suite.md`` / ``suite.json`` into ``settings.out``; return the report.

    ``frozen``: the fingerprints the scenes must match (a DataError before any job if one moved).
    """
    from uav_lab.eval.suite_report import build_suite_report, write_suite_report

    t0 = time.perf_counter()
    settings.out.mkdir(parents=True, exist_ok=True)
    fingerprints = check_frozen(scenes, frozen)
    method_info = {m: steering_factory(m, settings.method_settings)(None).run_info() for m in settings.methods}
    jobs = build_jobs(settings)
    cached: list[dict[str, Any]] = []
    todo, keys = [], {}
    for job in jobs:
        scene = _scene_of(job, scenes)
        key = job_key(job, fingerprints.get(scene.name) if scene else None)
        hit = cache.get(key)
        if hit is not None:
            cached.append(hit)
        else:
            todo.append(job)
            keys[id(job)] = key
    log.info("suite: %d jobs, %d from the cache, %d to run", len(jobs), len(cached), len(todo))

    def keep(job: StillJob | ClosedLoopJob, result: dict[str, Any]) -> None:
        cache.put(keys[id(job)], result)

    results, errors = run_jobs(todo, settings.jobs, progress=progress, on_result=keep)
    comp: list[dict] = []
    if 4 in settings.tables:
        from uav_tracker.model.predictor import DEFAULT_MODEL_PATH

        comp, comp_errors = measure_table4(settings, progress=progress)
        for row in comp:
            if base_method(row["method"]) == "c3net":
                row["macs"] = onnx_macs(settings.method_settings.c3net_model(row["method"]) or DEFAULT_MODEL_PATH)
        errors += comp_errors
    report = build_suite_report(settings, scenes, missing, method_info, [*cached, *results], comp, errors,
                                time.perf_counter() - t0, argv, cache_hits=len(cached), ran=len(todo))
    write_suite_report(report, settings.out)
    return report
