#!/usr/bin/python3
"""Fig. 6/7-style plots of paper_experiments' time series.

    paper_experiments --csv-dir DIR
    /usr/bin/python3 examples/plot_experiments.py DIR [OUT_DIR]

Reads DIR/E*_timeseries.csv (columns experiment, condition, run, t, x, y, z,
y_ref, z_ref, in_metric) and writes OUT_DIR/E*.png (OUT_DIR defaults to DIR):
altitude against time, the mean over the runs as a line and +-1 standard
deviation as a band, one colour per condition, the reference dashed and the
samples the metric uses shaded. E2 adds the y position. E4's missions differ
in length, so each condition's first run has its own plots, drawn by
examples/plot_coat_panel.py into OUT_DIR/E4_<condition>/ (top-down path,
height with the stages shaded, deposit map). Uses Debian's python3-matplotlib with
the Agg backend (no display needed); no numpy.
"""
import csv
import glob
import math
import os
import sys
from collections import OrderedDict, defaultdict

import matplotlib

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import plot_coat_panel  # noqa: E402  (examples/plot_coat_panel.py)

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLOURS = {"comp_on": "tab:blue", "comp_off": "tab:red",
           "comp_on_constant_flow": "tab:orange", "comp_on_blowdown": "tab:green",
           "comp_on_thrust_corrected": "tab:purple"}
TITLES = {
    "E1": "E1: line along x, 25 cm over a flat panel (GE comp on/off)",
    "E2": "E2: hover 25 cm above a 12.4 deg panel (GE comp on/off)",
    "E3": "E3: hover while the tank is released (mass comp on/off)",
}


def load(path):
    """condition -> run -> list of rows (dicts of floats), in file order."""
    data = OrderedDict()
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            runs = data.setdefault(row["condition"], defaultdict(list))
            runs[int(row["run"])].append({k: float(row[k]) for k in
                                          ("t", "x", "y", "z", "y_ref", "z_ref", "in_metric")})
    return data


def mean_band(runs, key):
    """Per-sample mean and standard deviation over runs (same time grid)."""
    n = min(len(r) for r in runs)
    t = [runs[0][i]["t"] for i in range(n)]
    mean, sd = [], []
    for i in range(n):
        v = [r[i][key] for r in runs]
        m = sum(v) / len(v)
        mean.append(m)
        sd.append(math.sqrt(sum((x - m) ** 2 for x in v) / len(v)))
    return t, mean, sd


def shade_metric(ax, run):
    """Shades the time spans whose samples the metric uses."""
    start = None
    for q in run + [{"t": run[-1]["t"], "in_metric": 0.0}]:
        if q["in_metric"] > 0.5 and start is None:
            start = q["t"]
        elif q["in_metric"] < 0.5 and start is not None:
            ax.axvspan(start, q["t"], color="0.92", zorder=0)
            start = None


def plot(experiment, data, out_dir):
    keys = ["z"] + (["y"] if experiment == "E2" else [])
    fig, axes = plt.subplots(len(keys), 1, figsize=(8, 3.2 * len(keys)), sharex=True, squeeze=False)
    for ax, key in zip(axes[:, 0], keys):
        first = next(iter(data.values()))
        shade_metric(ax, first[min(first)])
        for condition, runs_by_id in data.items():
            runs = [runs_by_id[k] for k in sorted(runs_by_id)]
            t, m, sd = mean_band(runs, key)
            c = COLOURS.get(condition, None)
            ax.plot(t, [100 * v for v in m], color=c, lw=1.3, label=f"{condition} ({len(runs)} runs)")
            ax.fill_between(t, [100 * (a - b) for a, b in zip(m, sd)],
                            [100 * (a + b) for a, b in zip(m, sd)], color=c, alpha=0.25, lw=0)
        t, ref, _ = mean_band([first[min(first)]], key + "_ref")
        ax.plot(t, [100 * v for v in ref], "k--", lw=1, label="reference")
        ax.set_ylabel(f"{key} [cm]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[0, 0].set_title(TITLES.get(experiment, experiment) + "\n(shaded: samples in the metric)",
                         fontsize=10)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    path = os.path.join(out_dir, f"{experiment}.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv):
    if len(argv) < 2:
        print(__doc__)
        return 2
    src = argv[1]
    out = argv[2] if len(argv) > 2 else src
    os.makedirs(out, exist_ok=True)
    files = sorted(glob.glob(os.path.join(src, "E*_timeseries.csv")))
    missions = sorted(glob.glob(os.path.join(src, "E4_*", "timeseries.csv")))
    if not files and not missions:
        print(f"no E*_timeseries.csv or E4_*/timeseries.csv in {src}", file=sys.stderr)
        return 1
    for path in files:
        experiment = os.path.basename(path).split("_")[0]
        print(plot(experiment, load(path), out))
    for path in missions:
        run_dir = os.path.dirname(path)
        run_out = os.path.join(out, os.path.basename(run_dir))
        os.makedirs(run_out, exist_ok=True)
        plot_coat_panel.plot_run(run_dir, "E4 " + os.path.basename(run_dir)[3:], run_out)
        print(os.path.join(run_out, "deposit.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
