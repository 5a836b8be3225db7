"""The Python package (`import ev_plant`) measured: simulate from Python against the CLI's drive
time, Plant.step calls per second, step_many steps per second, and a 1000-point sweep against
FASTSim's Python API over the same 1000 vehicles, in the same run.

    BENCH_VENV/bin/python benches/python_api.py --rounds 5 [--fastsim] > python_api.json

Needs `ev_plant` installed in the interpreter (`pip install ./crates/ev_py`), the `ev_plant`
binary (`--bin`, default target/release/ev_plant) and, with `--fastsim`, FASTSim 3.1.0
(benches/requirements-bench.txt). Prints one JSON object; rounds are interleaved (CLI, Python,
CLI, …) so that a loaded machine slows both alike. Medians are reported.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import ev_plant

REPO = Path(__file__).resolve().parent.parent
# The sweep: 1000 masses, a parameter both models have (FASTSim has no gear ratio).
SWEEP_GRID = {"vehicle.mass_kg": "1000:1999:1"}
SWEEP_POINTS = 1000


def cli_drive_s(binary: Path, cycle: str) -> float:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "s.json"
        subprocess.run([str(binary), "simulate", "--cycle", cycle, "--json", str(out), "-q"], check=True)
        return json.loads(out.read_text())["wall_time_s"]


def python_simulate(cycle: str, columns: bool) -> tuple[float, float]:
    """(the drive's wall time as the summary reports it, the whole call's wall time)."""
    t0 = time.perf_counter()
    result = ev_plant.simulate(cycle=cycle, columns=columns)
    return result.summary["wall_time_s"], time.perf_counter() - t0


def plant_step_calls_per_s(calls: int) -> float:
    plant = ev_plant.Plant(dt_s=0.01)
    step = plant.step
    t0 = time.perf_counter()
    for _ in range(calls):
        step(0.3, 0.0)
    return calls / (time.perf_counter() - t0)


def step_many_steps_per_s(steps: int) -> float:
    plant = ev_plant.Plant(dt_s=0.01)
    accelerator = np.full(steps, 0.3)
    brake = np.zeros(steps)
    t0 = time.perf_counter()
    plant.step_many(accelerator, brake)
    return steps / (time.perf_counter() - t0)


def ev_plant_sweep_s(dt_s: float, workers: int) -> float:
    t0 = time.perf_counter()
    result = ev_plant.sweep(grid=SWEEP_GRID, cycle="wltc_class3b", dt=dt_s, workers=workers)
    elapsed = time.perf_counter() - t0
    assert len(result.points) == SWEEP_POINTS
    return elapsed


def fastsim_sweep_s() -> dict:
    """The same 1000 masses through FASTSim's Python API, one SimDrive each (benches/fastsim_wltc.py
    builds the vehicle), sequentially: FASTSim's Python API has no sweep of its own."""
    sys.path.insert(0, str(REPO / "benches"))
    import fastsim as fs
    import yaml

    import fastsim_wltc

    p = fastsim_wltc.ours(REPO / "params" / "safari.yaml")
    base = yaml.safe_load(fastsim_wltc.vehicle_yaml(p, p["vehicle"]["rolling_resistance_c0"]))
    cyc = fs.Cycle.from_dict(fastsim_wltc.cycle_dict(REPO / "cycles" / "wltc_class3b.csv"))
    sim_params = fs.SimParams.default().to_dict()
    sim_params["trace_miss_opts"] = "Allow"
    sp = fs.SimParams.from_dict(sim_params)
    masses = np.arange(1000.0, 2000.0, 1.0)
    t0 = time.perf_counter()
    for mass in masses:
        base["mass_kilograms"] = float(mass)
        veh = fs.Vehicle.from_yaml(yaml.safe_dump(base, sort_keys=False))
        fs.SimDrive(veh, cyc, sp).run()
    return {"fastsim_version": fs.__version__, "seconds": time.perf_counter() - t0}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--bin", type=Path, default=Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target")) / "release" / "ev_plant")
    ap.add_argument("--cycle", default="wltc_class3b")
    ap.add_argument("--fastsim", action="store_true", help="also time the 1000 points in FASTSim")
    ap.add_argument("--sweep-rounds", type=int, default=1)
    args = ap.parse_args()

    cli, py_drive, py_call, py_cols = [], [], [], []
    for _ in range(args.rounds):
        cli.append(cli_drive_s(args.bin, args.cycle))
        drive, call = python_simulate(args.cycle, columns=False)
        py_drive.append(drive)
        py_call.append(call)
        py_cols.append(python_simulate(args.cycle, columns=True)[1])
    steps = [plant_step_calls_per_s(200_000) for _ in range(args.rounds)]
    many = [step_many_steps_per_s(1_800_000) for _ in range(args.rounds)]
    sweeps = {"ev_plant_dt_0.01_s_1_worker": [], "ev_plant_dt_0.01_s_2_workers": [], "ev_plant_dt_0.1_s_2_workers": [], "fastsim_1_s": []}
    fastsim_version = None
    for _ in range(args.sweep_rounds):
        sweeps["ev_plant_dt_0.01_s_1_worker"].append(ev_plant_sweep_s(0.01, 1))
        if args.fastsim:
            f = fastsim_sweep_s()
            fastsim_version = f["fastsim_version"]
            sweeps["fastsim_1_s"].append(f["seconds"])
        sweeps["ev_plant_dt_0.01_s_2_workers"].append(ev_plant_sweep_s(0.01, 2))
        sweeps["ev_plant_dt_0.1_s_2_workers"].append(ev_plant_sweep_s(0.1, 2))
    med = statistics.median
    out = {
        "rounds": args.rounds,
        "cycle": args.cycle,
        "cli_drive_s": med(cli),
        "python_drive_s": med(py_drive),
        "python_drive_over_cli": med(py_drive) / med(cli),
        "python_simulate_call_s": med(py_call),
        "python_simulate_with_columns_call_s": med(py_cols),
        "plant_step_calls_per_s": med(steps),
        "step_many_steps_per_s": med(many),
        "sweep_points": SWEEP_POINTS,
        "sweep_s": {k: med(v) for k, v in sweeps.items() if v},
        "fastsim_version": fastsim_version,
        "cpu_count": os.cpu_count(),
        "loadavg_1min_at_end": os.getloadavg()[0],
    }
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
