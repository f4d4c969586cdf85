from typing import Any, Dict, Optional, Tuple

import gymnasium
import numpy as np
import numpy.typing as npt

from . import ScenarioLike

class AltitudeEnv(gymnasium.Env):
    """hexafly/Altitude-v0: the collective in [0, 1]; observation [e, ė, h, ḣ, h_d, ḣ_d]."""

    def __init__(self, scenario: ScenarioLike = ..., render_mode: Optional[str] = None) -> None: ...
    @property
    def hover_collective(self) -> float: ...
    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[npt.NDArray[np.float64], Dict[str, Any]]: ...
    def step(self, action: Any) -> Tuple[npt.NDArray[np.float64], float, bool, bool, Dict[str, Any]]: ...

class AltitudeVectorEnv(gymnasium.vector.VectorEnv):
    """Many altitude tasks stepped in one Rust call (same-step autoreset)."""

    num_envs: int
    def __init__(self, num_envs: int = 8, scenario: ScenarioLike = ...) -> None: ...
    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[npt.NDArray[np.float64], Dict[str, Any]]: ...
    def step(self, actions: Any) -> Tuple[Any, ...]: ...

def register_envs() -> None: ...
