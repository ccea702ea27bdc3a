"""Accuracy against latency for every C3Net model of one suite run (the capacity / recipe frontier).

Reads the ``suite.json`` that ``uav-tracker eval --suite generalisation --model NAME=PATH ...`` wrote and
plots, for each C3Net model in it, the network's p50 latency at 2 threads as a ratio to the shipped
model's *in the same run* (CPUs differ by 2x between machines, ratios less) against:

* the still-image mean |error| (x and y averaged) over the real held-out window sources, and
* the closed-loop centroid distance over the oracle's, averaged over the real sequences and both gimbals.

    python benchmarks/suite_frontier.py reports/suite/suite.json --out models/suite_frontier.png
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path

log = logging.getLogger("suite_frontier")

REAL_STILL = ("TUD-Stadtmitte", "S2L2@370:436", "S1L1-1@150:221")
REAL_LOOP = ("TUD-Stadtmitte", "PETS2009-S2L2@370:436", "PETS2009-S1L1-1@150:221")


def frontier(report: dict) -> list[dict]:
    """One row per C3Net model: latency ratio, MACs, still error, distance over the oracle's."""
    comp = {r["method"]: r for r in report["computing"]}
    ref = comp.get("c3net", {}).get("p50_ms_2t")
    still = {(r["data"], r["method"]): r for r in report["still"]}
    loop = {(r["scene"], r["gimbal"], r["method"]): r for r in report["closed_loop"]}
    rows = []
    for m in report["methods"]:
        if not (m == "c3net" or m.startswith("c3net:")):
            continue
        errs = [(still[(d, m)]["mean_x"] + still[(d, m)]["mean_y"]) / 2 for d in REAL_STILL if (d, m) in still]
        ratios = []
        for sc in REAL_LOOP:
            for g in report["gimbals"]:
                a, o = loop.get((sc, g, m)), loop.get((sc, g, "oracle"))
                if a and o and a.get("avg_centroid_distance_px") and o.get("avg_centroid_distance_px"):
                    ratios.append(a["avg_centroid_distance_px"] / o["avg_centroid_distance_px"])
        c = comp.get(m, {})
        rows.append({
            "method": m,
            "latency_ratio": c["p50_ms_2t"] / ref if ref and c.get("p50_ms_2t") else math.nan,
            "macs_m": (c.get("macs") or math.nan) / 1e6,
            "still_error": sum(errs) / len(errs) if errs else math.nan,
            "distance_over_oracle": sum(ratios) / len(ratios) if ratios else math.nan,
        })
    return rows


def plot(rows: list[dict], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, key, label in ((axes[0], "still_error", "still mean |error| (real held-out windows)"),
                           (axes[1], "distance_over_oracle", "centroid distance / oracle's (real, both gimbals)")):
        for r in rows:
            ax.scatter(r["latency_ratio"], r[key], s=40)
            ax.annotate(f"{r['method']} ({r['macs_m']:.0f} M MACs)", (r["latency_ratio"], r[key]),
                        textcoords="offset points", xytext=(5, 4), fontsize=8)
        ax.set_xlabel("p50 latency, 2 threads / shipped model's (same run)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    fig.suptitle("C3Net models on the generalisation suite (lower is better)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("report", type=Path, help="suite.json of one `uav-tracker eval --suite` run")
    p.add_argument("--out", type=Path, default=Path("suite_frontier.png"), help="PNG to write")
    args = p.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    rows = frontier(json.loads(args.report.read_text()))
    if not rows:
        log.error("%s: no C3Net model in this report", args.report)
        return 1
    plot(rows, args.out)
    for r in rows:
        log.info("%-14s latency x%.2f  %5.1f M MACs  still error %.3f  distance / oracle %.2f", r["method"],
                 r["latency_ratio"], r["macs_m"], r["still_error"], r["distance_over_oracle"])
    log.info("wrote %s", args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
