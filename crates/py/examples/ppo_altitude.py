#!/usr/bin/env python3
"""PPO (Stable-Baselines3) learns to hover and track on ``hexafly/Altitude-v0``.

The default task: hold 1 m above the start, then 2 m from 5 s, for 20 s
(2 000 control samples at 100 Hz). PPO commands the collective from the
observation ``[e, ė, h, ḣ, h_d, ḣ_d]``; the reward is minus the time
integral of the squared error (and a little of the command's change), so
an episode's return is ``−∫(e² + 0.1 Δu²) dt`` in m²·s and holding hover
scores −65.

It prints the learning curve, plots it and the learned flight beside the
G-controller's on the same reference, and compares the tracking:
RMSE of the learned policy (deterministic), of holding hover, and of the
G-controller (`hexafly.fly`, the same 20 s).

Needs the ``[rl]`` extra: ``pip install "./crates/py[rl]"``.
Usage: ``python crates/py/examples/ppo_altitude.py [--steps N] [--out FILE.png]``.
An existing FILE.png is replaced only when it is a figure hexafly wrote
there, unchanged (``hexafly.save_figure``); anything else is refused before
the training starts, with exit status 2.
The default 400 000 samples take about 45 s on two cores (SB3's CPU
PyTorch, 8 envs, about 9 000 samples/s).
"""

from __future__ import annotations

import argparse
import time
from typing import List, Tuple

import gymnasium as gym
import numpy as np

import hexafly
import hexafly.gym  # noqa: F401  (registers hexafly/Altitude-v0)
from hexafly._scenario import DEFAULT_SCENARIO


def train(steps: int, seed: int = 0, n_envs: int = 8):
    """PPO on ``n_envs`` copies of the task for ``steps`` samples; returns
    the model and the learning curve, (samples so far, mean episode return)
    after each rollout."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    class Curve(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.points: List[Tuple[int, float]] = []
            self.returns: List[float] = []

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                ep = info.get("episode")
                if ep is not None:
                    self.returns.append(float(ep["r"]))
            return True

        def _on_rollout_end(self) -> None:
            if self.returns:
                self.points.append((self.num_timesteps, float(np.mean(self.returns[-16:]))))

    venv = DummyVecEnv([lambda: Monitor(gym.make("hexafly/Altitude-v0")) for _ in range(n_envs)])
    venv.seed(seed)
    # Episodes are 2 000 samples long: a long horizon (γ close to 1) and
    # rollouts of one episode per env.
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=2000,
        batch_size=500,
        gamma=0.995,
        gae_lambda=0.95,
        learning_rate=3e-4,
        ent_coef=0.0,
        seed=seed,
        device="cpu",
        verbose=0,
    )
    curve = Curve()
    model.learn(total_timesteps=steps, callback=curve)
    return model, curve.points


def episode(policy, seed: int = 1) -> Tuple[float, float, np.ndarray, np.ndarray]:
    """One episode of ``policy(obs) -> action``: the return, the RMSE of the
    (noise-free) measured error, the time and the altitude."""
    env = gym.make("hexafly/Altitude-v0")
    obs, info = env.reset(seed=seed)
    total, errors, t, h = 0.0, [], [], []
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(policy(obs))
        total += r
        errors.append(obs[0])
        t.append(info["t"])
        h.append(obs[2])
        done = term or trunc
    return total, float(np.sqrt(np.mean(np.square(errors)))), np.array(t), np.array(h)


def hover_policy():
    """The constant policy that commands the hover collective."""
    a = gym.make("hexafly/Altitude-v0").unwrapped.hover_action
    return lambda obs: a


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=400_000, help="training samples (default 400 000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="ppo_altitude.png", help="the figure (PNG)")
    a = ap.parse_args()
    try:  # before minutes of training, not after
        hexafly.check_figure_path(a.out)
    except (FileExistsError, ValueError) as e:
        ap.exit(2, f"ppo_altitude.py: {e}\n")

    start = time.time()
    model, curve = train(a.steps, a.seed)
    took = time.time() - start
    print(f"trained PPO for {a.steps} samples in {took:.0f} s")
    for n, r in curve:
        print(f"  after {n:>7} samples: mean episode return {r:9.1f}")

    learned = lambda obs: model.predict(obs, deterministic=True)[0]  # noqa: E731
    r_ppo, e_ppo, t, h_ppo = episode(learned)
    r_hover, e_hover, _, _ = episode(hover_policy())
    g = hexafly.fly(DEFAULT_SCENARIO, controller="g-controller")
    e_g = float(np.sqrt(np.mean((g["h_ref_m"] - g["h_m"]) ** 2)))
    print(f"{'policy':<14} {'return':>9} {'RMSE m':>8}")
    print(f"{'PPO':<14} {r_ppo:9.2f} {e_ppo:8.4f}")
    print(f"{'hover':<14} {r_hover:9.2f} {e_hover:8.4f}")
    print(f"{'g-controller':<14} {'':>9} {e_g:8.4f}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(8, 7))
    if curve:
        n, r = zip(*curve)
        ax[0].plot(n, r, "o-", label="PPO, mean return of the last 16 episodes")
    ax[0].axhline(r_hover, color="k", ls=":", label="holding hover")
    ax[0].set_xlabel("training samples")
    ax[0].set_ylabel("episode return (m²·s)")
    ax[0].legend(loc="lower right")
    ax[1].plot(g["t_s"], g["h_ref_m"], "k--", label="reference")
    ax[1].plot(g["t_s"], g["h_m"], label=f"g-controller (RMSE {e_g:.3f} m)")
    ax[1].plot(t, h_ppo, label=f"PPO (RMSE {e_ppo:.3f} m)")
    ax[1].set_xlabel("time (s)")
    ax[1].set_ylabel("h − h0 (m)")
    ax[1].legend(loc="lower right")
    fig.tight_layout()
    hexafly.save_figure(fig, a.out, dpi=100)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
