#!/usr/bin/python3
"""One Markdown table row per `occplan train` run, for models/README.md.

  scripts/summarize_training.py LABEL=RUN_DIR [LABEL=RUN_DIR ...]

Columns: steps, samples, wall time, the training loss terms averaged over the last 100 steps,
and the last validation's loss terms and positives per hidden agent (docs/training.md).
"""

import csv
import os
import sys


def main():
    terms = ["total", "classification", "position", "heading", "trajectory", "mode"]
    print("| model | steps | samples | wall time | train (last 100 steps): " + " / ".join(terms) +
          " | validation: " + " / ".join(terms) + " | positives per hidden agent |")
    print("|---|---|---|---|---|---|---|")
    for spec in sys.argv[1:]:
        label, _, run = spec.partition("=")
        rows = list(csv.DictReader(open(os.path.join(run, "train_log.csv"), newline="")))
        train = [r for r in rows if r["kind"] == "train"]
        validation = [r for r in rows if r["kind"] == "validation"]
        if not train:
            sys.exit(f"summarize_training: {run} has no training rows")
        last = train[-100:]
        mean = {t: sum(float(r[t]) for r in last) / len(last) for t in terms}
        samples = sum(int(r["samples"]) for r in train)
        hours = float(train[-1]["elapsed_s"]) / 3600.0
        v = validation[-1] if validation else None
        vtext = " / ".join(f"{float(v[t]):.3f}" for t in terms) if v else "-"
        ptext = f"{float(v['positives_per_hidden_agent']):.2f} (step {v['step']})" if v else "-"
        print(f"| {label} | {train[-1]['step']} | {samples:,} | {hours:.2f} h | " +
              " / ".join(f"{mean[t]:.3f}" for t in terms) + f" | {vtext} | {ptext} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
