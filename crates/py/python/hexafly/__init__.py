"""hexafly: evolving neuro-fuzzy hexacopter altitude control, at Rust speed.

- :class:`Genefis`: the GENEFIS evolving fuzzy regressor, with scikit-learn's
  estimator conventions (``fit``, ``partial_fit``, ``predict``).
- :func:`fly` and :func:`campaign`: a scenario's flights, and Monte Carlo
  campaigns, as the command line flies them.
- :class:`Vehicle`, :class:`GController`, :class:`Pid`, :class:`Px4`, :class:`ArduPilot`: the
  plant and the controllers one step at a time, to mix with your own.
- :func:`save_figure`: a matplotlib figure as PNG that a later run may
  replace, never a file of the user's.
- ``hexafly.gym``: the Gymnasium environment ``hexafly/Altitude-v0`` and a
  batched vector form.

Errors arrive as ``ValueError`` with the command line's messages. A NaN
altitude given to a controller is a missing sample, as in flight.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _hexafly
from ._figures import check_figure_path, save_figure
from ._genefis import Genefis
from ._scenario import DEFAULT_SCENARIO, ScenarioLike, named, scenario_text, to_json

__version__ = _hexafly.__version__

#: The columns of a flight, as in the CSV files ``hexafly run`` writes.
COLUMNS = (
    "t_s", "h_ref_m", "h_m", "h_dot_mps", "h_meas_m", "u", "power_w", "rules", "sigma",
    "alpha1", "alpha2", "alpha3", "u_ff", "u_arc", "u_robust", "u_fuzzy",
)

#: The columns a flight adds when its plant carries a battery pack
#: (``[plant] preset = "realistic"`` or ``[plant.battery] enabled = true``).
BATTERY_COLUMNS = ("voltage_v", "current_a", "soc", "energy_wh")


def fly(scenario: ScenarioLike = DEFAULT_SCENARIO, controller: Optional[str] = None) -> Dict[str, Any]:
    """Fly a scenario (a file path, a TOML string, or a dict with the keys of a
    scenario file) with each of its controllers, exactly as ``hexafly run``.

    Returns ``{controller: {column: numpy array}}`` with the CSV's columns
    (:data:`COLUMNS`, and :data:`BATTERY_COLUMNS` with a pack) and a ``"status"`` entry (``ok``, ``crashed`` or
    ``diverged``) per controller; with ``controller=NAME``, only that
    controller's dict.
    """
    with named(scenario):
        text, path = scenario_text(scenario)
        flights, status = _hexafly.fly_scenario(text, path)
    for name, cols in flights.items():
        cols["status"] = status[name]
    if controller is None:
        return flights
    if controller not in flights:
        raise ValueError(f"the scenario does not fly `{controller}` (it flies: {', '.join(flights)})")
    return flights[controller]


def campaign(
    file: Optional[Union[str, "os.PathLike[str]"]] = None,
    *,
    scenario: Optional[Union[str, "os.PathLike[str]"]] = None,
    runs: Optional[int] = None,
    seed: Optional[int] = None,
    jobs: Optional[int] = None,
) -> Dict[str, Any]:
    """A Monte Carlo campaign, as ``hexafly campaign run FILE`` or ``hexafly
    campaign run --scenario FILE`` with the same ``runs``, ``seed`` and ``jobs``.
    Returns the summary (what ``summary.json`` holds): per controller the
    mean, median, p95 and worst RMSE, worst |e| and crashes."""
    f = None if file is None else os.fspath(file)
    s = None if scenario is None else os.fspath(scenario)
    return json.loads(_hexafly.campaign_summary(f, s, runs, seed, jobs))


class Vehicle:
    """The hexacopter (blade-element rotors, motors, attitude loop and
    allocator): a collective in, the state out.

    ``step(u, wind=(0, 0, 0), dt=0.01)`` holds collective ``u`` in [0, 1]
    for ``dt`` seconds of 1 kHz RK4 steps in earth-axes wind (m/s, north,
    east, down) and returns whether it still flies.
    """

    def __init__(self, start_altitude: float = 10.0, plant_dt: float = 1e-3) -> None:
        self._v = _hexafly.VehicleCore(float(start_altitude), float(plant_dt))

    def reset(self) -> None:
        """Back to trimmed hover at the start altitude."""
        self._v.reset()

    def step(self, u: float, wind: Sequence[float] = (0.0, 0.0, 0.0), dt: float = 0.01) -> bool:
        """Hold collective ``u`` for ``dt`` s; ``False`` once it touched the ground."""
        w = tuple(float(x) for x in wind)
        if len(w) != 3:
            raise ValueError(f"wind should have 3 components (north, east, down), but has {len(w)}")
        return self._v.step(float(u), w, float(dt))

    t = property(lambda self: self._v.t, doc="Simulated time since the reset, s.")
    altitude = property(lambda self: self._v.altitude, doc="Altitude above the ground, m.")
    climb_rate = property(lambda self: self._v.climb_rate, doc="Climb rate, m/s.")
    crashed = property(lambda self: self._v.crashed, doc="Whether it touched the ground.")
    hover_collective = property(lambda self: self._v.hover_collective, doc="Hover collective at the start.")
    position = property(lambda self: self._v.position, doc="Earth position north-east-down, m.")
    velocity = property(lambda self: self._v.velocity, doc="Body velocity, m/s.")
    rates = property(lambda self: self._v.rates, doc="Body rates p, q, r, rad/s.")
    quaternion = property(lambda self: self._v.quaternion, doc="Attitude quaternion, scalar first.")
    rotor_speeds = property(lambda self: self._v.rotor_speeds, doc="The six rotor speeds, rad/s.")


class _Controller:
    _name = ""

    def __init__(self, u_ff: Optional[float] = None, **settings: Any) -> None:
        self._c = _hexafly.ControllerCore(self._name, to_json(settings, f"{type(self).__name__} settings"), u_ff)

    def step(
        self, h_ref: float, h_ref_rate: float, h: float, h_dot: float = math.nan, dt: float = 0.01,
        voltage: float = math.nan, acc_z: float = math.nan,
    ) -> float:
        """The collective for reference ``h_ref`` (m, relative to the start) and
        its rate, the measured altitude ``h`` (NaN: a missing sample — the
        last command is held, then a fail-safe descent) and climb rate
        ``h_dot`` (NaN: no sensor, the controller differentiates); ``voltage``
        is the pack's (V, NaN: none), read by the autopilots' battery
        compensation; ``acc_z`` the vertical acceleration (m/s², up, gravity
        removed; NaN: no accelerometer), read by the autopilots' acceleration
        loops and hover estimators."""
        return self._c.step(
            float(h_ref), float(h_ref_rate), float(h), float(h_dot), float(dt), float(voltage), float(acc_z)
        )

    def reset(self) -> None:
        """Forget everything learned."""
        self._c.reset()

    @property
    def telemetry(self) -> Dict[str, Any]:
        """What the last step did: u and its parts, e, ė, σ, α, rules, held, failsafe."""
        return self._c.telemetry()

    @property
    def name(self) -> str:
        return self._c.name


class GController(_Controller):
    """The G-controller with its default parameters, overlaid with any
    ``GControllerParams`` field as a keyword (nested as dicts:
    ``rules={"r_max": 8}``, ``smc={"g0": 3.0}``). ``u_ff``: the hover
    feed-forward (default: the nominal vehicle's, 0.478)."""

    _name = "g-controller"


class Pid(_Controller):
    """A parallel PID with feed-forward: ``gains="tuned"`` (default, the
    searched ``pid-tuned``) or ``"paper"``, overlaid with ``kp``, ``ki``,
    ``kd``, ``d_cutoff_hz``, ``i_limit``."""

    def __init__(self, gains: str = "tuned", u_ff: Optional[float] = None, **settings: Any) -> None:
        if gains not in ("tuned", "paper"):
            raise ValueError(f"gains should be one of tuned, paper, but is {gains}")
        self._name = f"pid-{gains}"
        super().__init__(u_ff, **settings)


class Px4(_Controller):
    """PX4's altitude cascade with its defaults, overlaid with any
    ``Px4Params`` field (``z_p``, ``vel_p``, ``vel_i``, ``vel_d``, ...)."""

    _name = "px4"


class ArduPilot(_Controller):
    """ArduCopter's ``AC_PosControl`` z axis with hover-throttle learning
    and its defaults, overlaid with any ``ArduPilotParams`` field
    (``pos_z_p``, ``vel_z_p``, ``acc_z_p``, ``acc_z_i``, ``hover_learn``, ...)."""

    _name = "ardupilot"


try:  # Register hexafly/Altitude-v0 when Gymnasium is there.
    from . import gym as _gym  # noqa: F401
except ImportError:  # pragma: no cover - gymnasium is optional
    pass

__all__ = [
    "ArduPilot", "BATTERY_COLUMNS", "COLUMNS", "Genefis", "GController", "Pid", "Px4", "Vehicle", "campaign", "fly",
    "check_figure_path", "save_figure", "__version__",
]
