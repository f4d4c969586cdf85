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
    level = {"duration": 2.0, "reference": {"kind": "constant", "level": 0.0}}
    for form, scale in [("integral", 0.01), ("sample", 1.0)]:
        env = hg.AltitudeEnv(level, reward=form)
        env.reset(seed=0)
        total, steps = 0.0, 0
        while True:
            obs, r, term, trunc, _ = env.step(env.hover_action)
            total += r
            steps += 1
            # −dt (e² + 0.1 Δu²) or −(e² + 0.1 Δu²); the first step's Δu is 0
            # (it starts trimmed).
            assert r == pytest.approx(-scale * obs[0] ** 2, abs=1e-9)
            if term or trunc:
                break
        assert trunc and not term and steps == 200
        assert total > -1e-3
    with pytest.raises(ValueError, match="reward should be one of integral, sample"):
        hg.AltitudeEnv(reward="shaped")


def test_the_return_is_the_integral_of_the_squared_error_and_hover_scores_it():
    # The default step reference (1 m, then 2 m from 5 s) held at hover:
    # the error stays 1 m for 5 s and 2 m for 15 s, ∫e² dt = 5 + 60 = 65.
    env = hg.AltitudeEnv()
    env.reset(seed=0)
    total, trunc = 0.0, False
    while not trunc:
        _, r, term, trunc, _ = env.step(env.hover_action)
        total += r
        assert not term
    assert total == pytest.approx(-65.0, rel=1e-3)


def test_a_crash_terminates_with_the_rest_of_the_episode_at_the_cap():
    env = hg.AltitudeEnv({"duration": 20.0, "reference": {"kind": "constant", "level": 0.0}})
    env.reset(seed=0)
    total = 0.0
    for _ in range(2000):
        _, r, term, trunc, info = env.step(np.array([-1.0], dtype=np.float32))  # u = 0
        total += r
        if term:
            break
    assert term
    # The cap (100 m²) from the crash to the 20 s duration: a crash is
    # never better than flying on (holding hover scores > −1e-3 here).
    assert r == pytest.approx(-100.0 * (20.0 - info["t"] + 0.01), rel=1e-9)
    assert total < -100.0 * 15
    sample = hg.AltitudeEnv({"duration": 20.0, "reference": {"kind": "constant", "level": 0.0}}, reward="sample")
    sample.reset(seed=0)
    for _ in range(2000):
        _, r, term, *_ = sample.step(np.array([-1.0], dtype=np.float32))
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


def test_gymnasium_makes_the_env_by_its_bare_id_without_an_import():
    """The start-up hook registers the id when gymnasium is imported; with the
    hook turned off, Gymnasium 1.x does not know the id (so the hook is what
    does it), and the hook alone imports neither hexafly nor numpy."""
    import os
    import site
    import subprocess
    import sys

    if not any(os.path.exists(os.path.join(d, "hexafly-gym.pth")) for d in site.getsitepackages()):
        pytest.skip("an editable (maturin develop) install has no start-up hook; CI installs the wheel")
    make = (
        "import sys, gymnasium as gym; print('hexafly' in sys.modules); "
        "e = gym.make('hexafly/Altitude-v0'); o, _ = e.reset(seed=0); print(len(o))"
    )
    env = {k: v for k, v in os.environ.items() if k != "HEXAFLY_NO_GYM_HOOK"}
    out = subprocess.run([sys.executable, "-c", make], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "6"], out.stdout
    bare = "import sys; print('_hexafly_gym' in sys.modules, 'numpy' in sys.modules, 'hexafly' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", bare], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.split() == ["True", "False", "False"], out.stdout
    off = dict(env, HEXAFLY_NO_GYM_HOOK="1")
    out = subprocess.run([sys.executable, "-c", make], capture_output=True, text=True, env=off)
    if sys.modules["gymnasium"].__version__.startswith("0."):
        return  # 0.29 loads the entry point itself
    assert out.returncode != 0 and "hexafly" in out.stderr, (out.returncode, out.stderr[-300:])
