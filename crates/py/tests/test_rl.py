"""The Stable-Baselines3 example (`examples/ppo_altitude.py`) trains a
policy that tracks better than holding hover (needs the ``[rl]`` extra)."""

import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")


def _example():
    path = Path(__file__).resolve().parents[1] / "examples" / "ppo_altitude.py"
    spec = importlib.util.spec_from_file_location("ppo_altitude", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_ppo_learns_to_track_better_than_holding_hover():
    ex = _example()
    # 300 000 samples: about 35 s on two cores; on the default step the
    # learned return passes hover's (−65) after about 220 000.
    model, curve = ex.train(300_000, seed=0)
    assert len(curve) >= 10 and curve[-1][1] > curve[0][1], curve
    learned = lambda obs: model.predict(obs, deterministic=True)[0]  # noqa: E731
    r_ppo, e_ppo, _, _ = ex.episode(learned)
    r_hover, e_hover, _, _ = ex.episode(ex.hover_policy())
    assert r_hover == pytest.approx(-65.0, rel=1e-3)
    assert r_ppo > r_hover and e_ppo < e_hover, (r_ppo, e_ppo, r_hover, e_hover)
