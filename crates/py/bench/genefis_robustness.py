#!/usr/bin/env python3
"""GENEFIS's frozen-test NDEI under small perturbations of its defaults, with
and without premise input weighting and the fresh layout at the input
relevance's first verdict, on the suite's entries, on four
streams the defaults were not chosen on, and on the suite's drift stream
and two abrupt-drift streams it was not chosen on (outside CI; about 8
minutes).

The structure learning is path dependent: a 1 % change of the resolution
or the coverage can move a single run's NDEI by 10-60 %. A single run is
therefore a weak basis for comparing mechanisms; this script reports the
mean, median and range over eight perturbations (the default among them),
and the drift stream's ratio (prequential RMSE 500 samples after a
1000-sample window past the change, over the 500 before it).

Usage: python crates/py/bench/genefis_robustness.py
(HEXAFLY_BIN: the command line, default target/release/hexafly)
"""

import os
import pathlib
import subprocess
import tempfile

import numpy as np

import hexafly

ROOT = pathlib.Path(__file__).resolve().parents[3]
BIN = os.environ.get("HEXAFLY_BIN", str(ROOT / "target" / "release" / "hexafly"))
PERTURBATIONS = [
    dict(),
    dict(resolution=0.149),
    dict(resolution=0.151),
    dict(resolution=0.145),
    dict(coverage=1.49),
    dict(coverage=1.51),
    dict(coverage=1.55),
    dict(utility_window=990),
]
#: The columns: two ablations and the defaults, each over the perturbations
#: (cells: mean / median [min, max]).
SETUPS = [
    ("weighting off", dict(input_weighting=False)),
    ("fresh layout off", dict(fresh_layout=False)),
    ("default", dict()),
]


def ndei(p, y):
    return float(np.sqrt(np.mean((p - y) ** 2)) / np.std(y))


def unseen(rng):
    """Streams the defaults were not chosen on."""
    sets = {}
    # Hénon map, one step ahead, from noisy delays.
    x = np.zeros(3502)
    x[0] = x[1] = 0.1
    for t in range(2, len(x)):
        x[t] = 1 - 1.4 * x[t - 1] ** 2 + 0.3 * x[t - 2]
    X = np.c_[x[1:-1], x[:-2]] + rng.normal(0, 0.01, (3500, 2))
    y = x[2:]
    sets["henon"] = (X[:3000], y[:3000], X[3000:], y[3000:])
    # Five inputs, two of them interacting, three linear.
    X = rng.uniform(-1, 1, (4000, 5))
    f = lambda X: np.sin(2 * X[:, 0]) * X[:, 1] + 0.8 * X[:, 2] - 0.5 * X[:, 3] + 0.3 * X[:, 4]
    sets["mixed-5"] = (X[:3000], f(X[:3000]) + rng.normal(0, 0.05, 3000), X[3000:], f(X[3000:]))
    # A radial sinc: every input matters equally.
    X = rng.uniform(-3, 3, (4000, 2))
    g = lambda X: np.sinc(np.sqrt((X**2).sum(1)) / np.pi)
    sets["sinc-2"] = (X[:3000], g(X[:3000]) + rng.normal(0, 0.02, 3000), X[3000:], g(X[3000:]))

    # Narendra's plant, trained on a random input, tested on a sine.
    def narendra(u):
        y = np.zeros(len(u) + 1)
        for k in range(1, len(u)):
            fu = 0.6 * np.sin(np.pi * u[k]) + 0.3 * np.sin(3 * np.pi * u[k]) + 0.1 * np.sin(5 * np.pi * u[k])
            y[k + 1] = 0.3 * y[k] + 0.6 * y[k - 1] + fu
        return np.c_[y[1:-1], y[:-2], u[1:]], y[2:]

    Xa, ya = narendra(rng.uniform(-1, 1, 5001))
    Xb, yb = narendra(np.sin(2 * np.pi * np.arange(801) / 250))
    sets["narendra-sine"] = (Xa, ya, Xb, yb)
    return sets


