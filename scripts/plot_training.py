#!/usr/bin/python3
"""Training curves of one or more `occplan train` runs as one picture.

  scripts/plot_training.py LABEL=RUN_DIR_OR_CSV[+RUN_DIR_OR_CSV...] [LABEL=...] --out curves.png

Reads each run's train_log.csv (docs/training.md) and draws, per run: the training loss terms
(moving average over 100 steps) and the validation loss, and the validation positives per hidden
agent (how many grid anchors above 0.5 there are per hidden agent; 1 is the ideal of one
prediction per agent). `A+B` draws run B (a fine-tune `--init-from` A's checkpoint, which counts its
own steps from 0) after run A, its steps shifted by A's last step, with a vertical line where B
starts. Needs Debian's python3-matplotlib (scripts/install-deps.sh).
"""

import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_one(path):
    if os.path.isdir(path):
        path = os.path.join(path, "train_log.csv")
    train, validation = [], []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            (train if row["kind"] == "train" else validation).append(row)
    if not train:
        sys.exit(f"plot_training: {path} has no training rows")
    return train, validation


def read(spec):
    """Rows of one run or of runs continued one from another ('A+B'), steps made continuous."""
    train, validation, starts, offset = [], [], [], 0
    for path in spec.split("+"):
        t, v = read_one(path)
        for row in t + v:
            row["step"] = str(int(row["step"]) + offset)
        if offset:
            starts.append(offset)
        train += t
        validation += v
        offset = int(t[-1]["step"])
    return train, validation, starts


def moving_average(values, window):
    out, total = [], 0.0
    for i, v in enumerate(values):
        total += v
        if i >= window:
            total -= values[i - window]
        out.append(total / min(i + 1, window))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="LABEL=PATH (a run directory or its CSV; A+B: B continued from A)")
    parser.add_argument("--out", required=True)
    parser.add_argument("--window", type=int, default=100)
    args = parser.parse_args()
    runs = []
    for spec in args.runs:
        label, _, path = spec.partition("=")
        if not path:
            sys.exit(f"plot_training: '{spec}' is not LABEL=PATH")
        runs.append((label, *read(path)))

    terms = ["total", "classification", "position", "heading", "trajectory", "mode"]
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (label, train, validation, starts) in enumerate(runs):
        c = colours[k % len(colours)]
        for start in starts:
            for ax in axes:
                ax.axvline(start, color=c, linewidth=0.8, linestyle=":")
        steps = [int(r["step"]) for r in train]
        axes[0].plot(steps, moving_average([float(r["total"]) for r in train], args.window),
                     color=c, label=f"{label} train (avg {args.window})")
        if validation:
            vs = [int(r["step"]) for r in validation]
            axes[0].plot(vs, [float(r["total"]) for r in validation], "o--", color=c,
                         label=f"{label} validation")
            axes[2].plot(vs, [float(r["positives_per_hidden_agent"]) for r in validation], "o-",
                         color=c, label=label)
        for j, term in enumerate(terms[1:]):
            values = [float(r[term]) for r in train]
            if max(values) == 0.0:
                continue  # a term the variant does not have
            axes[1].plot(steps, moving_average(values, args.window), color=c,
                         linestyle=["-", "--", ":", "-.", (0, (1, 3))][j],
                         label=f"{label} {term}")
    axes[0].set_title("loss")
    axes[1].set_title(f"training loss terms (avg {args.window} steps)")
    axes[2].set_title("validation: grid anchors > 0.5 per hidden agent")
    axes[2].axhline(1.0, color="grey", linewidth=0.8)
    for ax in axes:
        ax.set_xlabel("step")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_yscale("log")
    axes[1].set_yscale("log")
    fig.tight_layout()
    tmp = args.out + ".tmp.png"
    fig.savefig(tmp, dpi=100)
    os.replace(tmp, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
