"""The cabin, HVAC and pack conditioning side by side with FASTSim 3.1: its bundled 2020 Bolt
(`2020 Chevrolet Bolt EV thrml.yaml`) on UDDS from a cold start at −6.7, 0, 10, 22 and 35 °C.

Runs in the bench venv (benches/run.sh; FASTSim 3.1.0).
- `--write-params`: writes params/vehicles/bolt_2020_thermal.yaml, the library's bolt_2020 with
  FASTSim's cabin, HVAC and pack thermal model mapped onto ev_plant's keys (docs/model.md,
  "Cabin and climate control"), each value's comment saying where it came from.
- Then, at each ambient, both models from a cold start (cabin and pack at the ambient):
  ev_plant `simulate --params bolt_2020_thermal --cycle udds --set
  environment.ambient_temperature_c=T --json`, FASTSim with the cycle's `temp_amb_air_kelvin`
  at T and its cabin's and pack's temperature set to T. Wh/km at the pack terminals (aux and
  HVAC included), and the HVAC's electrical energy split into cabin and pack.
Prints JSON; `--update BENCHMARKS.md` rewrites its `fastsim-thermal` table.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

import fastsim as fs

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fastsim_wltc import cycle_dict  # noqa: E402
from marked import replace_block  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
SOURCE = REPO / "tests" / "fixtures" / "fastsim" / "2020_Chevrolet_Bolt_EV_thrml.yaml"
BASE = REPO / "params" / "vehicles" / "bolt_2020.yaml"
OUT = REPO / "params" / "vehicles" / "bolt_2020_thermal.yaml"
UDDS = REPO / "cycles" / "udds.csv"
AMBIENTS_C = [-6.7, 0.0, 10.0, 22.0, 35.0]
ZERO_C_K = 273.15
MPH = 0.44704

# Air near 0 °C at sea level, for FASTSim's flat-plate film over the cabin (its correlation,
# evaluated here once for the mapping): density, viscosity, conductivity, Prandtl number.
AIR = {"rho": 1.27, "mu": 1.73e-5, "k": 0.0243, "pr": 0.711}


def film_htc(speed_mps: float, length_m: float) -> float:
    """Outside film coefficient of a flat plate of `length_m` at `speed_mps` (Incropera's
    laminar and mixed correlations, as FASTSim's cabin uses them) [W/(m²·K)]."""
    re = AIR["rho"] * speed_mps * length_m / AIR["mu"]
    if re < 5e5:
        nu = 0.664 * math.sqrt(re) * AIR["pr"] ** (1 / 3)
    else:
        nu = (0.037 * re**0.8 - 871.0) * AIR["pr"] ** (1 / 3)
    return nu * AIR["k"] / length_m


def cabin_conductance(cab: dict, speeds: list) -> tuple:
    """FASTSim's cabin conductance to the ambient at each speed of the cycle, averaged over
    its time: the shell in series with the moving film (above 2 mph) or the stop film."""
    length, width = cab["length_meters"], cab["width_meters"]
    area = length * width
    shell = cab["cab_shell_htc_to_amb_watts_per_square_meter_kelvin"]
    stop = cab["cab_htc_to_amb_stop_watts_per_square_meter_kelvin"]
    ua = []
    for v in speeds:
        film = film_htc(v, length) if v > 2 * MPH else stop
        ua.append(area / (1 / film + 1 / shell))
    return sum(ua) / len(ua), area / (1 / stop + 1 / shell), area


def mapped() -> dict:
    """FASTSim's thermal groups as ev_plant's, with where each value came from."""
    src = yaml.safe_load(SOURCE.read_text())
    cab = src["cabin"]["LumpedCabin"]
    hv = src["hvac"]["LumpedCabinAndRES"]
    th = src["pt_type"]["BatteryElectricVehicle"]["res"]["thrml"]["RESLumpedThermal"]
    base = yaml.safe_load(BASE.read_text())["/**"]["ros__parameters"]
    cells = base["battery"]["cells_total"]
    speeds = cycle_dict(UDDS)["speed_meters_per_second"]
    ua_mean, ua_stop, area = cabin_conductance(cab, speeds)
    te_set_cab = hv["te_set_cab_kelvin"] - ZERO_C_K
    # FASTSim's COP is a fraction of the ideal cycle's; ev_plant's is constant: the fraction at
    # the set point against a 35 °C afternoon.
    cooling_cop = hv["frac_of_ideal_cop"] * hv["te_set_cab_kelvin"] / (35.0 - te_set_cab)
    cop_note = (f"FASTSim `hvac.frac_of_ideal_cop` ({hv['frac_of_ideal_cop']:.4f}) x the ideal COP at "
                f"the set point against 35 °C, T_set/(35 °C - T_set) (FASTSim's varies with the temperatures)")

    def control(kind: str, deadband: str, p: str, i: str, imax: str, aux_max: str, heat: str, cop_note_: str) -> list:
        return [
            ("model", "active", f"FASTSim `hvac.LumpedCabinAndRES` acts on the {kind}"),
            ("set_point_c", hv[f"te_set_{'cab' if kind == 'cabin' else 'res'}_kelvin"] - ZERO_C_K,
             f"FASTSim `hvac.te_set_{'cab' if kind == 'cabin' else 'res'}_kelvin` in °C"),
            ("deadband_k", hv[deadband], f"FASTSim `hvac.{deadband}`"),
            ("proportional_gain_w_per_k", hv[p], f"FASTSim `hvac.{p}`"),
            ("integral_gain_w_per_k_s", hv[i], f"FASTSim `hvac.{i}`"),
            ("integral_max_w", hv[imax], f"FASTSim `hvac.{imax}`"),
            ("max_thermal_power_w", hv["pwr_thrml_max_watts"], "FASTSim `hvac.pwr_thrml_max_watts`"),
            ("max_electrical_power_w", hv[aux_max], f"FASTSim `hvac.{aux_max}`"),
            ("heating", "resistive" if hv[heat] == "ResistanceHeater" else "heat_pump", f"FASTSim `hvac.{heat}`: {hv[heat]}"),
            ("heating_cop", 1.0, "not used with a resistive heater"),
            ("cooling_cop", cooling_cop, cop_note_),
        ]

    return {
        "environment": [
            ("ambient_temperature_c", 22.0, "FASTSim's standard air, 22 °C (a run sets its own)"),
        ],
        "battery.thermal": [
            ("model", "lumped", "FASTSim `pt_type.BatteryElectricVehicle.res.thrml.RESLumpedThermal`"),
            ("cell_thermal_resistance_k_per_w", cells / th["conductance_to_amb_watts_per_kelvin"],
             f"derived: cells_total ({cells}) over FASTSim `res.thrml.conductance_to_amb_watts_per_kelvin` "
             f"({th['conductance_to_amb_watts_per_kelvin']:.3f} W/K), per cell"),
            ("time_constant_s", th["heat_capacitance_joules_per_kelvin"] / th["conductance_to_amb_watts_per_kelvin"],
             "derived: FASTSim `res.thrml.heat_capacitance_joules_per_kelvin` over its conductance to the ambient"),
        ],
        "battery.thermal.conditioning": control(
            "pack", "te_deadband_res_kelvin", "p_res_watts_per_kelvin", "i_res", "pwr_i_max_res_watts",
            "pwr_aux_for_hvac_res_max_watts", "res_heat_source", cop_note),
        "cabin": [
            ("model", "lumped", "FASTSim `cabin.LumpedCabin`"),
            ("heat_capacity_j_per_k", cab["heat_capacitance_joules_per_kelvin"],
             "FASTSim `cabin.heat_capacitance_joules_per_kelvin`"),
            ("conductance_w_per_k", ua_mean,
             f"derived: FASTSim's cabin conductance averaged over UDDS's time: its {area:.2f} m² "
             f"(`length_meters` x `width_meters`), `cab_shell_htc_to_amb` in series with its flat-plate "
             f"film at the cycle's speed, or with `cab_htc_to_amb_stop` at a stop ({ua_stop:.1f} W/K)"),
            ("solar_load_w", 0.0, "FASTSim's cycle carries no solar load here"),
        ],
        "cabin.hvac": control(
            "cabin", "te_deadband_cab_kelvin", "p_cabin_watts_per_kelvin", "i_cabin", "pwr_i_max_cabin_watts",
            "pwr_aux_for_hvac_cab_max_watts", "cabin_heat_source", cop_note),
    }


def yaml_value(v) -> str:
    return v if isinstance(v, str) else repr(float(v))


def write_params() -> None:
    """bolt_2020.yaml with the thermal groups inserted where the parameter file has them."""
    groups = mapped()
    lines = BASE.read_text().splitlines()
    header = [
        "# 2020 Chevrolet Bolt EV with FASTSim's cabin, HVAC and pack thermal model: bolt_2020 (imported by",
        "# `ev_plant import fastsim`) with the thermal groups mapped by `benches/fastsim_thermal.py --write-params`.",
    ]
    body = [line for line in lines[1:]]
    out = header + body[: body.index("    road:")]

    def block(name: str, indent: int) -> list:
        pad = " " * indent
        text = []
        for key, value, note in groups[name]:
            text += [f"{pad}# {note}", f"{pad}{key}: {yaml_value(value)}"]
        return text

    rest = body[body.index("    road:"):]
    # environment after road (the file's order), the pack's model after the cells, the cabin last.
    road_end = rest.index("    motor:")
    out += rest[:road_end] + ["    environment:"] + block("environment", 6)
    rest = rest[road_end:]
    driver = rest.index("    driver:")
    out += rest[:driver] + ["      thermal:"] + block("battery.thermal", 8)
    out += ["        conditioning:"] + block("battery.thermal.conditioning", 10)
    trailer = [i for i, line in enumerate(rest) if line.startswith("# Not represented")][0]
    out += rest[driver:trailer] + ["    cabin:"] + block("cabin", 6) + ["      hvac:"] + block("cabin.hvac", 8)
    notes = [line for line in rest[trailer:] if not line.startswith(("#   cabin:", "#   hvac:", "#   pt_type.BatteryElectricVehicle.res.thrml:"))]
    notes[0] = notes[0].replace("14 fields", f"{len(notes) - 1} fields")
    notes.append("# Not mapped from FASTSim's thermal groups: the HVAC's derivative gains (d_cabin, d_res), the pack's")
    notes.append("# conductance to the cabin (conductance_to_cab_watts_per_kelvin), the battery efficiency's temperature")
    notes.append("# dependence (eff_interp over temperature); docs/model.md, \"Cabin and climate control\".")
    OUT.write_text("\n".join(out + notes) + "\n")


def ours(bin_path: Path, ambient_c: float, dt: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        summary = Path(tmp) / "s.json"
        subprocess.run(
            [str(bin_path), "simulate", "--params", "bolt_2020_thermal", "--cycle", "udds", "--dt", str(dt),
             "--set", f"environment.ambient_temperature_c={ambient_c}", "--json", str(summary), "-q"],
            check=True, capture_output=True,
        )
        s = json.loads(summary.read_text())
    return {
        "wh_per_km": s["wh_per_km"],
        "hvac_cabin_wh": s["ledger_wh"]["hvac_cabin"],
        "hvac_battery_wh": s["ledger_wh"]["hvac_battery"],
        "cabin_end_c": s["cabin_temperature_end_c"],
        "battery_end_c": s["battery_temperature_end_c"],
    }


def fastsim3(ambient_c: float) -> dict:
    tk = ambient_c + ZERO_C_K
    doc = fs.Vehicle.from_yaml(SOURCE.read_text()).to_dict()
    doc["cabin"]["LumpedCabin"]["state"].update({"temperature_kelvin": tk, "temp_prev_kelvin": tk})
    doc["pt_type"]["BEV"]["res"]["thrml"]["RESLumpedThermal"]["state"].update(
        {"temperature_kelvin": tk, "temp_prev_kelvin": tk})
    cyc = cycle_dict(UDDS)
    cyc["temp_amb_air_kelvin"] = [tk] * len(cyc["time_seconds"])
    params = fs.SimParams.default().to_dict()
    params["trace_miss_opts"] = "Allow"
    sd = fs.SimDrive(fs.Vehicle.from_dict(doc), fs.Cycle.from_dict(cyc), fs.SimParams.from_dict(params))
    sd.run()
    v = sd.to_dict()["veh"]
    pt = v["pt_type"]["BEV"]
    hs = v["hvac"]["LumpedCabinAndRES"]["state"]
    km = v["state"]["dist_meters"] / 1000.0
    return {
        "wh_per_km": pt["res"]["state"]["energy_out_electrical_joules"] / 3600.0 / km,
        "hvac_cabin_wh": hs["energy_aux_for_cab_hvac_joules"] / 3600.0,
        "hvac_battery_wh": hs["energy_aux_for_res_hvac_joules"] / 3600.0,
        "cabin_end_c": v["cabin"]["LumpedCabin"]["state"]["temperature_kelvin"] - ZERO_C_K,
        "battery_end_c": pt["res"]["thrml"]["RESLumpedThermal"]["state"]["temperature_kelvin"] - ZERO_C_K,
    }


def table(rows: list) -> str:
    lines = [
        "| ambient | Wh/km ours / FASTSim | HVAC cabin Wh ours / FASTSim | pack conditioning Wh ours / FASTSim | cabin, pack at the end °C ours / FASTSim |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        o, f = r["ours"], r["fastsim"]
        lines.append(
            f"| {r['ambient_c']:g} °C | {o['wh_per_km']:.1f} / {f['wh_per_km']:.1f} ({r['difference_pct']:+.1f} %) "
            f"| {o['hvac_cabin_wh']:.0f} / {f['hvac_cabin_wh']:.0f} | {o['hvac_battery_wh']:.0f} / {f['hvac_battery_wh']:.0f} "
            f"| {o['cabin_end_c']:.1f}, {o['battery_end_c']:.1f} / {f['cabin_end_c']:.1f}, {f['battery_end_c']:.1f} |"
        )
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", type=Path, default=REPO / "target" / "release" / "ev_plant")
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--write-params", action="store_true", help=f"write {OUT.relative_to(REPO)} and stop")
    ap.add_argument("--update", type=Path, help="rewrite the `fastsim-thermal` block of this Markdown file")
    args = ap.parse_args()
    if args.write_params:
        write_params()
        return 0
    rows = []
    for t in AMBIENTS_C:
        o, f = ours(args.bin, t, args.dt), fastsim3(t)
        rows.append({"ambient_c": t, "ours": o, "fastsim": f,
                     "difference_pct": 100.0 * (o["wh_per_km"] / f["wh_per_km"] - 1.0)})
        print(f"[fastsim_thermal] {t} °C done", file=sys.stderr)
    json.dump({"fastsim_version": fs.__version__, "rows": rows}, sys.stdout, indent=1)
    print()
    if args.update:
        replace_block(args.update, "fastsim-thermal", table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
