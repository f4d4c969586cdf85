"""Type stubs of hexafly (the compiled core is `hexafly._hexafly`)."""

import os
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from ._genefis import Genefis as Genefis

__version__: str
COLUMNS: Tuple[str, ...]
BATTERY_COLUMNS: Tuple[str, ...]
ScenarioLike = Union[str, os.PathLike[str], Mapping[str, Any]]

def fly(scenario: ScenarioLike = ..., controller: Optional[str] = None) -> Dict[str, Any]:
    """Fly a scenario (path, TOML string or dict) as `hexafly run`:
    `{controller: {column: array, "status": str}}`, or one controller's dict."""

def campaign(
    file: Optional[Union[str, os.PathLike[str]]] = None,
    *,
    scenario: Optional[Union[str, os.PathLike[str]]] = None,
    runs: Optional[int] = None,
    seed: Optional[int] = None,
    jobs: Optional[int] = None,
) -> Dict[str, Any]:
    """A Monte Carlo campaign as `hexafly campaign`; its summary."""

class Vehicle:
    """The hexacopter with its attitude loop: a collective in, the state out."""

    def __init__(self, start_altitude: float = 10.0, plant_dt: float = 1e-3) -> None: ...
    def reset(self) -> None: ...
    def step(self, u: float, wind: Sequence[float] = (0.0, 0.0, 0.0), dt: float = 0.01) -> bool:
        """Hold collective `u` in [0, 1] for `dt` s in earth-axes wind; False once crashed."""
    @property
    def t(self) -> float: ...
    @property
    def altitude(self) -> float: ...
    @property
    def climb_rate(self) -> float: ...
    @property
    def crashed(self) -> bool: ...
    @property
    def hover_collective(self) -> float: ...
    @property
    def position(self) -> npt.NDArray[np.float64]: ...
    @property
    def velocity(self) -> npt.NDArray[np.float64]: ...
    @property
    def rates(self) -> npt.NDArray[np.float64]: ...
    @property
    def quaternion(self) -> npt.NDArray[np.float64]: ...
    @property
    def rotor_speeds(self) -> npt.NDArray[np.float64]: ...

class _Controller:
    def step(
        self,
        h_ref: float,
        h_ref_rate: float,
        h: float,
        h_dot: float = ...,
        dt: float = 0.01,
        voltage: float = ...,
        acc_z: float = ...,
    ) -> float:
        """The collective; a NaN `h` is a missing sample, a NaN `h_dot` no climb-rate sensor, a NaN `acc_z` no accelerometer."""
    def reset(self) -> None: ...
    @property
    def telemetry(self) -> Dict[str, Any]: ...
    @property
    def name(self) -> str: ...

class GController(_Controller):
    def __init__(self, u_ff: Optional[float] = None, **settings: Any) -> None: ...

class Pid(_Controller):
    def __init__(self, gains: str = "tuned", u_ff: Optional[float] = None, **settings: Any) -> None: ...

class Px4(_Controller):
    def __init__(self, u_ff: Optional[float] = None, **settings: Any) -> None: ...

class ArduPilot(_Controller):
    def __init__(self, u_ff: Optional[float] = None, **settings: Any) -> None: ...

def check_figure_path(path: Union[str, os.PathLike[str]]) -> None: ...
def save_figure(fig: Any, path: Union[str, os.PathLike[str]], dpi: int = 100) -> None: ...
