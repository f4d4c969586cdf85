import csv
import json
import math
import subprocess

import numpy as np
import pytest

import hexafly


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.mark.parametrize("name", ["noisy-sensors", "payload", "model-free-sine"])
def test_fly_equals_hexafly_run_sample_for_sample(tmp_path, root, hexafly_bin, name):
    path = root / "scenarios" / f"{name}.toml"
    subprocess.run([hexafly_bin, "run", path, "--out", tmp_path], check=True, capture_output=True)
    flights = hexafly.fly(path)
    assert set(flights) == {"g-controller", "pid-paper", "pid-tuned", "px4"}
    for controller, cols in flights.items():
        stem = next(p for p in tmp_path.glob(f"*-{controller}.csv"))
        want = read_csv(stem)
        assert list(want) == list(hexafly.COLUMNS)
        for k in hexafly.COLUMNS:
            # The CSV holds Rust's shortest round-trip text of each f64.
            np.testing.assert_array_equal(cols[k], want[k], err_msg=f"{name} {controller} {k}")
        assert cols["status"] in ("ok", "crashed", "diverged")


def test_a_realistic_plant_adds_the_pack_columns_equal_to_the_cli(tmp_path, hexafly_bin):
    # Off the landing gear to 1 m on the realistic plant, 6 s.
    text = (
        'duration = 6.0\ncontrollers = ["g-controller"]\n[rates]\nstart_altitude = 0.0\n'
        '[plant]\npreset = "realistic"\n[reference]\nkind = "mission"\n'
        '[[reference.segment]]\nuntil = 3.0\nlevel = 1.0\n'
    )
    path = tmp_path / "m.toml"
    path.write_text(text)
    subprocess.run([hexafly_bin, "run", path, "--out", tmp_path / "out"], check=True, capture_output=True)
    want = read_csv(tmp_path / "out" / "m-g-controller.csv")
    assert list(want) == list(hexafly.COLUMNS) + list(hexafly.BATTERY_COLUMNS)
    got = hexafly.fly(text, controller="g-controller")
    for k in list(hexafly.COLUMNS) + list(hexafly.BATTERY_COLUMNS):
        np.testing.assert_array_equal(got[k], want[k], err_msg=k)
    # Before the first step the pack shows its open-circuit voltage, 6 × 4.2 V.
    assert got["soc"][-1] < 1.0 and abs(got["voltage_v"][0] - 25.2) < 1e-9


def test_a_path_a_toml_string_and_a_dict_fly_the_same(root):
    text = (root / "scenarios" / "gust.toml").read_text()
    import tomllib

    as_dict = tomllib.loads(text)
    a = hexafly.fly(root / "scenarios" / "gust.toml", controller="g-controller")
    b = hexafly.fly(text, controller="g-controller")
    c = hexafly.fly(as_dict, controller="g-controller")
    for k in ("h_m", "u"):
        np.testing.assert_array_equal(a[k], b[k])
        np.testing.assert_array_equal(a[k], c[k])


def test_bad_scenarios_are_value_errors_naming_the_key():
    with pytest.raises(ValueError, match="unknown variant `stormy`, expected one of `none`, `light`, `moderate`, `severe`"):
        hexafly.fly({"reference": {"kind": "constant", "level": 1.0}, "wind": {"turbulence": "stormy"}})
    with pytest.raises(ValueError, match="unknown field `refrence`"):
        hexafly.fly("refrence = 1\n")
    with pytest.raises(ValueError, match="no such scenario file"):
        hexafly.fly("does-not-exist.toml")
    with pytest.raises(ValueError, match="does not fly `pid`"):
        hexafly.fly(controller="pid")


def test_campaign_equals_the_command_line_summary(tmp_path, root, hexafly_bin):
    scn = root / "scenarios" / "wind-light.toml"
    subprocess.run(
        [hexafly_bin, "campaign", "run", "--scenario", scn, "--runs", "6", "--seed", "3", "--out", tmp_path],
        check=True, capture_output=True,
    )
    want = json.loads((tmp_path / "summary.json").read_text())
    got = hexafly.campaign(scenario=scn, runs=6, seed=3, jobs=1)
    assert got == want
    with pytest.raises(ValueError, match="jobs should be in"):
        hexafly.campaign(scenario=scn, runs=2, jobs=0)


def test_a_python_loop_with_the_rust_vehicle_and_controller_equals_fly():
    """The step API reproduces the flight loop exactly: same samples."""
    ref = hexafly.fly(controller="g-controller")
    v = hexafly.Vehicle()
    c = hexafly.GController(u_ff=v.hover_collective)
    us = []
    for k in range(2000):
        t = k * 0.01
        h_ref = 1.0 if t < 5.0 else 2.0
        u = c.step(h_ref, 0.0, v.altitude - 10.0, v.climb_rate, 0.01)
        us.append(u)
        assert v.step(u, (0.0, 0.0, 0.0), 0.01)
    np.testing.assert_array_equal(np.array(us), ref["u"])


