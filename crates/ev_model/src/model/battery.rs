//! Reversible energy storage: the generic (Shepherd/Tremblay) Li-ion cell model scaled to a
//! pack of `N_s × N_p` cells (paper eqs. 15–19).
//!
//! Sign convention inside the model: current and power are positive when discharging.

use serde::{Deserialize, Serialize};

use super::ecm::{BatteryModel, EcmParams};
use super::thermal::{
    Arrhenius, CellConstants, DeratingParams, TemperatureEffectsParams, ThermalParams,
};

/// `battery.*` parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryParams {
    /// E0: battery constant voltage [V].
    pub cell_e0_v: f64,
    /// R0: internal resistance [Ω].
    pub cell_r0_ohm: f64,
    /// A: exponential zone amplitude [V].
    pub cell_a_v: f64,
    /// B: exponential zone time-constant inverse [1/Ah].
    pub cell_b_per_ah: f64,
    /// K: polarization constant [V/Ah].
    pub cell_k_v_per_ah: f64,
    /// Q: cell capacity [Ah].
    pub cell_capacity_ah: f64,
    pub cells_total: u32,
    pub cells_series: u32,
    pub cells_parallel: u32,
    pub nominal_voltage_v: f64,
    pub nominal_capacity_ah: f64,
    /// Share of nominal energy usable for the range estimate (paper §2.5: 85 %).
    pub usable_fraction: f64,
    /// Time constant of the filtered current `i*` (the "battery response time").
    pub current_filter_tau_s: f64,
    pub soc_initial: f64,
    /// At or below this SOC the plant cuts traction (the battery is "empty").
    pub soc_min: f64,
    /// At or above this SOC the plant cuts regen (the battery is "full").
    pub soc_max: f64,
    /// Cell model: `generic` (the paper's, default) or `ecm` (docs/model.md, "Battery").
    #[serde(default)]
    pub model: BatteryModel,
    /// Equivalent-circuit parameters, used when `model: ecm`.
    #[serde(default)]
    pub ecm: EcmParams,
    /// The cells' temperature at the start [°C]; absent: the ambient.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temperature_initial_c: Option<f64>,
    /// The pack's lumped thermal model (docs/model.md, "Battery temperature"); off by default.
    #[serde(default)]
    pub thermal: ThermalParams,
    /// The generic cell at a second ambient temperature; off by default.
    #[serde(default)]
    pub temperature_effects: TemperatureEffectsParams,
    /// The pack's power limit by its temperature (docs/model.md, "Cabin and climate control");
    /// off by default.
    #[serde(default)]
    pub derating: DeratingParams,
}

/// Where the cell model's denominators stop: `Q − it` and `it + 0.1·Q` never get below this
/// fraction of Q, so the voltage stays finite at SOC 0 and 1.
pub(crate) const DENOMINATOR_FLOOR: f64 = 1e-6;

impl BatteryParams {
    /// Table 2's values: the cell without temperature effects (at the nominal ambient).
    #[inline(always)]
    pub fn nominal_cell(&self) -> CellConstants {
        CellConstants {
            e0_v: self.cell_e0_v,
            k_v_per_ah: self.cell_k_v_per_ah,
            r0_ohm: self.cell_r0_ohm,
            capacity_ah: self.cell_capacity_ah,
            e0_v_per_k: 0.0,
        }
    }

    /// The coefficients of the temperature effects, `None` when they are off.
    pub fn arrhenius(&self) -> Option<Arrhenius> {
        Arrhenius::of(&self.nominal_cell(), &self.temperature_effects)
    }

    /// Usable pack energy for the range estimate (eqs. 20–21) [Wh].
    pub fn usable_energy_wh(&self) -> f64 {
        self.usable_fraction * self.nominal_voltage_v * self.nominal_capacity_ah
    }

    /// Open-circuit part of the cell voltage: every term of eq. 15 except `R0·i` [V], with
    /// Table 2's values.
    #[inline]
    pub fn cell_open_circuit_voltage_v(&self, soc: f64, filtered_current_a: f64) -> f64 {
        self.cell_open_circuit_voltage_with_v(&self.nominal_cell(), soc, filtered_current_a)
    }

