import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
import hexafly
import hexafly.gym as hg
from gymnasium.utils.env_checker import check_env


def test_check_env_passes_without_a_warning():
    import warnings

    for action in ["symmetric", "collective"]:
        env = hg.AltitudeEnv(action=action)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env, skip_render_check=True)


def test_the_symmetric_action_maps_onto_the_collective():
    a = hg.AltitudeEnv({"duration": 1.0, "reference": {"kind": "constant", "level": 0.0}})
    b = hg.AltitudeEnv({"duration": 1.0, "reference": {"kind": "constant", "level": 0.0}}, action="collective")
    assert a.action_space.low[0] == -1.0 and b.action_space.low[0] == 0.0
    a.reset(seed=0)
    b.reset(seed=0)
    for u in [0.2, 0.7, 1.0, 0.0]:
        oa, ra, *_ = a.step(np.array([2 * u - 1], dtype=np.float32))
        ob, rb, *_ = b.step(np.array([u], dtype=np.float32))
        # Equal up to the float32 rounding of the two actions.
        np.testing.assert_allclose(oa, ob, rtol=0, atol=1e-6)
        assert ra == pytest.approx(rb, abs=1e-6)
    with pytest.raises(ValueError, match="action should be one of symmetric, collective"):
        hg.AltitudeEnv(action="discrete")


def test_registered_and_made_by_name():
    env = gym.make("hexafly/Altitude-v0")
    obs, info = env.reset(seed=0)
    assert obs.shape == (6,) and obs[0] == 1.0 and obs[4] == 1.0  # e = h_d = 1 m at t = 0


def test_hover_collective_holds_and_the_reward_is_the_documented_one():
    env = hg.AltitudeEnv({"duration": 2.0, "reference": {"kind": "constant", "level": 0.0}})
    env.reset(seed=0)
    total, steps = 0.0, 0
    while True:
        obs, r, term, trunc, _ = env.step(env.hover_action)
        total += r
        steps += 1
        # −(e² + 0.1 Δu²); the first step's Δu is 0 (it starts trimmed).
        assert r == pytest.approx(-(obs[0] ** 2), abs=1e-9)
        if term or trunc:
            break
    assert trunc and not term and steps == 200
    assert total > -1e-3


def test_a_crash_terminates_with_the_penalty():
    env = hg.AltitudeEnv({"duration": 20.0, "reference": {"kind": "constant", "level": 0.0}})
    env.reset(seed=0)
    for _ in range(2000):
        _, r, term, trunc, _ = env.step(np.array([-1.0], dtype=np.float32))  # u = 0
        if term:
            break
    assert term and r == -100.0


def test_seeding_makes_noisy_episodes_repeatable(root):
    env = hg.AltitudeEnv(root / "scenarios" / "noisy-sensors.toml")
    def episode(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(100):
            obs, *_ = env.step(np.array([0.5], dtype=np.float32))
            out.append(obs)
        return np.array(out)
    a, b, c = episode(7), episode(7), episode(8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_the_vector_env_steps_many_vehicles_and_resets_finished_ones():
    venv = hg.AltitudeVectorEnv(
        num_envs=16, scenario={"duration": 0.5, "reference": {"kind": "constant", "level": 1.0}}, action="collective"
    )
    obs, _ = venv.reset(seed=1)
    assert obs.shape == (16, 6)
    for k in range(50):
        obs, rew, term, trunc, info = venv.step(np.full((16, 1), 0.6, dtype=np.float32))
        assert obs.shape == (16, 6) and rew.shape == (16,)
    assert trunc.all() and "final_obs" in info and info["final_obs"].shape == (16, 6)
    # The new episodes start where the first did.
    np.testing.assert_array_equal(obs[:, 4], np.ones(16))
    with pytest.raises(ValueError, match="actions should have length 16"):
        venv._core.step(np.zeros(3))


def test_gymnasium_makes_the_env_from_the_module_prefix_without_an_import():
    import subprocess
    import sys

    code = "import gymnasium as gym; e = gym.make('hexafly:hexafly/Altitude-v0'); o, _ = e.reset(seed=0); print(len(o))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "6", out.stderr