def test_the_ardupilot_class_equals_the_scenario_flight_and_takes_its_settings():
    """hexafly.ArduPilot stepped by hand flies exactly what a scenario
    naming `ardupilot` flies; its settings reach it."""
    text = 'duration = 20.0\ncontrollers = ["ardupilot"]\n[reference]\nkind = "steps"\nsteps = [[0.0, 1.0], [5.0, 2.0]]\n'
    ref = hexafly.fly(text, controller="ardupilot")
    v = hexafly.Vehicle()
    c = hexafly.ArduPilot(u_ff=v.hover_collective)
    assert c.name == "ardupilot"
    us = []
    for k in range(2000):
        h_ref = 1.0 if k * 0.01 < 5.0 else 2.0
        us.append(c.step(h_ref, 0.0, v.altitude - 10.0, v.climb_rate, 0.01))
        assert v.step(us[-1], (0.0, 0.0, 0.0), 0.01)
    np.testing.assert_array_equal(np.array(us), ref["u"])
    slow = hexafly.ArduPilot(u_ff=v.hover_collective, pos_z_p=0.2)
    fast = hexafly.ArduPilot(u_ff=v.hover_collective)
    assert slow.step(1.0, 0.0, 0.0, 0.0) < fast.step(1.0, 0.0, 0.0, 0.0), "a smaller position gain asks less"
    with pytest.raises(ValueError, match="pos_z_q is not a setting"):
        hexafly.ArduPilot(pos_z_q=1.0)


def test_a_python_controller_flies_the_rust_plant():
    v = hexafly.Vehicle()
    u_h, e_int = v.hover_collective, 0.0
    for k in range(1500):
        e = 1.0 - (v.altitude - 10.0)
        e_int += e * 0.01
        v.step(u_h + 0.3 * e - 0.25 * v.climb_rate + 0.05 * e_int)
    assert abs(v.altitude - 11.0) < 0.05
    assert v.position.shape == (3,) and v.rotor_speeds.shape == (6,) and v.quaternion.shape == (4,)
    assert abs(np.linalg.norm(v.quaternion) - 1.0) < 1e-9


def test_a_nan_altitude_is_a_missing_sample_not_an_error():
    c = hexafly.Pid()
    c.step(1.0, 0.0, 0.0, 0.0)
    u = c.step(1.0, 0.0, math.nan, math.nan)
    assert math.isfinite(u) and c.telemetry["held"]
    for _ in range(50):
        c.step(1.0, 0.0, math.nan, math.nan)
    assert c.telemetry["failsafe"]


def test_the_autopilots_read_an_accelerometer_when_given_one():
    # The same samples, with and without a measured vertical acceleration:
    # the hover-thrust estimator and the acceleration loop fuse it.
    for make in (lambda: hexafly.Px4(u_ff=0.35), lambda: hexafly.ArduPilot(u_ff=0.35)):
        a, b, c = make(), make(), make()
        for _ in range(300):
            ua = a.step(0.0, 0.0, 0.0, 0.0)
            ub = b.step(0.0, 0.0, 0.0, 0.0, acc_z=1.0)
            uc = c.step(0.0, 0.0, 0.0, 0.0, acc_z=math.nan)
        assert ua == uc and ua != ub, (ua, ub, uc)


def test_bad_step_inputs_are_value_errors():
    v = hexafly.Vehicle()
    with pytest.raises(ValueError, match="dt should be in"):
        v.step(0.5, dt=-1.0)
    with pytest.raises(ValueError, match="finite collective"):
        v.step(math.inf)
    with pytest.raises(ValueError, match="wind should have 3"):
        v.step(0.5, wind=(1.0, 2.0))
    with pytest.raises(ValueError, match="start_altitude"):
        hexafly.Vehicle(start_altitude=math.nan)
    c = hexafly.GController()
    with pytest.raises(ValueError, match="dt should be in"):
        c.step(1.0, 0.0, 0.0, dt=math.nan)
    with pytest.raises(ValueError, match="should be finite"):
        c.step(math.inf, 0.0, 0.0)
    with pytest.raises(ValueError, match="kq is not a setting"):
        hexafly.Pid(kq=1.0)
    with pytest.raises(ValueError, match=r"kp should be in \[0, 1000\]"):
        hexafly.Pid(kp=-1.0)
    with pytest.raises(ValueError, match="r_max"):
        hexafly.GController(rules={"r_max": 0})
    with pytest.raises(ValueError, match="gains should be one of"):
        hexafly.Pid(gains="best")


def test_controller_settings_reach_the_controller():
    a = hexafly.Pid(ki=0.0)
    b = hexafly.Pid()
    for _ in range(300):
        a.step(1.0, 0.0, 0.99, 0.0)
        b.step(1.0, 0.0, 0.99, 0.0)
    assert b.telemetry["u"] > a.telemetry["u"], "the integral of pid-tuned acts; ki = 0 removes it"
    g = hexafly.GController(rules={"r_max": 1})
    for k in range(500):
        g.step(math.sin(k * 0.02), math.cos(k * 0.02), 0.0, 0.0)
    assert g.telemetry["rules"] <= 1


