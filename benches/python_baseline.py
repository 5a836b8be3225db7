"""The baseline a user would write instead: the same model (docs/model.md, as crates/ev_model/src/model/ and
crates/ev_model/src/sim.rs implement it) as a straightforward Python forward loop, one step per iteration.

Plain Python floats (per-element NumPy calls on scalars are slower than `math`; a fair baseline
is not slowed down on purpose) and only the standard library plus PyYAML, so that the rclpy
baseline plant (benches/rclpy_plant.py) can import the same `Plant` and `Driver` in the ROS venv.
As a script: prints one JSON object with the median wall time of the loop over `--runs` runs and
the Wh/km, which must agree with `ev_plant simulate` within 0.5 % (benches/report.py checks it).
"""

import argparse
import bisect
import csv
import json
import math
import statistics
import sys
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent
G = 9.81


def load_params(path: Path = REPO / "params" / "safari.yaml") -> dict:
    return yaml.safe_load(path.read_text())["/**"]["ros__parameters"]


def load_cycle(path: Path):
    with path.open() as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    return [float(r["time_s"]) for r in rows], [float(r["speed_mps"]) for r in rows]


class Driver:
    """PD on the speed error with a filtered derivative, plus feed-forward of a_ref."""

    def __init__(self, p: dict):
        veh, drv = p["vehicle"], p["driver"]
        self.kp, self.kd, self.kff = drv["kp"], drv["kd"], drv["feedforward_gain"]
        self.tau = drv["derivative_filter_tau_s"]
        self.m_eff = veh["mass_kg"] * veh["rotary_inertia_factor"]
        self.full_acc_n = (
            p["motor"]["max_torque_nm"] * veh["gear_ratio"] * veh["transmission_efficiency"] / veh["wheel_radius_m"]
        )
        self.full_brk_n = veh["adhesion_coefficient"] * veh["mass_kg"] * G
        self.prev_ref = None
        self.prev_err = self.err_rate = 0.0

    def command(self, ref: float, v: float, dt: float):
        err = ref - v
        if self.prev_ref is None:
            a_ref = raw_rate = 0.0
        else:
            a_ref = (ref - self.prev_ref) / dt
            raw_rate = (err - self.prev_err) / dt
        self.err_rate += -math.expm1(-dt / self.tau) * (raw_rate - self.err_rate)
        self.prev_ref, self.prev_err = ref, err
        force = self.m_eff * (self.kff * a_ref + self.kp * err + self.kd * self.err_rate)
        if force > 0:
            return min(force / self.full_acc_n, 1.0), 0.0
        if force < 0:
            return 0.0, min(-force / self.full_brk_n, 1.0)
        return 0.0, 0.0


