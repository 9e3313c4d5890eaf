"""Top-down track map from the JSON that `shark track render` writes
(tracks::track_to_json). Usable as a module: draw_track(ax, track_dict)."""
import json
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# Display colours of tracks::ConeColor names.
COLORS = {
    "blue": "#1f4fd1",
    "yellow": "#e8c800",
    "red": "#d62728",
    "orange": "#ff8c00",
    "big_orange": "#ff6a00",
}


def draw_track(ax, track, show_centerline=True, cone_size=18.0):
    """Draws cones, centerline, start pose and gates of `track` onto `ax`."""
    for color in COLORS:
        pts = [c for c in track["cones"] if c["color"] == color]
        if not pts:
            continue
        big = color == "big_orange"
        ax.scatter([c["x"] for c in pts], [c["y"] for c in pts], s=cone_size * (2.5 if big else 1.0),
                   c=COLORS[color], edgecolors="k", linewidths=0.4, zorder=3,
                   marker="^" if big else "o", label=f"{color} ({len(pts)})")
    cl = track.get("centerline", {})
    if show_centerline and cl.get("x"):
        xs, ys = list(cl["x"]), list(cl["y"])
        if track.get("closed", False):
            xs.append(xs[0])
            ys.append(ys[0])
        ax.plot(xs, ys, "--", color="0.45", linewidth=0.9, zorder=2, label="centerline")
    sf = track.get("start_finish")
    if sf:
        ax.plot([sf[0][0], sf[1][0]], [sf[0][1], sf[1][1]], "-", color="k", linewidth=2.0, zorder=4,
                label="start/finish")
    for g in track.get("sectors", []):
        ax.plot([g[0][0], g[1][0]], [g[0][1], g[1][1]], "-", color="0.3", linewidth=1.2, zorder=4)
    st = track.get("start")
    if st:
        L = 2.5
        ax.annotate("", xy=(st["x"] + L * math.cos(st["yaw"]), st["y"] + L * math.sin(st["yaw"])),
                    xytext=(st["x"], st["y"]),
                    arrowprops=dict(arrowstyle="-|>", color="green", linewidth=2.0), zorder=5)
        ax.plot([st["x"]], [st["y"]], "o", color="green", markersize=4, zorder=5, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, linewidth=0.3)


def main(argv):
    if len(argv) != 3:
        print("usage: track_plot.py TRACK.json OUT.png", file=sys.stderr)
        return 2
    with open(argv[1]) as f:
        track = json.load(f)
    fig, ax = plt.subplots(figsize=(9, 8))
    draw_track(ax, track)
    ax.set_title(f"{track['name']} ({track['kind']}, {track['length_m']:.1f} m)")
    ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    fig.savefig(argv[2], dpi=130)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
