#!/usr/bin/env python3
"""Train GENEFIS on a stream, then fly the G-controller against the tuned PID.

1. A Mackey–Glass series (τ = 17) as a stream: predict x(t+6) from
   x(t−18), x(t−12), x(t−6), x(t); learned in one pass (partial_fit on
   chunks, as data would arrive), scored frozen on later data.
2. The G-controller and pid-tuned fly a sine with moderate turbulence and a
   payload step, through `hexafly.fly` with a scenario dict.

Writes stream_and_flight.png (matplotlib) in the working folder and prints
the scores. Usage: python examples/stream_and_flight.py [OUT.png]. An
existing OUT.png is replaced only when it is a figure hexafly wrote there,
unchanged (``hexafly.save_figure``); anything else stops the script before
any work, with exit status 2.
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import hexafly


def mackey_glass(n, tau=17.0, dt=0.1):
    lag = int(tau / dt)
    x = np.full(n * 10 + lag + 1, 1.2)
    for i in range(lag, len(x) - 1):
        x[i + 1] = x[i] + dt * (0.2 * x[i - lag] / (1 + x[i - lag] ** 10) - 0.1 * x[i])
    return x[lag::10][:n]


def main(out="stream_and_flight.png"):
    try:
        hexafly.check_figure_path(out)
    except (FileExistsError, ValueError) as e:
        print(f"stream_and_flight.py: {e}", file=sys.stderr)
        sys.exit(2)
    s = mackey_glass(3200)
    X = np.stack([s[0:-24], s[6:-18], s[12:-12], s[18:-6]], axis=1)
    y = s[24:]
    train, test = slice(0, 2500), slice(2600, 3100)
    model = hexafly.Genefis()
    for start in range(0, 2500, 250):  # the stream arrives in chunks
        model.partial_fit(X[start:start + 250], y[start:start + 250])
    pred = model.predict(X[test])
    ndei = np.sqrt(np.mean((pred - y[test]) ** 2)) / np.std(y[test])
    print(f"GENEFIS on Mackey–Glass (6 steps ahead): NDEI {ndei:.3f} frozen, {model.n_rules_} rules")

    scenario = {
        "name": "sine-wind-payload",
        "duration": 30.0,
        "controllers": ["g-controller", "pid-tuned"],
        "reference": {"kind": "sine", "amplitude": 2.0, "freq": 0.1},
        "wind": {"turbulence": "moderate", "seed": 4},
        "payload": {"time": 15.0, "mass": 1.0},
    }
    flights = hexafly.fly(scenario)
    for name, f in flights.items():
        rmse = np.sqrt(np.mean((f["h_ref_m"] - f["h_m"]) ** 2))
        print(f"{name:<13} RMSE {rmse:.3f} m ({f['status']})")

    fig, ax = plt.subplots(3, 1, figsize=(9, 9))
    ax[0].plot(y[test], "k--", label="Mackey–Glass")
    ax[0].plot(pred, "r", label=f"GENEFIS (NDEI {ndei:.3f})")
    ax[0].set_xlabel("sample")
    ax[0].legend(loc="upper right")
    g = flights["g-controller"]
    ax[1].plot(g["t_s"], g["h_ref_m"], "k--", label="reference")
    for name, f in flights.items():
        ax[1].plot(f["t_s"], f["h_m"], label=name)
        ax[2].plot(f["t_s"], f["u"], label=name)
    ax[1].set_ylabel("h − h0 (m)")
    ax[2].set_ylabel("collective")
    ax[2].set_xlabel("time (s)")
    for a in ax[1:]:
        a.legend(loc="upper right")
    fig.tight_layout()
    hexafly.save_figure(fig, out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