    /// [`Self::cell_open_circuit_voltage_v`] of the cell `cell` (at its temperature).
    #[inline]
    pub fn cell_open_circuit_voltage_with_v(
        &self,
        cell: &CellConstants,
        soc: f64,
        filtered_current_a: f64,
    ) -> f64 {
        let it = cell.extracted_charge_ah(soc);
        let exp_zone = (-self.cell_b_per_ah * it).exp();
        self.cell_open_circuit_voltage_at_v(cell, it, filtered_current_a, exp_zone)
    }

    /// [`Self::cell_open_circuit_voltage_with_v`] at an extracted charge `it` whose
    /// exponential-zone factor `exp(−B·it)` the caller has already (see [`ExpZoneCache`]).
    #[inline(always)]
    pub fn cell_open_circuit_voltage_at_v(
        &self,
        cell: &CellConstants,
        it: f64,
        filtered_current_a: f64,
        exp_zone: f64,
    ) -> f64 {
        let q = cell.capacity_ah;
        // K·Q/(Q − it), with Q − it = SOC·Q (floored): one divide on the SOC chain.
        let polarization = cell.k_v_per_ah * q / (q - it);
        let filtered_term = if filtered_current_a >= 0.0 {
            polarization * filtered_current_a
        } else {
            // Tremblay's charge form; the paper shows only the discharge form.
            cell.k_v_per_ah * q / (it + 0.1 * q).max(q * DENOMINATOR_FLOOR) * filtered_current_a
        };
        cell.e0_v - polarization * it + self.cell_a_v * exp_zone - filtered_term
    }

    /// The most power the pack can deliver at this open-circuit voltage, `N·V_oc²/(4·R0)` [W].
    #[inline]
    pub fn max_pack_power_w(&self, cell_open_circuit_v: f64) -> f64 {
        pack_power_limit_w(self.cells_total, cell_open_circuit_v, self.cell_r0_ohm)
    }
}

impl CellConstants {
    /// `it`: charge taken out of a cell at this SOC [Ah], kept off the denominators' poles.
    #[inline(always)]
    pub fn extracted_charge_ah(&self, soc: f64) -> f64 {
        let q = self.capacity_ah;
        clamp_on_chain((1.0 - soc) * q, 0.0, q * (1.0 - DENOMINATOR_FLOOR))
    }
}

/// `value.clamp(lo, hi)` for a value on the SOC dependency chain, which is almost always within
/// its bounds: the in-range test is a predicted branch, so the next step need not wait for a
/// min/max pair (≈ 8 cycles of latency per clamp) as it would with `f64::clamp`. Same result,
/// NaN included.
#[inline(always)]
fn clamp_on_chain(value: f64, lo: f64, hi: f64) -> f64 {
    if value >= lo && value <= hi {
        value
    } else {
        clamp_off_chain(value, lo, hi)
    }
}

/// The rare branch of [`clamp_on_chain`], out of line so that it stays a branch.
#[cold]
#[inline(never)]
fn clamp_off_chain(value: f64, lo: f64, hi: f64) -> f64 {
    value.clamp(lo, hi)
}

/// `value.max(lo)` on the SOC chain, as [`clamp_on_chain`] (NaN gives `lo`, as `f64::max` does).
#[inline(always)]
fn at_least_on_chain(value: f64, lo: f64) -> f64 {
    if value >= lo {
        value
    } else {
        at_least_off_chain(value, lo)
    }
}

#[cold]
#[inline(never)]
fn at_least_off_chain(value: f64, lo: f64) -> f64 {
    value.max(lo)
}

/// `N·V_oc²/(4·R)`: the most `cells` cells behind `resistance_ohm` each can deliver [W].
#[inline]
pub fn pack_power_limit_w(cells: u32, cell_open_circuit_v: f64, resistance_ohm: f64) -> f64 {
    f64::from(cells) * cell_open_circuit_v * cell_open_circuit_v * (0.25 / resistance_ohm)
}

