#!/usr/bin/env python3
"""Plots of one coat_panel run: top-down path over the panel, height against
time with the mission stages shaded, and the deposit map.

usage: plot_coat_panel.py DIR   (the --csv-dir of coat_panel; writes DIR/*.png)
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STAGES = ["idle", "takeoff", "search", "approach", "coat", "return", "land", "hold", "abort"]
COLOURS = ["#ffffff", "#dde8f5", "#e8f5dd", "#f5f0dd", "#f5dddd", "#e5ddf5", "#ddf5f3", "#eeeeee", "#ffb0b0"]


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def plot_run(d, title="coat_panel", out=None):
    """Writes path_top.png, z_time.png and deposit.png from d's CSV files into out (default d)."""
    out = out or d
    ts = read(f"{d}/timeseries.csv")
    panel = read(f"{d}/panel.csv")
    dep = read(f"{d}/deposit.csv")
    col = lambda k: [float(r[k]) for r in ts]
    t = col("t_s")
    px = [float(c["x"]) for c in panel] + [float(panel[0]["x"])]
    py = [float(c["y"]) for c in panel] + [float(panel[0]["y"])]

    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(px, py, "k-", lw=1.5, label="true panel")
    ax.plot(col("x_ref"), col("y_ref"), "-", color="0.6", lw=0.8, label="plan")
    ax.plot(col("x"), col("y"), "-", color="tab:blue", lw=0.8, label="flown (truth)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best")
    ax.set_title(f"{title}: path, top view")
    fig.tight_layout()
    fig.savefig(f"{out}/path_top.png", dpi=130)

    fig, ax = plt.subplots(figsize=(10, 4))
    stage = [int(r["stage"]) for r in ts]
    start = 0
    for i in range(1, len(stage) + 1):
        if i == len(stage) or stage[i] != stage[start]:
            s = stage[start]
            ax.axvspan(t[start], t[i - 1], color=COLOURS[s], lw=0)
            if t[i - 1] - t[start] > 3:
                ax.text(0.5 * (t[start] + t[i - 1]), 0.02, STAGES[s], ha="center", fontsize=8,
                        transform=ax.get_xaxis_transform())
            start = i
    ax.plot(t, col("z_ref"), "-", color="0.5", lw=1, label="setpoint")
    ax.plot(t, col("z"), "-", color="tab:blue", lw=1, label="truth")
    ax.plot(t, col("z_est"), "--", color="tab:orange", lw=0.8, label="estimate")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"{title}: height, stages shaded")
    ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(f"{out}/z_time.png", dpi=130)

    fig, ax = plt.subplots(figsize=(6, 6))
    sc = ax.scatter([float(r["x"]) for r in dep], [float(r["y"]) for r in dep],
                    c=[min(float(r["film_um"]), 300.0) for r in dep], s=1.0, marker="s", cmap="viridis")
    fig.colorbar(sc, ax=ax, label="film thickness (um, clipped at 300)")
    ax.plot(px, py, "k-", lw=1)
    ax.set_aspect("equal")
    ax.set_title(f"{title}: deposit on the true panel")
    fig.tight_layout()
    fig.savefig(f"{out}/deposit.png", dpi=130)
    plt.close("all")


def main():
    if len(sys.argv) != 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(sys.argv) == 2 else 2
    plot_run(sys.argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main())
