"""Gymnasium environments: ``hexafly/Altitude-v0`` and a batched vector form.

Action (a Box of shape (1,)): by default ``a`` in [−1, 1], the collective
``u = (a + 1) / 2``, the symmetric normalised range Stable-Baselines3
recommends; ``action="collective"`` takes ``u`` in [0, 1] itself (the
behaviour before). ``hover_action`` is the action that holds the designed
vehicle's hover collective.
Observation (float64, shape (6,)): ``[e, ė, h, ḣ, h_d, ḣ_d]`` — the error,
its rate, the measured altitude (relative to the start) and climb rate, the
reference and its rate, each within ±10 000 (m, m/s; clipped there, far
beyond any flight). With noisy sensors the measured values are noisy; a
dropped sample is NaN, as a flight controller would see it.

Reward per control sample (``reward="integral"``, the default):
``−dt · min(e² + 0.1 (Δu)², 100)``, with ``e`` the true (not measured)
error, ``Δu`` the change of collective and ``dt`` the control period
(0.01 s), so that an episode's return is minus the time integral of the
cost (m²·s), within ``[−100 · duration, 0]`` at any control rate (on the
default scenario holding hover scores −65.0). Touching the ground ends the
episode (``terminated``) and scores the cap from then to the duration, so
that ending an episode early is never better than flying on.
``reward="sample"`` is the form before: ``−(e² + 0.1 (Δu)²)`` per sample
and −100 on the ground (where a crash at once beats hovering). An episode
is truncated at the scenario's duration (20 s by default: 2 000 steps). One step is one
control sample: ten 1 kHz plant steps. Reference, disturbances, faults,
sensors and rates come from a scenario (a path, a TOML string or a dict);
``reset(seed=...)`` reseeds turbulence and sensor noise.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import gymnasium
import numpy as np
from gymnasium import spaces

import _hexafly_gym

from . import _hexafly
from ._scenario import DEFAULT_SCENARIO, ScenarioLike, named, scenario_text

#: Bound of every observation (m, m/s): finite, so that the space is a
#: proper Box, and far beyond any flight.
OBS_LIMIT = 1e4
_OBS = spaces.Box(low=-OBS_LIMIT, high=OBS_LIMIT, shape=(6,), dtype=np.float64)
_ACTIONS = {
    "symmetric": spaces.Box(low=-1.0, high=1.0, shape=(1,), dtype=np.float32),
    "collective": spaces.Box(low=0.0, high=1.0, shape=(1,), dtype=np.float32),
}


def _action_kind(action: str) -> str:
    if action not in _ACTIONS:
        raise ValueError(f"action should be one of {', '.join(_ACTIONS)}, but is {action!r}")
    return action


def _to_collective(a: np.ndarray, kind: str) -> np.ndarray:
    return (a + 1.0) * 0.5 if kind == "symmetric" else a


class AltitudeEnv(gymnasium.Env):
    """Fly the hexacopter's altitude by its collective.

    - Action: a Box of shape (1,). By default ``a`` in [−1, 1] commands the
      collective ``u = (a + 1) / 2``; ``action="collective"`` takes ``u`` in
      [0, 1]. ``hover_action`` holds the hover collective.
    - Observation: ``[e, ė, h, ḣ, h_d, ḣ_d]`` (m, m/s) as measured, within
      ±10 000.
    - Reward: ``−dt · min(e² + 0.1 (Δu)², 100)`` per 100 Hz step, so that
      the return is minus the time integral of the cost (−65 for holding
      hover on the default step). Touching the ground ends the episode and
      scores the cap until its end. ``reward="sample"`` keeps the older
      per-sample form.
    - ``scenario``: a path, a TOML string or a dict, as for ``hexafly.fly``
      (reference, disturbances, faults, sensors, duration); the default is
      a 20 s step to 1 m, then 2 m at 5 s. ``reset(seed=...)`` reseeds
      turbulence and sensor noise.

    The module's docstring has the details.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: ScenarioLike = DEFAULT_SCENARIO,
        render_mode: Optional[str] = None,
        action: str = "symmetric",
        reward: str = "integral",
    ) -> None:
        self._action = _action_kind(action)
        with named(scenario):
            text, path = scenario_text(scenario)
            self._core = _hexafly.TaskCore(text, path, reward)
        self.observation_space = _OBS
        self.action_space = _ACTIONS[self._action]
        self.render_mode = render_mode

    @property
    def hover_collective(self) -> float:
        """The designed vehicle's hover collective (what the baselines are told)."""
        return self._core.hover_collective

    @property
    def hover_action(self) -> np.ndarray:
        """The action that commands the hover collective."""
        u = self._core.hover_collective
        return np.array([2.0 * u - 1.0 if self._action == "symmetric" else u], dtype=np.float32)

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        super().reset(seed=seed)
        s = int(self.np_random.integers(0, 2**63 - 1))
        obs = self._core.reset(s)
        return obs, {"t": self._core.t}

    def step(self, action) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.size != 1:
            raise ValueError(f"the action is one collective, but has {a.size} values")
        x = float(a[0])
        # The core clips the observation to the Box (Rust, per sample).
        obs, reward, terminated, truncated = self._core.step((x + 1.0) * 0.5 if self._action == "symmetric" else x)
        return obs, reward, terminated, truncated, {"t": self._core.t}


class AltitudeVectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` altitude tasks stepped together in one Rust call, each
    with its own turbulence and sensor noise. A finished episode is reset in
    the same step (``autoreset_mode`` SAME_STEP): its row holds the new
    episode's first observation and ``info["final_obs"]`` the last one."""

    metadata = {"autoreset_mode": getattr(gymnasium.vector, "AutoresetMode", None) and gymnasium.vector.AutoresetMode.SAME_STEP}

    def __init__(
        self,
        num_envs: int = 8,
        scenario: ScenarioLike = DEFAULT_SCENARIO,
        action: str = "symmetric",
        reward: str = "integral",
    ) -> None:
        self._action = _action_kind(action)
        with named(scenario):
            text, path = scenario_text(scenario)
            self._core = _hexafly.TaskBatch(text, path, int(num_envs), reward)
        self.num_envs = int(num_envs)
        self.single_observation_space = _OBS
        self.single_action_space = _ACTIONS[self._action]
        self.observation_space = spaces.Box(-OBS_LIMIT, OBS_LIMIT, shape=(self.num_envs, 6), dtype=np.float64)
        lo = -1.0 if self._action == "symmetric" else 0.0
        self.action_space = spaces.Box(lo, 1.0, shape=(self.num_envs, 1), dtype=np.float32)

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        obs = self._core.reset(seed)
        return obs.reshape(self.num_envs, 6), {}

    def step(self, actions):
        a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs)
        u = np.ascontiguousarray(_to_collective(a, self._action))
        obs, rew, term, trunc, fin = self._core.step(u)
        info: Dict[str, Any] = {}
        if fin is not None:
            info["final_obs"] = fin.reshape(self.num_envs, 6)
            info["_final_obs"] = term | trunc
        return obs.reshape(self.num_envs, 6), rew, term, trunc, info


def register_envs() -> None:
    """Register ``hexafly/Altitude-v0`` (done on import, and by the start-up
    hook ``_hexafly_gym`` when gymnasium is imported)."""
    _hexafly_gym.register(gymnasium)


register_envs()
