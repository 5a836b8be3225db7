"""The model as a Python package (`import ev_plant`, crates/ev_py): equal to the CLI bit for bit,
errors as Python exceptions, the GIL released, Ctrl-C answered, sweeps over executors.

No DDS here; the package is installed into the test venv by scripts/setup_python.sh.
"""

from __future__ import annotations

import json
import math
import pickle
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import ev_plant
from rosgraph import REPO_ROOT, bins  # noqa: F401
from sigint import interrupt_in_call

# A 70 s cycle with two launches and a grade: short enough for many runs, long enough to bind
# the motor's limits.
SHORT_PROFILE_KMH = [(0, 0.0), (5, 0.0), (20, 45.0), (30, 45.0), (40, 0.0), (45, 0.0), (55, 30.0), (65, 0.0), (70, 0.0)]


def short_cycle_csv(path: Path) -> Path:
    lines = ["# a short test cycle", "time_s,speed_kmh,grade_pct"]
    for (t0, v0), (t1, v1) in zip(SHORT_PROFILE_KMH, SHORT_PROFILE_KMH[1:]):
        for t in range(t0, t1):
            v = v0 + (v1 - v0) * (t - t0) / (t1 - t0)
            lines.append(f"{t},{v},{2.0 if 20 <= t < 30 else 0.0}")
    lines.append("70,0,0")
    path.write_text("\n".join(lines) + "\n")
    return path


