#!/usr/bin/env python3
"""Drive a cycle with the ev_plant FMU in FMPy: the built-in driver follows the cycle's speed.

    ev_plant fmu --out ev_plant.fmu
    launch_scripts/examples/fmpy_drive_cycle.py ev_plant.fmu [--cycle cycles/wltc_class1.csv]
        [--set vehicle.mass_kg=1600] [--csv run.csv]

Needs FMPy (`pip install fmpy`; scripts/setup_python.sh installs it into the test venv). The
cycle CSV has time_s and speed_mps columns, as cycles/*.csv do; FMPy interpolates it linearly.
Prints distance, energy, consumption and final SOC; --csv writes every 10 ms sample.
"""

import argparse
import csv
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

REPO = Path(__file__).resolve().parents[2]
OUTPUTS = ["speed_mps", "distance_m", "soc", "battery_energy_wh", "regen_energy_wh",
           "motor_torque_nm", "pack_voltage_v", "pack_current_a"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fmu", help="the FMU that `ev_plant fmu --out` wrote")
    ap.add_argument("--cycle", default=str(REPO / "cycles" / "wltc_class1.csv"))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a Real parameter's start value, e.g. vehicle.mass_kg=1600")
    ap.add_argument("--csv", help="write the samples here")
    args = ap.parse_args()

    with open(args.cycle, newline="") as f:
        rows = list(csv.DictReader(f))
    # Every input has a column (FMPy warns about a missing one); the pedals stay 0 here.
    names = ["time", "accelerator", "brake", "grade_rad", "reference_speed_mps"]
    inputs = np.zeros(len(rows), dtype=[(n, float) for n in names])
    inputs["time"] = [float(r["time_s"]) for r in rows]
    inputs["reference_speed_mps"] = [float(r["speed_mps"]) for r in rows]

    start_values = {"use_reference_speed": True}
    for assignment in args.set:
        key, value = assignment.split("=", 1)
        start_values[key] = float(value)

    result = simulate_fmu(args.fmu, start_time=float(inputs["time"][0]),
                          stop_time=float(inputs["time"][-1]), output_interval=0.01,
                          input=inputs, output=OUTPUTS, start_values=start_values)
    last = result[-1]
    km = last["distance_m"] / 1000.0
    print(f"{Path(args.cycle).stem}: {km:.3f} km, {last['battery_energy_wh']:.1f} Wh "
          f"({last['battery_energy_wh'] / km:.1f} Wh/km), regen {last['regen_energy_wh']:.1f} Wh, "
          f"SOC {result[0]['soc']:.4f} -> {last['soc']:.4f}, "
          f"lowest pack voltage {result['pack_voltage_v'].min():.2f} V")
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(result.dtype.names)
            w.writerows(result.tolist())


if __name__ == "__main__":
    main()