class Plant:
    """Vehicle, motor, series regen braking and the Shepherd/Tremblay pack, one step at a time."""

    def __init__(self, p: dict):
        veh, mot, bat = p["vehicle"], p["motor"], p["battery"]
        self.m = veh["mass_kg"]
        self.m_eff = self.m * veh["rotary_inertia_factor"]
        self.rw, self.gr, self.eta_t = veh["wheel_radius_m"], veh["gear_ratio"], veh["transmission_efficiency"]
        self.aero_k = 0.5 * veh["air_density_kg_m3"] * veh["drag_coefficient"] * veh["frontal_area_m2"]
        self.c0, self.vref_kmh = veh["rolling_resistance_c0"], veh["rolling_resistance_speed_ref_kmh"]
        grade = math.radians(p["road"]["grade_deg"])
        self.sin_g, self.cos_g = math.sin(grade), math.cos(grade)
        self.x_bmax = veh["adhesion_coefficient"] * self.m * G
        self.t_max = mot["max_torque_nm"]
        self.eta_d = mot["efficiency"] * mot["inverter_efficiency"]
        self.env_rpm, self.env_nm = mot["torque_curve_rpm"], mot["torque_curve_nm"]
        self.p_regen_max = p["brakes"]["max_regen_power_w"]
        self.p_aux = p["auxiliary"]["power_w"]
        self.e0, self.r0, self.a_v = bat["cell_e0_v"], bat["cell_r0_ohm"], bat["cell_a_v"]
        self.b_ah, self.k, self.q = bat["cell_b_per_ah"], bat["cell_k_v_per_ah"], bat["cell_capacity_ah"]
        self.n_cells, self.n_s, self.n_p = bat["cells_total"], bat["cells_series"], bat["cells_parallel"]
        self.soc_min, self.soc_max, self.tau_i = bat["soc_min"], bat["soc_max"], bat["current_filter_tau_s"]
        self.soc = bat["soc_initial"]
        self.v = self.dist = self.i_filt = self.e_batt_j = 0.0
        self.steps = 0
        # Outputs of the last step, for a plant node to publish.
        self.accelerator = self.brake = self.torque_nm = self.rpm = 0.0
        self.pack_voltage_v = self.pack_current_a = self.pack_power_w = 0.0

    def envelope(self, rpm: float) -> float:
        rpm_t, nm_t = self.env_rpm, self.env_nm
        if rpm > rpm_t[-1]:
            return 0.0
        if rpm <= rpm_t[0]:
            return min(nm_t[0], self.t_max)
        j = bisect.bisect_left(rpm_t, rpm) - 1
        w = (rpm - rpm_t[j]) / (rpm_t[j + 1] - rpm_t[j])
        return min(nm_t[j] + w * (nm_t[j + 1] - nm_t[j]), self.t_max)

    def step(self, acc: float, brake: float, dt: float) -> None:
        if not (math.isfinite(acc) and 0.0 <= acc <= 1.0):
            acc = min(max(acc, 0.0), 1.0) if math.isfinite(acc) else 0.0
        if not (math.isfinite(brake) and 0.0 <= brake <= 1.0):
            brake = min(max(brake, 0.0), 1.0) if math.isfinite(brake) else 0.0
        if acc > 0 and brake > 0:
            acc = 0.0  # the brake wins
        v, soc, q, gr, rw, eta_t, x_bmax = self.v, self.soc, self.q, self.gr, self.rw, self.eta_t, self.x_bmax
        omega = v * gr / rw
        rpm = omega * 30.0 / math.pi
        # Battery open-circuit voltage and power limit.
        it = min(max((1.0 - soc) * q, 0.0), q * (1.0 - 1e-6))
        pol = self.k * q / (q - it)
        i_filt = self.i_filt
        filt_term = pol * i_filt if i_filt >= 0 else self.k * q / max(it + 0.1 * q, q * 1e-6) * i_filt
        voc = self.e0 - pol * it + self.a_v * math.exp(-self.b_ah * it) - filt_term
        p_pack_max = self.n_cells * voc * voc / (4.0 * self.r0)
        empty, full = soc <= self.soc_min, soc >= self.soc_max

        avail = self.envelope(rpm)
        torque = 0.0 if empty else min(acc * self.t_max, avail)

        # Road loads and series braking: regen first, friction the rest.
        aero = self.aero_k * v * v
        rolling = self.c0 * (1.0 + v * 3.6 / self.vref_kmh) * self.m * G * self.cos_g
        grade_n = self.m * G * self.sin_g
        regen_f = fric_f = 0.0
        if brake > 0:
            em_avail = 0.0
            if not full and omega > 1.0:
                dem_tq = brake * x_bmax * v * eta_t / omega
                lim_tq = min(self.p_regen_max / omega, avail)
                em_avail = brake if dem_tq <= lim_tq else lim_tq * gr / (eta_t * rw) / x_bmax
            d_regen = min(brake, em_avail)
            regen_f = d_regen * x_bmax
            fric_f = (brake - d_regen) * x_bmax
        regen_tq = regen_f * rw * eta_t / gr
        resist = aero + rolling + regen_f + fric_f
        aux = min(self.p_aux, p_pack_max)
        m_eff = self.m_eff

        def motion(tq):
            # Forces held over the step; exact displacement, stop within the step.
            net = tq * gr * eta_t / rw - grade_n - resist
            if v <= 0 and net <= 0:
                return 0.0, 0.0
            a = net / m_eff
            v1 = v + a * dt
            if v1 < 0:
                return 0.0, 0.5 * v * v / -a
            return v1, 0.5 * (v + v1) * dt

        v1, d = motion(torque)
        shaft = torque * d * gr / rw / dt
        elec = shaft / self.eta_d
        budget = p_pack_max - aux
        if elec > budget:
            torque *= max(budget / elec, 0.0)
            v1, d = motion(torque)
            shaft = torque * d * gr / rw / dt
            elec = min(shaft / self.eta_d, max(budget, 0.0))
        regen_elec = -regen_tq * d * gr / rw / dt * self.eta_d
        p_pack = elec + regen_elec + aux

        # Battery: eq. 16 current (stable form), Coulomb counting, i* filter.
        p_cell = p_pack / self.n_cells
        root = voc + math.sqrt(max(voc * voc - 4.0 * self.r0 * p_cell, 0.0))
        i_cell = 2.0 * p_cell / root if root > 0 else 0.0
        self.soc = min(max(soc - i_cell * dt / (3600.0 * q), 0.0), 1.0)
        self.i_filt = i_filt + -math.expm1(-dt / self.tau_i) * (i_cell - i_filt)

        self.e_batt_j += p_pack * dt
        self.v = v1
        self.dist += d
        self.steps += 1
        self.accelerator, self.brake, self.rpm = acc, brake, rpm
        self.torque_nm = torque - (regen_tq if d > 0 else 0.0)
        self.pack_voltage_v = (voc - self.r0 * i_cell) * self.n_s
        self.pack_current_a = i_cell * self.n_p
        self.pack_power_w = p_pack

    def wh_per_km(self) -> float:
        return self.e_batt_j / 3600.0 / (self.dist / 1000.0) if self.dist >= 1.0 else 0.0