def cli(bins, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    run = subprocess.run([str(bins["ev_plant"]), *args], capture_output=True, text=True, timeout=600)
    if check:
        assert run.returncode == 0, run.stderr
    return run


def read_csv_columns(path: Path) -> dict:
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    # float() of the CLI's text is exactly its double (Rust writes shortest round-trip text).
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    return {name: rows[:, i] for i, name in enumerate(header)}


def assert_run_equals_cli(result: ev_plant.SimResult, csv_path: Path, json_path: Path) -> None:
    summary = json.loads(json_path.read_text())
    ours = dict(result.summary)
    # Wall time is the one key that differs run to run.
    ours.pop("wall_time_s")
    summary.pop("wall_time_s")
    assert ours == summary
    theirs = read_csv_columns(csv_path)
    assert list(theirs) == list(ev_plant.STEP_COLUMNS) == list(result.columns)
    for name in ev_plant.STEP_COLUMNS:
        # Bit for bit: equal doubles, NaN nowhere.
        assert np.array_equal(result.columns[name], theirs[name]), name


def test_simulate_equals_the_cli_bit_for_bit_on_wltc_3b(bins, tmp_path):
    cli(bins, "simulate", "--cycle", "wltc_class3b", "--csv", str(tmp_path / "run.csv"), "--json", str(tmp_path / "run.json"), "-q")
    result = ev_plant.simulate(ev_plant.Params(), ev_plant.Cycle("wltc_class3b"), dt=0.01)
    assert result.summary["steps"] == 180000
    assert_run_equals_cli(result, tmp_path / "run.csv", tmp_path / "run.json")


def test_simulate_equals_the_cli_bit_for_bit_on_a_csv_cycle_with_overrides(bins, tmp_path):
    cycle_csv = short_cycle_csv(tmp_path / "short.csv")
    cli(bins, "simulate", "--cycle", str(cycle_csv), "--dt", "0.005", "--set", "vehicle.gear_ratio=6", "--set", "vehicle.mass_kg=1500",
        "--csv", str(tmp_path / "run.csv"), "--json", str(tmp_path / "run.json"), "-q")
    params = ev_plant.Params().set("vehicle.gear_ratio", 6).set(vehicle__mass_kg=1500)
    result = ev_plant.simulate(params, ev_plant.Cycle(cycle_csv), dt=0.005)
    assert_run_equals_cli(result, tmp_path / "run.csv", tmp_path / "run.json")
    # The same samples from NumPy arrays give the same run (the name aside).
    from_file = ev_plant.Cycle(cycle_csv)
    grade_pct = np.tan(from_file.grade_rad) * 100.0
    arrays = ev_plant.Cycle.from_arrays(from_file.time_s, from_file.speed_mps, grade_pct, name="short")
    assert np.array_equal(arrays.speed_mps, from_file.speed_mps)
    again = ev_plant.simulate(params, arrays, dt=0.005)
    assert again.summary["wh_per_km"] == result.summary["wh_per_km"]
    assert np.array_equal(again["soc"], result["soc"])


def test_plant_step_with_the_drivers_pedals_equals_the_offline_run():
    offline = ev_plant.simulate(cycle="wltc_class3b")
    accelerator, brake = offline["accelerator_cmd"], offline["brake_cmd"]
    plant = ev_plant.Plant(ev_plant.Params(), dt_s=0.01)
    compared = [c for c in ev_plant.STEP_COLUMNS if c != "reference_speed_mps"]
    stepped = {c: np.empty(len(accelerator)) for c in compared}
    for k, (a, b) in enumerate(zip(accelerator.tolist(), brake.tolist())):
        out = plant.step(a, b)
        for c in compared:
            stepped[c][k] = getattr(out, c)
    for c in compared:
        assert np.array_equal(stepped[c], offline[c]), c
    # step_many: the same sequence in one call.
    many = ev_plant.Plant(ev_plant.Params(), dt_s=0.01).step_many(accelerator, brake)
    for c in compared:
        assert np.array_equal(many[c], offline[c]), c
    assert np.isnan(many["reference_speed_mps"]).all()
    # Only the columns asked for, the same values; a grade of zero is no grade.
    few = ev_plant.Plant(ev_plant.Params(), dt_s=0.01).step_many(
        accelerator, brake, np.zeros(len(accelerator)), columns=["soc", "speed_mps"]
    )
    assert list(few) == ["soc", "speed_mps"]
    assert np.array_equal(few["soc"], offline["soc"]) and np.array_equal(few["speed_mps"], offline["speed_mps"])


def test_plant_state_copies_roll_the_plant_back_exactly():
    plant = ev_plant.Plant(dt_s=0.01)
    plant.step_many(np.full(500, 0.6), np.zeros(500))
    saved = plant.state
    first = plant.step_many(np.linspace(1.0, 0.0, 300), np.linspace(0.0, 0.5, 300))
    assert plant.state.step == saved.step + 300
    plant.state = saved
    assert plant.t_s == saved.step * 0.01 and plant.speed_mps == saved.speed_mps
    second = plant.step_many(np.linspace(1.0, 0.0, 300), np.linspace(0.0, 0.5, 300))
    for c in ev_plant.STEP_COLUMNS[2:]:
        assert np.array_equal(first[c], second[c]), c
    # The copy is a copy: stepping on did not change it.
    assert saved.step == 500


def test_plant_physics_a_full_accelerator_from_rest_matches_the_envelope():
    params = ev_plant.Params()
    p = params.flat()
    plant = ev_plant.Plant(params, dt_s=0.01)
    out = plant.step(1.0, 0.0)
    # At rest the motor gives its maximum torque; the acceleration after one step is
    # (F_T - rolling) / (M * delta), checked against the speed after dt.
    torque_nm = p["motor.max_torque_nm"]
    assert out.motor_torque_nm == pytest.approx(torque_nm)
    force_n = torque_nm * p["vehicle.gear_ratio"] * p["vehicle.transmission_efficiency"] / p["vehicle.wheel_radius_m"]
    assert out.tractive_force_n == pytest.approx(force_n)
    assert out.limit_motor_torque == 1.0
    # Discharging: current positive (the model's sign), SOC below the start.
    assert out.pack_current_a > 0 and out.soc < p["battery.soc_initial"]


def test_sweep_equals_the_cli_json(bins, tmp_path):
    cycle_csv = short_cycle_csv(tmp_path / "short.csv")
    objective = "min wh_per_km subject to top_speed_kmh >= 90"
    cli(bins, "sweep", "--cycle", str(cycle_csv), "--dt", "0.05", "--set", "vehicle.mass_kg=1500",
        "--set", "vehicle.gear_ratio=3:9:1.5", "--set", "battery.cells_parallel=60:80:20", "--set", "road.grade_deg=0.5",
        "--objective", objective, "--json", str(tmp_path / "sweep.json"), "-q")
    theirs = json.loads((tmp_path / "sweep.json").read_text())
    params = ev_plant.Params().set("vehicle.mass_kg", 1500)
    grid = {"vehicle.gear_ratio": (3, 9, 1.5), "battery.cells_parallel": "60:80:20", "road.grade_deg": 0.5}
    ours = ev_plant.sweep(params, grid, cycle=ev_plant.Cycle(cycle_csv), objective=objective, dt=0.05, workers=2)
    assert ours.to_json() == theirs
    assert len(ours.points) == 10 and ours.best["satisfied"]
    # The same grid through an executor (other processes, the job pickled) gives the same JSON.
    with ProcessPoolExecutor(max_workers=2) as pool:
        pooled = ev_plant.sweep(params, grid, cycle=ev_plant.Cycle(cycle_csv), objective=objective, dt=0.05,
                                executor=pool, chunk_points=3)
    assert pooled.to_json() == theirs
    frame = ours.to_pandas()
    assert list(frame["vehicle.gear_ratio"]) == [3.0, 3.0, 4.5, 4.5, 6.0, 6.0, 7.5, 7.5, 9.0, 9.0]
    assert "off_cycle.time_s" in frame.columns


def test_sweep_runs_on_a_dask_local_cluster_of_processes(tmp_path):
    distributed = pytest.importorskip("distributed")
    cycle = ev_plant.Cycle(short_cycle_csv(tmp_path / "short.csv"))
    grid = {"vehicle.gear_ratio": "4:8:2"}
    native = ev_plant.sweep(grid=grid, cycle=cycle, objective="max gradeability_0_pct", dt=0.05)
    # Worker processes on loopback (inside the test namespace), no dashboard.
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        remote = ev_plant.sweep(grid=grid, cycle=cycle, objective="max gradeability_0_pct", dt=0.05,
                                executor=client.get_executor(), chunk_points=1)
        workers = client.run(lambda: __import__("os").getpid())
    assert remote.to_json() == native.to_json()
    assert len(set(workers.values())) == 2


def test_parameter_errors_name_the_key_and_the_reason_as_the_cli_does(bins):
    # cells_series=7 is a valid derived override (cells_total follows); 0 cells is not.
    cases = [("vehicle.gear_rati", "8"), ("vehicle.mass_kg", "-5"), ("battery.cells_series", "0")]
    for key, value in cases:
        run = cli(bins, "simulate", "--set", f"{key}={value}", "-q", check=False)
        assert run.returncode != 0
        with pytest.raises(ev_plant.ParameterError) as caught:
            ev_plant.Params().set(key, json.loads(value))
        assert str(caught.value) in run.stderr, (str(caught.value), run.stderr)
        assert isinstance(caught.value, ValueError)
    with pytest.raises(ev_plant.ParameterError) as caught:
        ev_plant.Params().set("vehicle.mass_kg", -5)
    assert caught.value.key == "vehicle.mass_kg" and caught.value.reason
    # A dict missing a key names it.
    parameters = ev_plant.Params().to_dict()
    del parameters["vehicle"]["mass_kg"]
    with pytest.raises(ev_plant.ParameterError, match="vehicle.mass_kg"):
        ev_plant.Params.from_dict(parameters)
    # A round trip through a dict is the same vehicle.
    assert ev_plant.Params.from_dict(ev_plant.Params().to_dict()).flat() == ev_plant.Params().flat()
    assert ev_plant.Params.from_yaml(REPO_ROOT / "params" / "safari.yaml").flat() == ev_plant.Params().flat()


def test_params_describe_gives_the_bounds_that_set_refuses_outside():
    mass = ev_plant.Params.describe("vehicle.mass_kg")
    assert (mass["unit"], mass["description"]) == ("kg", "Vehicle mass with driver")
    assert (mass["min"], mass["min_open"], mass["max"], mass["max_open"]) == (0.0, True, 1e6, False)
    assert mass["rule"] == "in (0, 1e6]"
    assert ev_plant.Params().set("vehicle.mass_kg", 1e6)["vehicle.mass_kg"] == 1e6
    with pytest.raises(ev_plant.ParameterError) as caught:
        ev_plant.Params().set("vehicle.mass_kg", math.nextafter(1e6, math.inf))
    assert caught.value.key == "vehicle.mass_kg" and "must be <= 1000000" in caught.value.reason
    with pytest.raises(ev_plant.ParameterError):
        ev_plant.Params().set("vehicle.mass_kg", 0.0)  # the open end
    assert ev_plant.Params.describe("motor.torque_curve_rpm[3]")["unit"] == "rpm"
    assert ev_plant.Params.describe("battery.model")["choices"] == ["generic", "ecm"]
    # Every key the default holds, in file order; the initial temperatures only when given (their
    # absence means "the ambient").
    catalog = [row["key"] for row in ev_plant.Params.catalog()]
    optional = ["battery.temperature_initial_c", "cabin.temperature_initial_c"]
    assert [k for k in catalog if k not in optional] == list(ev_plant.Params().flat())
    given = ev_plant.Params()
    for key in optional:
        given = given.set(key, 10.0)
    assert set(catalog) == set(given.flat())
    with pytest.raises(KeyError, match="vehicle.no_such_key"):
        ev_plant.Params.describe("vehicle.no_such_key")


def test_a_library_vehicle_loads_by_name_and_a_wrong_name_lists_the_library():
    leaf = ev_plant.Params.from_yaml("leaf_2016_30kwh").flat()
    assert leaf["vehicle.mass_kg"] == 1636.03
    with pytest.raises(ev_plant.ParameterError, match="not a library vehicle .*leaf_2016_30kwh"):
        ev_plant.Params.from_yaml("leaf_2061")


def test_cycle_errors_name_the_line_or_sample_and_the_reason(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,speed_kmh\n0,0\n1,10\n1,12\n")
    with pytest.raises(ev_plant.CycleFileError) as caught:
        ev_plant.Cycle(bad)
    assert caught.value.line == 4 and "does not increase" in caught.value.reason
    assert f"{bad}: line 4:" in str(caught.value)
    with pytest.raises(ev_plant.CycleFileError, match="sample 2: negative speed"):
        ev_plant.Cycle.from_arrays([0.0, 1.0, 2.0], [0.0, 1.0, -1.0])
    with pytest.raises(ev_plant.CycleFileError, match="not a built-in cycle"):
        ev_plant.Cycle("wltc_class9")


def test_nan_pedals_raise_and_leave_the_plant_as_it_was():
    plant = ev_plant.Plant()
    plant.step(0.5, 0.0)
    with pytest.raises(ValueError, match="accelerator is NaN"):
        plant.step(math.nan, 0.0)
    accelerator = np.full(10, 0.5)
    accelerator[7] = np.nan
    with pytest.raises(ValueError, match="at index 7: accelerator is NaN"):
        plant.step_many(accelerator, np.zeros(10))
    with pytest.raises(ValueError, match="one length"):
        plant.step_many(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match=r"unknown column\(s\) \['speed'\]"):
        plant.step_many(np.zeros(3), np.zeros(3), columns=["speed_mps", "speed"])
    assert plant.state.step == 1
    with pytest.raises(ValueError, match=r"^dt_s: the model step must be in \(0, 0.1\] s, got 0.5 s$"):
        ev_plant.Plant(dt_s=0.5)


def test_pedals_in_percent_and_grades_beyond_45_degrees_are_refused_not_full_throttle():
    plant = ev_plant.Plant()
    plant.step(0.5, 0.0)
    before = plant.state
    for args, refused in [((50, 0), "accelerator is 50"), ((5.0, 0), "accelerator is 5"),
                          ((0, 1.5), "brake is 1.5"), ((0, -0.2), "brake is -0.2"),
                          ((0.3, 0, 10.0), "grade_rad is 10"), ((0, 0, 5.0), "grade_rad is 5"),
                          ((0, 0, -1.0), "grade_rad is -1")]:
        with pytest.raises(ValueError, match=refused):
            plant.step(*args)
    with pytest.raises(ValueError, match="at index 2: accelerator is 50"):
        plant.step_many(np.array([0.2, 0.4, 50.0]), np.zeros(3))
    with pytest.raises(ValueError, match="at index 1: grade_rad is 5"):
        plant.step_many(np.zeros(2), np.zeros(2), np.array([0.0, 5.0]))
    assert plant.state.step == before.step == 1
    assert plant.speed_mps == before.speed_mps
    # Rounding noise within 1e-6 of the range and the 45° bound itself are taken.
    plant.step(1.0 + 1e-9, 0.0, math.pi / 4)
    assert plant.state.step == 2


def test_a_state_from_a_plant_of_another_dt_is_refused():
    coarse, fine = ev_plant.Plant(dt_s=0.1), ev_plant.Plant(dt_s=0.01)
    for _ in range(10):
        coarse.step(0.5, 0.0)
    fine.step(0.5, 0.0)
    with pytest.raises(ValueError, match="dt_s 0.1 s, this plant steps 0.01 s"):
        fine.state = coarse.state
    assert fine.state.step == 1
    fine.state = ev_plant.Plant(dt_s=0.01).state
    assert fine.state.step == 0


def test_step_errors_name_the_python_argument_not_a_cli_flag():
    for call, name in [(lambda: ev_plant.simulate(dt=0.5), "dt"), (lambda: ev_plant.perf(dt=-1.0), "dt"),
                       (lambda: ev_plant.Plant(dt_s=0.0), "dt_s"),
                       (lambda: ev_plant.sweep(grid={"vehicle.gear_ratio": "8:9:1"}, dt=0.2), "dt")]:
        with pytest.raises(ValueError) as caught:
            call()
        assert str(caught.value).startswith(f"{name}: the model step must be in (0, 0.1] s"), caught.value
        assert "--" not in str(caught.value)


def test_parameter_fit_and_map_errors_name_no_cli_flag_and_list_the_group():
    calls = [
        lambda: ev_plant.Params().set("vehicle.mass", 1),
        lambda: ev_plant.Params().set("battery.cells_parallel", 2.5),
        lambda: ev_plant.sweep(grid={"vehicle.gear_rati": "8:9:1"}),
        lambda: ev_plant.calibrate(measured=[REPO_ROOT / "examples" / "calibration" / "synthetic_wltc_1hz.csv"],
                                   fit={"vehicle.mass_kg": (2000.0, 3000.0)}),
        lambda: ev_plant.calibrate(measured=[REPO_ROOT / "examples" / "calibration" / "synthetic_wltc_1hz.csv"],
                                   fit={"vehicle.mass_kg": (1000.0, 2000.0)}, maps=["speed=vehicle_speed"]),
    ]
    for call in calls:
        with pytest.raises(ValueError) as caught:
            call()
        assert "--" not in str(caught.value), caught.value
    with pytest.raises(ev_plant.ParameterError) as caught:
        ev_plant.Params().set("vehicle.mass", 1)
    text = str(caught.value)
    assert "did you mean `vehicle.mass_kg`" in text and "`vehicle` has: mass_kg, " in text, text
    assert "gear_ratio" in text


def test_the_gil_is_released_while_simulate_runs():
    started, finished = threading.Event(), threading.Event()

    def long_run():
        started.set()
        ev_plant.simulate(laps=300, columns=False)
        finished.set()

    worker = threading.Thread(target=long_run)
    worker.start()
    started.wait()
    # With the GIL held through the run this thread could not tick until the run returned.
    ticks = 0
    while ticks < 20 and not finished.is_set():
        time.sleep(0.001)
        ticks += 1
    ran_alongside = not finished.is_set()
    worker.join()
    assert ran_alongside and ticks == 20


def test_ctrl_c_interrupts_a_long_simulate(venv_python):
    script = (
        "import sys, ev_plant\n"
        "print('started', flush=True)\n"
        "ev_plant.simulate(laps=100000, columns=False)\n"
        "print('finished', flush=True)\n"
    )
    child, _ = interrupt_in_call([str(venv_python), "-c", script])
    out, err = child.stdout, child.stderr
    assert "finished" not in out
    assert "KeyboardInterrupt" in err, err
    # 100000 laps would be 18 000 000 000 steps: it stopped long before.
    assert "simulate stopped after" in err or child.returncode == -signal.SIGINT


def test_perf_gives_the_summarys_performance_keys():
    result = ev_plant.simulate(cycle="wltc_class1", columns=False)
    tests = ev_plant.perf(cycle="wltc_class1")
    for key, value in tests.items():
        assert result.summary[key] == value, key
    assert tests["top_speed_limit"] in {"motor_power", "motor_rpm", "motor_torque", "battery"}


def test_params_cycles_and_jobs_pickle_for_other_processes(tmp_path):
    params = ev_plant.Params().set(vehicle__gear_ratio=7)
    cycle = ev_plant.Cycle(short_cycle_csv(tmp_path / "short.csv"))
    assert pickle.loads(pickle.dumps(params)).flat() == params.flat()
    assert np.array_equal(pickle.loads(pickle.dumps(cycle)).speed_mps, cycle.speed_mps)
    assert pickle.loads(pickle.dumps(params)).overrides == ["vehicle.gear_ratio=7"]


def load_example(name: str):
    import importlib.util

    path = REPO_ROOT / "crates" / "ev_py" / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_pd_closed_loop_example_follows_wltc_class1():
    result = load_example("pd_closed_loop").run("wltc_class1")
    # A PD without feed-forward lags the launches by a few km/h; the energy is the model driver's
    # within a few per cent (same vehicle, same trace).
    assert result["max_speed_error_kmh"] < 8.0
    model = ev_plant.simulate(cycle="wltc_class1", columns=False).summary
    assert abs(result["wh_per_km"] / model["wh_per_km"] - 1.0) < 0.05


@pytest.mark.dds
def test_the_rclpy_controller_example_holds_its_cruise_speed_against_the_in_process_plant():
    speed_mps = load_example("rclpy_controller_in_process").settle(60.0)
    # Proportional control: it settles below the 50 km/h target by the accelerator that holds
    # 50 km/h divided by the gain (0.3 per m/s): a few km/h, never above the target.
    assert 40.0 / 3.6 < speed_mps < 50.0 / 3.6


# --- what a new user tripped over ----------------------------------------------------------------


def test_a_sweep_grid_list_runs_exactly_its_values_and_anything_else_is_refused_up_front():
    for values in ([3, 4, 5], [8.0, 8.5, 9.0, 9.5], np.array([8.0, 9.0])):
        result = ev_plant.sweep(grid={"vehicle.gear_ratio": values}, cycle="wltc_class1", workers=1)
        assert [p["vehicle.gear_ratio"] for p in result.points] == [float(v) for v in values]
        assert all("error" not in p for p in result.points), result.points
    # A tuple is (start, stop, step), STOP included.
    assert len(ev_plant.sweep(grid={"vehicle.gear_ratio": (3, 5, 1)}, cycle="wltc_class1", workers=1).points) == 3
    for bad in ({3, 4}, (3, 4), {"a": 1}, None, np.zeros((2, 2))):
        with pytest.raises(TypeError, match="grid\\['vehicle.gear_ratio'\\]"):
            ev_plant.sweep(grid={"vehicle.gear_ratio": bad}, cycle="wltc_class1")
    with pytest.raises(ValueError, match="is given twice"):
        ev_plant.sweep(grid={"vehicle.gear_ratio": [8, 8]}, cycle="wltc_class1")
    # A fixed value of the wrong type fails before any point runs, naming the key.
    with pytest.raises(ValueError, match="key `vehicle.gear_ratio`: invalid type"):
        ev_plant.sweep(grid={"vehicle.gear_ratio": "abc"}, cycle="wltc_class1")


def test_a_plant_shared_between_threads_takes_turns_and_ends_consistent():
    plant = ev_plant.Plant()
    n = 200_000
    accelerator, brake = np.full(n, 0.3), np.zeros(n)
    errors = []

    def drive():
        try:
            plant.step_many(accelerator, brake, columns=["speed_mps"])
            for _ in range(100):
                plant.step(0.3, 0.0)
        except Exception as e:  # noqa: BLE001 — the test reports whatever was raised
            errors.append(e)

    threads = [threading.Thread(target=drive) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    # Every step of every thread was taken, one after another.
    assert plant.state.step == 4 * (n + 100)


def test_ctrl_c_in_step_many_raises_at_once_and_rolls_the_plant_back(venv_python):
    # The inputs are made before `started`, so the signal finds the native loop running (a
    # signal during their making would be raised by Python before the call).
    script = (
        "import numpy as np, ev_plant\n"
        "plant = ev_plant.Plant()\n"
        "plant.step(0.5, 0.0)\n"
        "n = 20_000_000\n"
        "a, b = np.full(n, 0.3).tobytes(), np.zeros(n).tobytes()\n"
        "print('started', flush=True)\n"
        "try:\n"
        "    plant._step_many(a, b, None, [])\n"
        "    print('finished', flush=True)\n"
        "except KeyboardInterrupt as e:\n"
        "    print('interrupted', plant.state.step, e, flush=True)\n"
    )
    child = subprocess.Popen([str(venv_python), "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "started"
        time.sleep(0.3)
        signalled = time.monotonic()
        child.send_signal(signal.SIGINT)
        line = child.stdout.readline()
        answered_s = time.monotonic() - signalled
        out, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    print(f"step_many answered SIGINT after {answered_s * 1e3:.0f} ms")
    # The plant is where the call found it: after the one step before.
    assert line.startswith("interrupted 1 step_many interrupted after "), (line, out, err)
    assert "of 20000000 steps; the plant is rolled back to where the call found it" in line


def test_params_overlays_equality_and_a_plant_pickled_steps_on_bit_for_bit(tmp_path):
    overlay = tmp_path / "heavier.yaml"
    overlay.write_text("/**:\n  ros__parameters:\n    vehicle:\n      mass_kg: 1600.0\n")
    heavier = ev_plant.Params().overlay(overlay)
    assert heavier["vehicle.mass_kg"] == 1600.0
    assert heavier.set(vehicle__gear_ratio=8)["vehicle.gear_ratio"] == 8
    base = REPO_ROOT / "params" / "safari.yaml"
    assert ev_plant.Params.from_yaml(base, overlay) == heavier
    assert ev_plant.Params() == ev_plant.Params() == ev_plant.Params.from_yaml(base)
    assert ev_plant.Params() != heavier
    # An overlay survives a pickle and a sweep (the merged file goes with it).
    assert pickle.loads(pickle.dumps(heavier)) == heavier
    swept = ev_plant.sweep(heavier, grid={"vehicle.gear_ratio": [8.0]}, cycle="wltc_class1", workers=1)
    assert swept.points[0]["wh_per_km"] == ev_plant.simulate(heavier.set(vehicle__gear_ratio=8.0), "wltc_class1", columns=False).summary["wh_per_km"]

    plant = ev_plant.Plant(heavier)
    for _ in range(500):
        plant.step(0.6, 0.0)
    step = plant.step(0.6, 0.0)
    copy = pickle.loads(pickle.dumps(plant))
    assert type(copy) is ev_plant.Plant and copy.params == heavier and copy.dt_s == plant.dt_s
    state = pickle.loads(pickle.dumps(plant.state))
    assert state.step == plant.state.step == 501
    def steps(p):  # every column, NaN (the plant's reference_speed_mps) equal to NaN
        return np.array([list(p.step(0.2, 0.1).to_dict().values()) for _ in range(300)])

    ahead = steps(plant)
    assert np.array_equal(steps(copy), ahead, equal_nan=True)
    plant.state = state
    assert np.array_equal(steps(plant), ahead, equal_nan=True)
    assert np.array_equal(list(pickle.loads(pickle.dumps(step)).to_dict().values()),
                          list(step.to_dict().values()), equal_nan=True)


def test_a_step_is_read_only_and_says_so():
    step = ev_plant.Plant().step(0.5, 0.0)
    with pytest.raises(AttributeError, match="a Step is read-only: .*`speed_mps` is one of its columns"):
        step.speed_mps = 3.0
    with pytest.raises(AttributeError, match="read-only"):
        del step.soc
    with pytest.raises(AttributeError, match="Step has no column `speed`"):
        step.speed


def test_cycle_from_arrays_refuses_2d_arrays_and_impossible_speeds_and_takes_kmh():
    with pytest.raises(ValueError, match="must be one-dimensional"):
        ev_plant.Cycle.from_arrays(np.array([[0.0, 1.0], [2.0, 3.0]]), np.zeros((2, 2)))
    with pytest.raises(ev_plant.CycleFileError, match="sample 1: speed_mps 1000.0 is 3600 km/h, beyond any road vehicle"):
        ev_plant.Cycle.from_arrays([0.0, 1.0], [0.0, 1000.0])
    kmh = ev_plant.Cycle.from_arrays([0.0, 10.0, 20.0], speed_kmh=[0.0, 36.0, 72.0])
    assert kmh.speed_mps == pytest.approx([0.0, 10.0, 20.0])
    with pytest.raises(ValueError, match="give one of speed_mps or speed_kmh"):
        ev_plant.Cycle.from_arrays([0.0, 1.0], [0.0, 1.0], speed_kmh=[0.0, 1.0])
