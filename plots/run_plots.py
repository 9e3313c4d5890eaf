#!/usr/bin/python3
"""Plots of a shark run folder (like the paper's Fig. 13 and 16-21).

localization.png: the paper's Fig. 13 picture - LiDAR odometry, GNSS fixes
and the fused (EKF) track over the true path, with the stretches driven
during sensor fault windows marked; localization_error.png: position and
heading error of the estimate over time with the fault windows shaded.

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
    # the paper's sideslip angle (Fig. 19): the rear tyre's, eq. 20
    ("rear_slip", "sideslip angle $\\alpha_r$ (rad)", "sideslip.png"),
    ("sideslip", "body sideslip angle $\\beta$ (rad)", "body_sideslip.png"),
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
                    # empty: no value yet (e.g. no GNSS fix received)
                    cols[k].append(float(v) if v != "" else float("nan"))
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


def fault_windows(report, t_end):
    """(sensor, kind, start, end) of every fault window; end clipped to the run."""
    out = []
    for f in report.get("localization", {}).get("faults", []):
        end = f.get("end_s")
        if end is None or not math.isfinite(end):
            end = t_end
        out.append((f["sensor"], f["kind"], f["start_s"], min(end, t_end)))
    return out


FAULT_COLORS = {"lidar": "tab:purple", "gnss": "tab:red", "imu": "tab:orange",
                "wheels": "tab:brown", "steering": "tab:gray"}


def plot_localization(run, out_path):
    c = run["cols"]
    if "est_x" not in c:
        return
    fig, ax = plt.subplots(figsize=(8, 8))
    draw_map(ax, run["track"])
    ax.plot(c["x"], c["y"], color="k", lw=2.2, alpha=0.35, label="true path")
    lo = [(x, y) for x, y in zip(c["lo_x"], c["lo_y"]) if math.isfinite(x)]
    if lo:
        ax.plot([p[0] for p in lo], [p[1] for p in lo], color="tab:green", lw=1.0,
                label="LiDAR odometry")
    # GNSS: one dot per new fix (the column holds the last fix).
    gx, gy, last = [], [], None
    for x, y in zip(c["gnss_x"], c["gnss_y"]):
        if math.isfinite(x) and (x, y) != last:
            gx.append(x)
            gy.append(y)
            last = (x, y)
    if gx:
        ax.plot(gx, gy, ".", color="tab:red", ms=2.5, label="GNSS")
    ax.plot(c["est_x"], c["est_y"], color="tab:blue", lw=1.0, label="fused (EKF)")
    t = c["time"]
    for sensor, kind, t0, t1 in fault_windows(run["report"], t[-1] if t else 0.0):
        idx = [i for i, ti in enumerate(t) if t0 <= ti <= t1]
        if not idx:
            continue
        col = FAULT_COLORS.get(sensor, "k")
        ax.plot([c["x"][i] for i in idx], [c["y"][i] for i in idx], color=col, lw=5,
                alpha=0.25, label="%s %s %.1f-%.1f s" % (sensor, kind, t0, t1))
        ax.plot(c["x"][idx[0]], c["y"][idx[0]], "v", color=col, ms=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    m = run["report"].get("metrics", {})
    ax.set_title("localization (%s): RMSE %.3f m, max %.3f m" % (
        run["report"].get("localization", {}).get("mode", "?"),
        m.get("localization_rmse_m", float("nan")),
        m.get("localization_max_error_m", float("nan"))))
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)
    plt.close(fig)


def plot_localization_error(run, out_path):
    c = run["cols"]
    if "pos_err" not in c:
        return
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    t = c["time"]
    a1.plot(t, c["pos_err"], lw=1.0, color="tab:blue")
    a1.set_ylabel("position error (m)")
    a2.plot(t, [math.degrees(abs(v)) for v in c["yaw_err"]], lw=1.0, color="tab:blue")
    a2.set_ylabel("|heading error| (deg)")
    a2.set_xlabel("time (s)")
    seen = set()
    for sensor, kind, t0, t1 in fault_windows(run["report"], t[-1] if t else 0.0):
        col = FAULT_COLORS.get(sensor, "k")
        label = "%s %s" % (sensor, kind)
        for ax in (a1, a2):
            ax.axvspan(t0, t1, color=col, alpha=0.15,
                       label=label if (ax is a1 and label not in seen) else None)
        seen.add(label)
    for ax in (a1, a2):
        ax.grid(True, lw=0.3)
    if seen:
        a1.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)
    plt.close(fig)


def make_plots(runs, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    tasks = [lambda: plot_trajectory(runs, os.path.join(out_dir, "trajectory.png"))]
    if len(runs) == 1:
        tasks.append(lambda: plot_localization(runs[0], os.path.join(out_dir, "localization.png")))
        tasks.append(lambda: plot_localization_error(
            runs[0], os.path.join(out_dir, "localization_error.png")))
    for column, ylabel, name in SERIES:
        if any(column in r["cols"] for r in runs):  # runs from before rear_slip lack it
            tasks.append(lambda column=column, ylabel=ylabel, name=name: plot_series(
                runs, column, ylabel, os.path.join(out_dir, name)))
    run_split(tasks)


def run_split(tasks):
    """Runs the figures in two processes where there are two cores (each
    figure is drawn on its own, so the files are the same either way): a
    forked child takes every second one. Raises when the child failed."""
    if len(tasks) < 2 or (os.cpu_count() or 1) < 2 or not hasattr(os, "fork"):
        for t in tasks:
            t()
        return
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 0
        try:
            for t in tasks[1::2]:
                t()
        except BaseException:  # reported here, the parent sees the status
            import traceback
            traceback.print_exc()
            code = 1
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    try:
        for t in tasks[0::2]:
            t()
    finally:
        _, status = os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError("a plotting process failed (status %d)" % status)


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
