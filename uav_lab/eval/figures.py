"""The evaluation's figures (matplotlib, Agg): per-sequence curves and the computing bar chart.

* ``fov_<scene>.png``: targets in the field of view over time, every method on one plot per
  gimbal model (a 5-frame moving average, so that the lines stay readable);
* ``distance_<scene>.png``: per-frame centroid distance from the image centre (gaps: nobody in view);
* ``computing.png``: Table 4 as bars (frames/s per thread count, log scale; peak RSS and model size).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

SMOOTH_FRAMES = 5
PLOTS = (("fov", "visible", "targets in FoV"), ("distance", "distance_px", "centroid distance [px]"))


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_")


def _moving_average(x: np.ndarray, k: int) -> np.ndarray:
    if len(x) < k or k <= 1:
        return x
    pad = np.pad(x, (k // 2, k - 1 - k // 2), mode="edge")
    return np.convolve(pad, np.ones(k) / k, mode="valid")


def write_figures(report: dict[str, Any], out: Path) -> list[str]:
    """Write every figure of ``report`` into ``out``; return their file names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names: list[str] = []
    series = report.get("series", [])
    scenes = list(dict.fromkeys(s["scene"] for s in series))
    for scene in scenes:
        runs = [s for s in series if s["scene"] == scene]
        gimbals = list(dict.fromkeys(s["gimbal"] for s in runs))
        for kind, key, ylabel in PLOTS:
            fig, axes = plt.subplots(len(gimbals), 1, figsize=(10, 3.2 * len(gimbals)), squeeze=False, sharex=True)
            for ax, gimbal in zip(axes[:, 0], gimbals):
                for s in runs:
                    if s["gimbal"] != gimbal:
                        continue
                    y = np.asarray([np.nan if v is None else v for v in s[key]], float)
                    if kind == "fov":
                        y = _moving_average(y, SMOOTH_FRAMES)
                    ax.plot(s["frame"], y, label=s["method"], linewidth=1.0)
                ax.set_title(f"{scene}, {gimbal} gimbal")
                ax.set_ylabel(ylabel)
                ax.grid(alpha=0.3)
                ax.legend(loc="upper right", fontsize=8, ncol=3)
            axes[-1, 0].set_xlabel("frame")
            if kind == "fov":
                fig.suptitle(f"targets in the field of view ({SMOOTH_FRAMES}-frame moving average)", fontsize=10)
            fig.tight_layout()
            name = f"{kind}_{_safe(scene)}.png"
            fig.savefig(out / name, dpi=90)
            plt.close(fig)
            names.append(name)
    comp = report.get("table4", [])
    if comp:
        threads = report["settings"]["computing_threads"]
        methods = [r["method"] for r in comp]
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.8))
        width = 0.8 / max(len(threads), 1)
        x = np.arange(len(methods))
        for i, th in enumerate(threads):
            v = [r.get(f"fps_{th}t") or 0.0 for r in comp]
            bars = a1.bar(x + i * width, v, width, label=f"{th} thread{'s' if th > 1 else ''}")
            a1.bar_label(bars, fmt="%.0f", fontsize=7)
        a1.set_yscale("log")
        a1.set_xticks(x + width * (len(threads) - 1) / 2, methods)
        a1.set_ylabel("frames/s (batch 1, log)")
        a1.legend(fontsize=8)
        a1.set_title("speed")
        rss = a2.bar(x - 0.2, [r["peak_rss_mb"] for r in comp], 0.4, label="peak RSS MB")
        size = a2.bar(x + 0.2, [r["model_mb"] for r in comp], 0.4, label="model MB")
        a2.bar_label(rss, fmt="%.0f", fontsize=7)
        a2.bar_label(size, fmt="%.1f", fontsize=7)
        a2.set_xticks(x, methods)
        a2.set_title("memory")
        a2.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "computing.png", dpi=90)
        plt.close(fig)
        names.append("computing.png")
    return names