/// The smaller root of `R·I² − V_oc·I + P = 0`: the current that delivers `cell_power_w` from a
/// source `V_oc` behind `resistance_ohm`. The caller keeps `P ≤ V_oc²/4R`.
#[inline]
pub fn cell_current_for_power_a(
    cell_open_circuit_v: f64,
    resistance_ohm: f64,
    cell_power_w: f64,
) -> f64 {
    let disc = at_least_on_chain(
        cell_open_circuit_v * cell_open_circuit_v - 4.0 * resistance_ohm * cell_power_w,
        0.0,
    );
    // 2P / (V + √disc) equals (V − √disc)/(2R) without the cancellation at small P.
    let denom = cell_open_circuit_v + disc.sqrt();
    if denom > 0.0 {
        2.0 * cell_power_w / denom
    } else {
        0.0
    }
}

/// `exp(−B·it)` carried from step to step. A 10 ms step moves `it` by ~10⁻⁶–10⁻⁵ Ah, so the new
/// value is the previous one times `exp(−B·Δit)`, whose short series is exact to rounding there: a few
/// multiply-adds on the SOC dependency chain instead of a libm call. A large jump (a SOC set
/// from outside), another `B`, or every `EXP_ZONE_REFRESH_STEPS` steps (so that rounding
/// cannot accumulate past ~10⁻¹³) takes the exponential afresh.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExpZoneCache {
    pub(crate) it_ah: f64,
    pub(crate) b_per_ah: f64,
    pub(crate) value: f64,
    pub(crate) steps_left: u32,
}

pub(crate) const EXP_ZONE_REFRESH_STEPS: u32 = 1024;
/// Largest `|B·Δit|` the series takes: its first omitted term, x⁷/5040, is then < 10⁻²⁰
/// (a cell at 4 A for 10 ms with the paper's B = 26.5/Ah moves x by 3·10⁻⁴).
pub(crate) const EXP_ZONE_SERIES_MAX: f64 = 4e-3;

impl ExpZoneCache {
    #[inline(always)]
    pub fn exp_neg(&mut self, b_per_ah: f64, it_ah: f64) -> f64 {
        let x = -b_per_ah * (it_ah - self.it_ah);
        let value =
            if self.steps_left > 0 && b_per_ah == self.b_per_ah && x.abs() < EXP_ZONE_SERIES_MAX {
                self.steps_left -= 1;
                // exp(x) − 1 = Σ xᵏ/k!, 1 ≤ k ≤ 6, in Estrin's form: the powers of x are formed
                // alongside the coefficients, so the next step waits for ≈ 4 dependent operations
                // instead of Horner's 12. Carrying `value + value·(eˣ − 1)` rather than
                // `value·eˣ` leaves one rounding per step where a nearly constant x (a steady
                // current) would otherwise bias two the same way at every step.
                let x2 = x * x;
                let x4 = x2 * x2;
                let exp_m1 = (x + x2 * (1.0 / 2.0 + x * (1.0 / 6.0)))
                    + x4 * ((1.0 / 24.0 + x * (1.0 / 120.0)) + x2 * (1.0 / 720.0));
                self.value + self.value * exp_m1
            } else {
                self.steps_left = EXP_ZONE_REFRESH_STEPS;
                self.b_per_ah = b_per_ah;
                (-b_per_ah * it_ah).exp()
            };
        self.it_ah = it_ah;
        self.value = value;
        value
    }
}

/// The battery's own state.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BatteryState {
    pub soc: f64,
    /// `i*`: low-pass filtered cell current [A].
    pub filtered_current_a: f64,
}

impl BatteryState {
    pub fn new(params: &BatteryParams) -> Self {
        Self {
            soc: params.soc_initial,
            filtered_current_a: 0.0,
        }
    }
}

/// What one battery step delivered.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BatteryStep {
    pub cell_current_a: f64,
    pub cell_voltage_v: f64,
    pub pack_current_a: f64,
    pub pack_voltage_v: f64,
    /// Terminal power actually delivered (= demanded unless limited) [W].
    pub pack_power_w: f64,
    /// `N·R0·I²` [W].
    pub ohmic_loss_w: f64,
}

