#!/usr/bin/env python3
"""GENEFIS's benchmark suite beside eFS (evolvingfuzzysystems 0.1.5), outside CI.

Setup, in a venv of its own (eFS needs numpy < 2.4):

    python3 -m venv efs && efs/bin/pip install evolvingfuzzysystems==0.1.5 numpy==2.3.5
    efs/bin/python crates/lab/bench/efs_compare.py [--hexafly target/release/hexafly]

It writes the suite's data with `hexafly learn-suite --data DIR` (the same
series and splits GENEFIS is scored on), runs `hexafly learn` on each entry,
then ePL-KRLS-DISCO and exTS with their default parameters, each fitted in
one pass on the training file and scored frozen on the test file: NDEI =
RMSE / standard deviation of the test target. eFS asks for data in [0, 1],
so inputs and target are min-max scaled with the training file's ranges
(predictions scaled back); each eFS model also runs on the raw data.
GENEFIS gets the raw data. Prints a Markdown
table with NDEI, final rules and training samples per second.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ENTRIES = ["mackey-glass-85", "mackey-glass-6", "plant", "friedman-4", "shift"]


def load(path):
    a = np.loadtxt(path, delimiter=",", skiprows=1)
    return a[:, :-1], a[:, -1]


def ndei(y, p):
    return float(np.sqrt(np.mean((y - p) ** 2)) / np.std(y))


def run_efs(model, Xtr, ytr, Xte, yte, scale=True):
    lo, hi = Xtr.min(0), Xtr.max(0)
    ylo, yhi = ytr.min(), ytr.max()
    if not scale:
        lo, hi, ylo, yhi = np.zeros_like(lo), np.ones_like(hi), 0.0, 1.0
    sx = lambda X: (X - lo) / np.where(hi > lo, hi - lo, 1.0)
    t = time.perf_counter()
    model.fit(sx(Xtr), (ytr - ylo) / (yhi - ylo))
    rate = len(ytr) / (time.perf_counter() - t)
    p = np.asarray(model.predict(sx(Xte))).ravel() * (yhi - ylo) + ylo
    return ndei(yte, p), int(model.n_rules()), rate


def main():
    ap = argparse.ArgumentParser()
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--hexafly", default=os.path.join(here, "..", "..", "..", "target", "release", "hexafly"))
    args = ap.parse_args()
    from evolvingfuzzysystems.eFS import ePL_KRLS_DISCO, exTS

    with tempfile.TemporaryDirectory() as d:
        subprocess.run([args.hexafly, "learn-suite", "--data", d], check=True, capture_output=True)
        print("| entry | GENEFIS | ePL-KRLS-DISCO, scaled | ePL-KRLS-DISCO, raw | exTS, scaled | exTS, raw |")
        print("|---|---|---|---|---|---|")
        for e in ENTRIES:
            tr, te = os.path.join(d, f"{e}-train.csv"), os.path.join(d, f"{e}-test.csv")
            out = subprocess.run(
                [args.hexafly, "learn", "--train", tr, "--test", te, "--json", "--out", os.path.join(d, "o")],
                check=True, capture_output=True, text=True,
            ).stdout
            g = json.loads(out)
            Xtr, ytr = load(tr)
            Xte, yte = load(te)
            cells = [f"{g['ndei_frozen']:.4f} ({g['rules_final']}, {g['samples_per_s']:,.0f})"]
            for make, scale in ((ePL_KRLS_DISCO, True), (ePL_KRLS_DISCO, False), (exTS, True), (exTS, False)):
                try:
                    n, r, rate = run_efs(make(), Xtr, ytr, Xte, yte, scale)
                    cells.append(f"{n:.4f} ({r}, {rate:,.0f})")
                except Exception as ex:  # report, do not hide
                    cells.append(f"failed: {type(ex).__name__}: {ex}")
            print(f"| {e} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
