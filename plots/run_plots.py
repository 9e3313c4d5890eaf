#!/usr/bin/python3
"""Plots of a shark run folder (like the paper's Fig. 16-21).

    run_plots.py RUN_DIR                     -> RUN_DIR/*.png
    run_plots.py --compare OUT_DIR RUN_DIR...  -> OUT_DIR/*.png, runs overlaid

Reads RUN_DIR/telemetry.csv, report.json and track.json (the map, drawn with
plots/track_plot.py's draw_track when it is there). Uses matplotlib from the
system python (/usr/bin/python3).
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
try:
    from track_plot import draw_track  # noqa: E402
except Exception:  # the tracks module's plotter is optional here
    draw_track = None

# (telemetry column, y label, file name)
SERIES = [
    ("speed", "speed (m/s)", "speed.png"),
    ("delta", "front wheel steering angle (rad)", "steering.png"),
    ("a_y", "lateral acceleration (m/s$^2$)", "lat_accel.png"),
    ("e_y", "lateral error $e_y$ (m)", "lateral_error.png"),
    ("sideslip", "sideslip angle $\\beta$ (rad)", "sideslip.png"),
]


def read_run(run_dir):
    cols = {}
    with open(os.path.join(run_dir, "telemetry.csv"), newline="") as f:
        reader = csv.DictReader(f)
        for name in reader.fieldnames:
            cols[name] = []
        for row in reader:
            for k, v in row.items():
                if k == "as_state":
                    cols[k].append(v)
                else:
                    cols[k].append(float(v))
    # distance travelled by the CoG
    dist = [0.0]
    for i in range(1, len(cols["x"])):
        dist.append(dist[-1] + math.hypot(cols["x"][i] - cols["x"][i - 1],
                                          cols["y"][i] - cols["y"][i - 1]))
    cols["distance"] = dist
    cols["speed"] = [math.hypot(u, v) for u, v in zip(cols["U"], cols["V"])]
    report = {}
    rp = os.path.join(run_dir, "report.json")
    if os.path.exists(rp):
        with open(rp) as f:
            report = json.load(f)
    track = None
    tp = os.path.join(run_dir, "track.json")
    if os.path.exists(tp):
        with open(tp) as f:
            track = json.load(f)
    label = os.path.basename(os.path.normpath(run_dir))
    return {"cols": cols, "report": report, "track": track, "label": label}


def draw_map(ax, track):
    if track is None:
        return
    if draw_track is not None:
        draw_track(ax, track)
        return
    # Fallback: the centerline only.
    cl = track.get("centerline") if isinstance(track, dict) else None
    if cl:
        xs = [p["x"] if "x" in p else p.get("x_m") for p in cl]
        ys = [p["y"] if "y" in p else p.get("y_m") for p in cl]
        ax.plot(xs, ys, "--", color="0.6", lw=0.8, label="centerline")


def plot_trajectory(runs, out_path):
    fig, ax = plt.subplots(figsize=(8, 8))
    draw_map(ax, runs[0]["track"])
    for r in runs:
        c = r["cols"]
        ax.plot(c["x"], c["y"], lw=1.4, label=r["label"] + " trajectory")
        for p in r["report"].get("penalties", []):
            ax.plot(p["x"], p["y"], "x", color="k", ms=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    title = runs[0]["report"].get("track", "") if len(runs) == 1 else "trajectories"
    ax.set_title(title)
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)
    plt.close(fig)


def plot_series(runs, column, ylabel, out_path):
    fig, ax = plt.subplots(figsize=(10, 4))
    for r in runs:
        c = r["cols"]
        if column not in c:
            continue
        ax.plot(c["distance"], c[column], lw=1.0, label=r["label"])
    ax.set_xlabel("distance travelled (m)")
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3)
    if len(runs) > 1:
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)
    plt.close(fig)


def make_plots(runs, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    plot_trajectory(runs, os.path.join(out_dir, "trajectory.png"))
    for column, ylabel, name in SERIES:
        plot_series(runs, column, ylabel, os.path.join(out_dir, name))


def main(argv):
    if len(argv) >= 2 and argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0
    if len(argv) >= 4 and argv[1] == "--compare":
        out_dir = argv[2]
        runs = [read_run(d) for d in argv[3:]]
        make_plots(runs, out_dir)
        return 0
    if len(argv) == 2:
        make_plots([read_run(argv[1])], argv[1])
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