/// Draw `pack_power_w` (already within the pack's limit) for `dt_s` from cells with Table 2's
/// values: [`step_at`] of [`BatteryParams::nominal_cell`].
#[inline]
pub fn step(
    params: &BatteryParams,
    state: &mut BatteryState,
    cell_open_circuit_v: f64,
    pack_power_w: f64,
    dt_s: f64,
    filter_gain: f64,
) -> BatteryStep {
    let cell = params.nominal_cell();
    step_at(
        params,
        &cell,
        state,
        cell_open_circuit_v,
        pack_power_w,
        dt_s,
        filter_gain,
    )
}

/// Draw `pack_power_w` (already within the pack's limit) for `dt_s` from cells `cell`: eq. 16
/// for the current, eq. 15 for the voltage, Coulomb counting (eq. 19) for SOC, then the `i*`
/// filter with its exact discrete gain `filter_gain = 1 − exp(−dt/τ)`.
#[inline]
pub fn step_at(
    params: &BatteryParams,
    cell: &CellConstants,
    state: &mut BatteryState,
    cell_open_circuit_v: f64,
    pack_power_w: f64,
    dt_s: f64,
    filter_gain: f64,
) -> BatteryStep {
    let cells = f64::from(params.cells_total);
    let cell_current_a = cell_current_for_power_a(
        cell_open_circuit_v,
        cell.r0_ohm,
        pack_power_w * (1.0 / cells),
    );
    let cell_voltage_v = cell_open_circuit_v - cell.r0_ohm * cell_current_a;
    // The per-step SOC per ampere is a constant of the run: no divide on the SOC chain.
    state.soc = clamp_on_chain(
        state.soc - cell_current_a * (dt_s / (3600.0 * cell.capacity_ah)),
        0.0,
        1.0,
    );
    state.filtered_current_a += filter_gain * (cell_current_a - state.filtered_current_a);
    BatteryStep {
        cell_current_a,
        cell_voltage_v,
        pack_current_a: cell_current_a * f64::from(params.cells_parallel),
        pack_voltage_v: cell_voltage_v * f64::from(params.cells_series),
        pack_power_w,
        ohmic_loss_w: cells * cell.r0_ohm * cell_current_a * cell_current_a,
    }
}

#[cfg(test)]
mod tests {
    use super::ExpZoneCache;

    /// The carried exponential stays within a few ulps of a fresh `exp` along a long drive,
    /// and starts afresh where `it` jumps or `B` changes. The bound pins the rounding of the
    /// carried product: `value·(1 + s)` with `1 + s` rounded biased the same way at every step
    /// of a steady current and reached 1.5·10⁻¹³ here; `value + value·s` stays at ≈ 7·10⁻¹⁵.
    #[test]
    fn exp_zone_cache_tracks_the_exponential_to_rounding() {
        let b_per_ah = 26.5487;
        let mut cache = ExpZoneCache::default();
        let mut it_ah = 0.05;
        let mut worst_rel: f64 = 0.0;
        for k in 0..200_000u32 {
            // A cell at ±4 A for 10 ms, in bursts of discharge and charge.
            let current_a = if (k / 700) % 3 == 0 { -2.5 } else { 4.0 };
            it_ah += current_a * 0.01 / 3600.0;
            let carried = cache.exp_neg(b_per_ah, it_ah);
            let fresh = (-b_per_ah * it_ah).exp();
            worst_rel = worst_rel.max((carried - fresh).abs() / fresh);
        }
        assert!(worst_rel < 2e-14, "worst relative error {worst_rel:e}");

        // A SOC set from outside: no series across the jump.
        let jumped = cache.exp_neg(b_per_ah, 1.5);
        assert_eq!(jumped, (-b_per_ah * 1.5).exp());
        // Another B (a parameter changed at run time): fresh as well.
        let other_b = cache.exp_neg(3.0, 1.5 + 1e-7);
        assert_eq!(other_b, (-3.0f64 * (1.5 + 1e-7)).exp());
    }
}
