#!/usr/bin/python3
"""Plots of a `shark tune` folder.

convergence.png: every evaluation's objective in order and the best so far;
parameters.png: the objective against each tuned parameter (log axis for
log-scale parameters), the start and the best marked. Reads
DIR/evaluations.csv and DIR/summary.json. Uses matplotlib from the system python.

    tune_plots.py DIR -> DIR/convergence.png, DIR/parameters.png
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(d):
    with open(os.path.join(d, "evaluations.csv"), newline="") as f:
        rd = csv.reader(f)
        header = next(rd)
        rows = [r for r in rd if r]
    if not rows:
        return
    keys = header[1:-4]
    scales = {}
    try:
        with open(os.path.join(d, "summary.json")) as f:
            for p in json.load(f).get("parameters", []):
                scales[p["key"]] = p["scale"]
    except (OSError, ValueError):
        pass
    idx = [int(r[0]) for r in rows]
    obj = [float(r[len(keys) + 1]) for r in rows]
    best, cur = [], math.inf
    for v in obj:
        cur = min(cur, v)
        best.append(cur)
    ib = obj.index(min(obj))

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(idx, obj, "o", ms=4, label="evaluation")
    ax.step(idx, best, where="post", color="tab:red", label="best so far")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("objective (lower is better)")
    lo, hi = min(obj), sorted(obj)[max(0, int(0.9 * len(obj)) - 1)]
    if hi > lo:
        ax.set_ylim(lo - 0.1 * (hi - lo), hi + 0.3 * (hi - lo))
    ax.set_title("%s: best %.4f at eval %d (start %.4f)" %
                 (os.path.basename(os.path.normpath(d)), obj[ib], idx[ib], obj[0]))
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(d, "convergence.png"), dpi=110)

    n = len(keys)
    cols = min(3, n)
    rws = (n + cols - 1) // cols
    fig, axs = plt.subplots(rws, cols, figsize=(4.2 * cols, 3.4 * rws), squeeze=False)
    for k, key in enumerate(keys):
        a = axs[k // cols][k % cols]
        xs = [float(r[1 + k]) for r in rows]
        a.scatter(xs, obj, s=12, c=idx, cmap="viridis")
        a.scatter([xs[0]], [obj[0]], marker="s", s=50, facecolors="none", edgecolors="black",
                  label="start")
        a.scatter([xs[ib]], [obj[ib]], marker="*", s=120, color="tab:red", label="best")
        if scales.get(key) == "log":
            a.set_xscale("log")
        if hi > lo:
            a.set_ylim(lo - 0.1 * (hi - lo), hi + 0.3 * (hi - lo))
        a.set_xlabel(key.split(".")[-1])
        a.set_ylabel("objective")
        a.legend(fontsize=7)
    for k in range(n, rws * cols):
        axs[k // cols][k % cols].axis("off")
    fig.tight_layout()
    fig.savefig(os.path.join(d, "parameters.png"), dpi=110)


if __name__ == "__main__":
    main(sys.argv[1])