def main():
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([BIN, "learn-suite", "--data", d], check=True, capture_output=True)

        def load(n):
            tr = np.loadtxt(f"{d}/{n}-train.csv", delimiter=",", skiprows=1)
            te = np.loadtxt(f"{d}/{n}-test.csv", delimiter=",", skiprows=1)
            return tr[:, :-1], tr[:, -1], te[:, :-1], te[:, -1]

        sets = {n: load(n) for n in ["mackey-glass-85", "mackey-glass-6", "plant", "friedman-4", "shift"]}
        drift = np.loadtxt(f"{d}/drift.csv", delimiter=",", skiprows=1)
    sets.update(unseen(np.random.default_rng(7)))
    print(f"| entry | linear LS | {' | '.join(name for name, _ in SETUPS)} |")
    print("|---|---|" + "---|" * len(SETUPS))
    for name, (X, y, Xt, yt) in sets.items():
        A = np.c_[np.ones(len(X)), X]
        w = np.linalg.lstsq(A, y, rcond=None)[0]
        ls = ndei(np.c_[np.ones(len(Xt)), Xt] @ w, yt)
        cells = []
        for _, setup in SETUPS:
            r = []
            for kw in PERTURBATIONS:
                m = hexafly.Genefis(**setup, **kw)
                m.partial_fit(X, y)
                r.append(ndei(m.predict(Xt), yt))
            r = np.array(r)
            cells.append(f"{r.mean():.4f} / {np.median(r):.4f} [{r.min():.4f}, {r.max():.4f}]")
        print(f"| {name} | {ls:.4f} | {' | '.join(cells)} |", flush=True)
    streams = {"drift ratio": (drift[:, :-1], drift[:, -1])}
    streams.update(unseen_drift(np.random.default_rng(11)))
    for name, (Xd, yd) in streams.items():
        cells = []
        for _, setup in SETUPS:
            r = np.array([drift_ratio(Xd, yd, **setup, **kw) for kw in PERTURBATIONS])
            cells.append(f"{r.mean():.2f} / {np.median(r):.2f} [{r.min():.2f}, {r.max():.2f}]")
        print(f"| {name} | | {' | '.join(cells)} |", flush=True)


def unseen_drift(rng, n=10_000):
    """Abrupt-drift streams the defaults were not chosen on (the change at
    sample 5000, as in the suite's)."""
    at = n // 2
    before = np.arange(n) < at
    # Three inputs; the whole function changes; noise 0.1.
    X = rng.uniform(-1, 1, (n, 3))
    f1 = np.sin(2 * X[:, 0]) + X[:, 1] ** 2 - 0.5 * X[:, 2]
    f2 = np.cos(1.5 * X[:, 1]) * X[:, 0] + 0.7 * X[:, 2] ** 2 - 0.3 * X[:, 0]
    out = {"drift ratio, 3 inputs": (X, np.where(before, f1, f2) + 0.1 * rng.standard_normal(n))}
    # Two inputs; only the half x1 > 0 changes; noise 0.05.
    X = rng.uniform(-1, 1, (n, 2))
    g1 = np.sin(np.pi * X[:, 0]) * X[:, 1]
    g2 = np.where(X[:, 0] > 0, g1 + 0.5 * X[:, 1] ** 2 - 0.3, g1)
    out["drift ratio, half the square"] = (X, np.where(before, g1, g2) + 0.05 * rng.standard_normal(n))
    return out


def drift_ratio(X, y, **kw):
    """Prequential RMSE over the 500 samples after a 1000-sample window
    past the change at the midpoint, over the 500 before it."""
    at = len(y) // 2
    m = hexafly.Genefis(**kw)
    se = np.zeros(len(y))
    m.partial_fit(X[:1], y[:1])
    for i in range(1, len(y)):
        se[i] = (m.predict(X[i : i + 1])[0] - y[i]) ** 2
        m.partial_fit(X[i : i + 1], y[i : i + 1])
    return np.sqrt(se[at + 1000 : at + 1500].mean()) / np.sqrt(se[at - 500 : at].mean())

if __name__ == "__main__":
    main()