def simulate(p: dict, cyc_t: list, cyc_v: list, dt: float) -> dict:
    """Drive the cycle once, as sim::run does (time in whole nanoseconds, linear reference)."""
    plant, driver = Plant(p), Driver(p)
    dt_ns = round(dt * 1e9)
    duration_ns = round((cyc_t[-1] - cyc_t[0]) * 1e9)
    n_steps = -(-duration_ns // dt_ns)
    t0, last, idx = cyc_t[0], len(cyc_t) - 1, 0

    def reference(t):
        nonlocal idx
        while idx < last and cyc_t[idx + 1] <= t:
            idx += 1
        if idx == last:
            return cyc_v[last]
        w = (t - cyc_t[idx]) / (cyc_t[idx + 1] - cyc_t[idx])
        return cyc_v[idx] + w * (cyc_v[idx + 1] - cyc_v[idx])

    ref = reference(t0)
    for k in range(n_steps):
        acc, brake = driver.command(ref, plant.v, dt)
        plant.step(acc, brake, dt)
        ref = reference(t0 + min((k + 1) * dt_ns, duration_ns) * 1e-9)
    return {
        "steps": plant.steps,
        "distance_km": plant.dist / 1000.0,
        "energy_wh": plant.e_batt_j / 3600.0,
        "wh_per_km": plant.wh_per_km(),
        "soc_end": plant.soc,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--params", type=Path, default=REPO / "params" / "safari.yaml")
    ap.add_argument("--cycle", type=Path, default=REPO / "cycles" / "wltc_class3b.csv")
    args = ap.parse_args()
    p = load_params(args.params)
    t, v = load_cycle(args.cycle)
    walls, cpus, result = [], [], None
    for _ in range(args.runs):
        w0, c0 = time.perf_counter(), time.process_time()
        result = simulate(p, t, v, args.dt)
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    result.update(
        runs=args.runs,
        dt_s=args.dt,
        wall_time_s_median=statistics.median(walls),
        wall_time_s_all=walls,
        cpu_time_s_median=statistics.median(cpus),
        sim_time_s=t[-1] - t[0],
    )
    json.dump(result, sys.stdout)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