def test_the_example_script_runs(tmp_path, root):
    pytest.importorskip("matplotlib")
    import runpy
    import sys

    out = tmp_path / "plot.png"
    argv = sys.argv
    sys.argv = ["stream_and_flight.py", str(out)]
    try:
        runpy.run_path(str(root / "crates" / "py" / "examples" / "stream_and_flight.py"), run_name="__main__")
    finally:
        sys.argv = argv
    assert out.stat().st_size > 10_000


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -1.0, 0.0, 1e308, -1e308, 5e-324])
def test_hostile_numbers_never_crash_the_interpreter(bad):
    """Every call either works or raises a Python exception."""
    calls = [
        lambda: hexafly.Vehicle(start_altitude=bad),
        lambda: hexafly.Vehicle(plant_dt=bad),
        lambda: hexafly.Vehicle().step(bad),
        lambda: hexafly.Vehicle().step(0.5, wind=(bad, 0.0, 0.0)),
        lambda: hexafly.Vehicle().step(0.5, dt=bad),
        lambda: hexafly.GController().step(1.0, 0.0, bad, bad),
        lambda: hexafly.GController().step(bad, bad, 0.0),
        lambda: hexafly.GController(u_ff=bad),
        lambda: hexafly.Px4().step(1.0, 0.0, 0.0, 0.0, dt=bad),
        lambda: hexafly.Pid(kp=bad),
        lambda: hexafly.GController(smc={"g0": bad}),
        lambda: hexafly.Genefis(coverage=bad).fit([[0.0], [1.0]], [0.0, 1.0]),
        lambda: hexafly.Genefis().fit([[bad], [1.0]], [0.0, 1.0]),
        lambda: hexafly.Genefis().fit([[0.0], [1.0]], [bad, 1.0]),
        lambda: hexafly.fly({"duration": bad, "reference": {"kind": "constant", "level": 1.0}}),
        lambda: hexafly.fly({"duration": 1.0, "reference": {"kind": "constant", "level": bad}}),
    ]
    for call in calls:
        try:
            call()
        except (ValueError, TypeError, OverflowError):
            pass


def test_hostile_snapshots_and_sizes_are_errors():
    with pytest.raises(ValueError, match="not a GENEFIS snapshot"):
        hexafly._hexafly.GenefisCore.restore(b"\\x00\\x01garbage")
    with pytest.raises((ValueError, OverflowError)):
        hexafly.Genefis(r_max=10**30).fit([[0.0]], [0.0])
    with pytest.raises(ValueError, match="num_envs should be in"):
        import hexafly.gym as hg

        hg.AltitudeVectorEnv(num_envs=0)
    with pytest.raises(ValueError):
        hexafly.Genefis().fit(np.zeros((3, 65)), np.zeros(3))


def test_an_error_in_a_dict_or_a_string_scenario_names_it_not_a_file():
    with pytest.raises(ValueError, match=r"^the scenario dict: (?s:.*)stormy") as e:
        hexafly.fly({"name": "x", "wind": {"turbulence": "stormy"}, "reference": {"kind": "constant", "level": 1.0}})
    assert "scenario.toml" not in str(e.value)
    with pytest.raises(ValueError, match=r"^the scenario string"):
        hexafly.fly('name = "x"\n[reference]\nkind = "nope"\n')


def test_bad_scenario_files_and_non_finite_settings_are_named(tmp_path):
    """Issue 25: ``fly("/dev/zero")`` said "no such scenario file" (a path
    object read it for ever); a NaN setting gave a raw JSON parser error."""
    with pytest.raises(ValueError, match=r"/dev/zero: is not a regular file"):
        hexafly.fly("/dev/zero")
    import pathlib

    with pytest.raises(ValueError, match=r"/dev/zero: is not a regular file"):
        hexafly.fly(pathlib.Path("/dev/zero"))
    with pytest.raises(ValueError, match=r"a file name cannot hold a NUL character"):
        hexafly.fly("a\0b.toml")
    with pytest.raises(ValueError, match=r"^x{200}… \(5000 characters\): no such scenario file$"):
        hexafly.fly("x" * 5000)
    with pytest.raises(ValueError, match=r"nope\.toml: no such scenario file"):
        hexafly.fly(str(tmp_path / "nope.toml"))
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * ((1 << 20) + 1))
    with pytest.raises(ValueError, match=r"big\.toml: is larger than the 1 MiB limit"):
        hexafly.fly(str(big))
    with pytest.raises(ValueError, match=r"GController settings: alpha_max\[1\] is nan, but settings take finite numbers"):
        hexafly.GController(alpha_max=[1.0, math.nan, 1.0])
    with pytest.raises(ValueError, match=r"Pid settings: kp is inf"):
        hexafly.Pid(kp=math.inf)
    with pytest.raises(ValueError, match=r"the scenario dict: reference\.level is nan"):
        hexafly.fly({"reference": {"kind": "constant", "level": math.nan}})
