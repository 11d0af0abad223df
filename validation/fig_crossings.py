"""Crossing times of a Fig. results folder against the h, τ → 0 limits of validation/time_accuracy_space.md.

    python validation/fig_crossings.py runs/fig_results_accurate

Reads ``<folder>/<model>/energy.csv`` (t, U_H of every accepted step), reads t(17), t(11.5), t(10) off a cubic
spline (as validation/time_accuracy.py does) and prints their relative deviations from the limits, plus the steps.
"""
from __future__ import annotations

import csv
import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from time_accuracy import _answer  # noqa: E402

NAMES = {"be": "be", "lh": "lh", "nsh_sym": "nsh", "nsh_asym": "nsh_asym"}


def limits() -> dict[str, np.ndarray]:
    text = (Path(__file__).resolve().parent / "time_accuracy_space.md").read_text()
    out = {}
    for m in re.finditer(r"^\| (\w+) \| limit \|  \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|", text, re.M):
        out[m.group(1)] = np.array([float(m.group(i)) for i in (2, 3, 4)])
    return out


def main(folder: str) -> int:
    lim = limits()
    worst = 0.0
    for run, model in NAMES.items():
        f = Path(folder) / run / "energy.csv"
        if not f.exists():
            sys.exit(f"fig_crossings: {f} not found (run `lipidflow figure results --out {folder}` first)")
        with f.open() as fh:
            rows = list(csv.DictReader(fh))
        h = np.array([[float(r["t"]), float(r["U_H"])] for r in rows])
        tc = _answer(h, ())
        dev = np.abs(tc - lim[model]) / lim[model]
        worst = max(worst, float(dev.max()))
        print(f"| {run} | {len(rows) - 1} | " + " | ".join(f"{x:.4f}" for x in tc) + " | " +
              " | ".join(f"{x:.4f}" for x in lim[model]) + f" | {dev.max():.2%} |")
    print(f"largest deviation: {worst:.2%}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
