#!/usr/bin/python3
"""Plot of a `shark batch` folder: summary.png.

Top: each run's total time (laps + penalties), coloured by result, with the
DOO/OC count over the bar; bottom: lateral-error RMS and average speed per
run. Reads DIR/runs.csv. Uses matplotlib from the system python.

    batch_plots.py DIR -> DIR/summary.png
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLOURS = {"pass": "tab:green", "fail": "tab:orange", "error": "tab:red",
           "crash": "tab:purple", "timeout": "tab:gray"}


def main(d):
    with open(os.path.join(d, "runs.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    labels = [(r["candidate"] + " " if r["candidate"] else "") + r["track"] + " s" + r["seed"]
              for r in rows]
    x = range(len(rows))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(max(6.0, 0.45 * len(rows) + 2), 7), sharex=True)
    tot = [float(r["total_time_s"]) for r in rows]
    a1.bar(x, tot, color=[COLOURS.get(r["result"], "black") for r in rows])
    for i, r in enumerate(rows):
        pen = int(r["doo"]) + int(r["oc"])
        if pen or r["result"] != "pass":
            a1.text(i, tot[i], "%s\nDOO %s OC %s" % (r["result"], r["doo"], r["oc"]),
                    ha="center", va="bottom", fontsize=7)
    a1.set_ylabel("total time [s]")
    passed = sum(r["result"] == "pass" for r in rows)
    a1.set_title("%d runs, %d pass (%.0f %%)" % (len(rows), passed, 100.0 * passed / len(rows)))
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in COLOURS.values()]
    a1.legend(handles, COLOURS.keys(), fontsize=7, loc="upper right")
    a2.plot(x, [float(r["lateral_error_rms_m"]) for r in rows], "o-", label="lateral error rms [m]")
    a2.set_ylabel("lateral error rms [m]")
    a3 = a2.twinx()
    a3.plot(x, [float(r["avg_speed_mps"]) for r in rows], "s--", color="tab:red",
            label="avg speed [m/s]")
    a3.set_ylabel("avg speed [m/s]", color="tab:red")
    a2.set_xticks(list(x))
    a2.set_xticklabels(labels, rotation=60, ha="right", fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "summary.png"), dpi=110)


if __name__ == "__main__":
    main(sys.argv[1])
