#!/usr/bin/env python3
"""Speed of the Python package, measured from Python (medians of 5 runs).

- AltitudeEnv: environment steps per second, one env (one step = one 100 Hz
  control sample = ten 1 kHz plant steps), through the Gymnasium API.
- AltitudeVectorEnv: vehicle-steps per second, 256 envs stepped per call.
- Genefis.partial_fit on a 100 000-sample batch (4 inputs), against
  `hexafly learn` on the same data as a CSV (its samples_per_s, timed
  around the learning loop alone), as a ratio.

Usage: python bench/bench.py [--quick]   (HEXAFLY_BIN: the command line,
default target/release/hexafly)
"""

import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import hexafly
import hexafly.gym as hg

ROOT = pathlib.Path(__file__).resolve().parents[3]
QUICK = "--quick" in sys.argv
REPS = 3 if QUICK else 5


def median(f):
    return statistics.median(f() for _ in range(REPS))


def env_rate():
    env = hg.AltitudeEnv()
    env.reset(seed=0)
    a = np.array([0.5], dtype=np.float32)
    n = 5000 if QUICK else 20000

    def once():
        t = time.perf_counter()
        for _ in range(n):
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return n / (time.perf_counter() - t)

    return median(once)


def vector_rate(num_envs=256):
    venv = hg.AltitudeVectorEnv(num_envs=num_envs)
    venv.reset(seed=0)
    a = np.full((num_envs, 1), 0.5, dtype=np.float32)
    n = 50 if QUICK else 200

    def once():
        t = time.perf_counter()
        for _ in range(n):
            venv.step(a)
        return n * num_envs / (time.perf_counter() - t)

    return median(once)


def genefis_rates(n=100_000):
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (n, 4))
    y = np.sin(np.pi * X[:, 0]) * X[:, 1] + 0.5 * X[:, 2] ** 2 - 0.3 * X[:, 3]
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "train.csv")
        np.savetxt(path, np.c_[X, y], delimiter=",", header="a,b,c,d,y", comments="", fmt="%.17g")
        Xc = np.loadtxt(path, delimiter=",", skiprows=1)
        Xs, ys = np.ascontiguousarray(Xc[:, :4]), np.ascontiguousarray(Xc[:, 4])

        def py_once():
            g = hexafly.Genefis()
            t = time.perf_counter()
            g.partial_fit(Xs, ys)
            return n / (time.perf_counter() - t)

        binary = os.environ.get("HEXAFLY_BIN") or str(ROOT / "target" / "release" / "hexafly")

        def cli_once():
            out = subprocess.run(
                [binary, "learn", "--train", path, "--json", "--out", os.path.join(d, "o")],
                check=True, capture_output=True, text=True,
            ).stdout
            return json.loads(out)["samples_per_s"]

        return median(py_once), median(cli_once)


def main():
    e = env_rate()
    v = vector_rate()
    p, c = genefis_rates()
    print(f"AltitudeEnv, one env:          {e:12,.0f} steps/s (target ≥ 30,000)")
    print(f"AltitudeVectorEnv, 256 envs:   {v:12,.0f} vehicle-steps/s (target ≥ 300,000)")
    print(f"Genefis.partial_fit, 100k x 4: {p:12,.0f} samples/s")
    print(f"hexafly learn, same data:      {c:12,.0f} samples/s (partial_fit / learn = {p / c:.2f}; target ≥ 0.67)")


if __name__ == "__main__":
    main()
