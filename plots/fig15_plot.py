#!/usr/bin/python3
"""The paper's Fig. 15 from a `shark eval fig15` folder: fig15.png.

Top: colour accuracy against range (bin centres) of the LiDAR colour CNN, the
camera detector and the cone map after accumulation, with the paper's CNN
figure (76.76 % within 10 m) drawn over 0-10 m and our within-10 m totals in
the legend; bins with fewer than MIN_CONES coloured cones are left out of the
curves (too few to say). Bottom: how many coloured cones went into each bin.
Reads DIR/fig15.json. Uses matplotlib from the system python.

    fig15_plot.py DIR -> DIR/fig15.png
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MIN_CONES = 20
# Line styles and marker sizes differ so curves on top of each other stay visible.
SOURCES = [("lidar", "LiDAR colour CNN", "tab:red", "o", "-", 9),
           ("camera", "camera detector", "tab:blue", "s", "--", 6),
           ("map", "cone map (accumulated)", "tab:green", "^", ":", 5)]


def main(d):
    with open(os.path.join(d, "fig15.json")) as f:
        j = json.load(f)
    fig, (ax, axn) = plt.subplots(2, 1, figsize=(8, 7), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1.3]})
    width = j["bin_m"]
    lowest = 100.0 * j["paper_lidar_within_10m"]
    for i, (key, name, colour, marker, style, size) in enumerate(SOURCES):
        c = j["curves"][key]
        xs, ys = [], []
        for b in c["bins"]:
            if b["accuracy"] is not None and b["coloured"] >= MIN_CONES:
                xs.append(0.5 * (b["lo_m"] + b["hi_m"]))
                ys.append(100.0 * b["accuracy"])
        lowest = min([lowest] + ys)
        near = c["near"]
        tag = ("%.3f %%" % (100.0 * near["accuracy"])) if near["accuracy"] is not None else "-"
        ax.plot(xs, ys, marker=marker, markersize=size, linestyle=style, color=colour,
                label="%s (within %g m: %s, %d cones)" % (name, j["near_m"], tag,
                                                          near["coloured"]))
        centres = [0.5 * (b["lo_m"] + b["hi_m"]) + (i - 1) * width * 0.27 for b in c["bins"]]
        axn.bar(centres, [b["coloured"] for b in c["bins"]], width=width * 0.27, color=colour,
                label=name)
    paper = 100.0 * j["paper_lidar_within_10m"]
    ax.hlines(paper, 0.0, j["near_m"], colors="k", linestyles="--",
              label="paper: CNN within 10 m, %.2f %%" % paper)
    ax.axvline(j["near_m"], color="0.7", lw=0.8)
    ax.set_ylabel("colour accuracy [%]")
    ax.set_ylim(max(0.0, min(70.0, lowest - 5.0)), 101.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    seeds = [t["seed"] for t in j["tracks"]]
    what = ("%d held-out generated track%s (seeds %d-%d)"
            % (len(seeds), "" if len(seeds) == 1 else "s", min(seeds), max(seeds))
            if j["generated_tracks"] and seeds else "the scenario's track")
    ax.set_title("Colour accuracy against range, whole stack in closed loop\n%s, %s"
                 % (j["scenario"], what), fontsize=10)
    axn.set_ylabel("coloured cones")
    axn.set_xlabel("range from the car [m]")
    axn.set_xlim(0.0, j["max_range_m"])
    axn.set_yscale("log")
    top = max([b["coloured"] for k in j["curves"] for b in j["curves"][k]["bins"]] + [1])
    axn.set_ylim(top=top * 20.0)  # room for the legend above the bars
    axn.grid(True, alpha=0.3)
    axn.legend(fontsize=7, loc="upper center", ncol=3)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "fig15.png"), dpi=120)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: fig15_plot.py DIR")
    main(sys.argv[1])
