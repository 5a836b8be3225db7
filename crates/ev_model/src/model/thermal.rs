//! Battery temperature (docs/model.md, "Battery temperature"): the generic cell's temperature
//! effects in the form of the Simscape generic battery block (E0, K and R0 of the cell
//! temperature, Q of the ambient, from a second parameter set at a second ambient) and a lumped
//! thermal model of the pack (every cell alike: one heat capacity, one thermal resistance to
//! the ambient). Both are off by default, and then no bit of a run changes.

use serde::{Deserialize, Serialize};

use super::climate::PackConditioning;

/// 0 °C in kelvin: the Arrhenius terms take absolute temperatures.
pub const ZERO_CELSIUS_K: f64 = 273.15;

/// The temperatures the model takes, from any key (`environment.ambient_temperature_c`,
/// `battery.temperature_initial_c`, the two ambients of the temperature effects) [°C].
pub const TEMPERATURE_RANGE_C: (f64, f64) = (-60.0, 80.0);

/// The ambient when the parameter file names none [°C]: the nominal ambient of the effects.
pub const DEFAULT_AMBIENT_C: f64 = 25.0;

/// `environment.*` parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvironmentParams {
    /// Air temperature around the pack [°C].
    pub ambient_temperature_c: f64,
}

impl Default for EnvironmentParams {
    fn default() -> Self {
        Self {
            ambient_temperature_c: DEFAULT_AMBIENT_C,
        }
    }
}

/// Which thermal model the pack has (`battery.thermal.model`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ThermalModel {
    /// The cells stay at `battery.temperature_initial_c`; their heat goes straight to the
    /// ambient.
    #[default]
    None,
    /// One lumped heat capacity per cell behind a thermal resistance to the ambient.
    Lumped,
}

/// `battery.thermal.*` parameters, per cell (the pack is `N` such cells side by side).
///
/// The defaults are ASSUMED, not measured: a 2.5 Ah cell with its share of the pack's
/// structure (≈ 90 J/K) cooled by still air inside a closed pack (20 K/W per cell, 0.0083 K/W
/// for the pack of 2400); their product is the time constant, 1800 s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThermalParams {
    pub model: ThermalModel,
    /// Cell to ambient [K/W].
    pub cell_thermal_resistance_k_per_w: f64,
    /// `R_th·C_th` [s].
    pub time_constant_s: f64,
    /// Active heating and cooling of the pack, its power from the pack (docs/model.md, "Cabin
    /// and climate control"); off by default.
    pub conditioning: PackConditioning,
}

impl Default for ThermalParams {
    fn default() -> Self {
        Self {
            model: ThermalModel::None,
            cell_thermal_resistance_k_per_w: 20.0,
            time_constant_s: 1800.0,
            conditioning: PackConditioning::default(),
        }
    }
}

impl ThermalParams {
    /// Heat capacity of one cell, `τ/R_th` [J/K].
    pub fn cell_heat_capacity_j_per_k(&self) -> f64 {
        self.time_constant_s / self.cell_thermal_resistance_k_per_w
    }
}

/// Whether the cell's parameters depend on temperature (`battery.temperature_effects.model`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EffectsModel {
    /// Table 2's values at every temperature.
    #[default]
    None,
    /// E0 linear, K and R0 Arrhenius in the cell temperature, Q linear in the ambient.
    Arrhenius,
}

/// `battery.temperature_effects.*`: the generic cell at a second ambient temperature. The
/// `battery.cell_*` values hold at `nominal_ambient_c`; these four at `second_ambient_c`.
///
/// The defaults are ILLUSTRATIVE, not measured: the paper's cell at 0 °C with twice its
/// resistances and 8 % less capacity; E0 as at 25 °C, so no reversible heat unless a file
/// gives E0 at the second ambient.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TemperatureEffectsParams {
    pub model: EffectsModel,
    /// T1: where `battery.cell_*` were measured [°C].
    pub nominal_ambient_c: f64,
    /// T2: where the values below were measured [°C].
    pub second_ambient_c: f64,
    /// E0 at T2 [V].
    pub cell_e0_v: f64,
    /// K at T2 [V/Ah].
    pub cell_k_v_per_ah: f64,
    /// R0 at T2 [Ω].
    pub cell_r0_ohm: f64,
    /// Q at an ambient of T2 [Ah].
    pub cell_capacity_ah: f64,
}

impl Default for TemperatureEffectsParams {
    fn default() -> Self {
        Self {
            model: EffectsModel::None,
            nominal_ambient_c: DEFAULT_AMBIENT_C,
            second_ambient_c: 0.0,
            cell_e0_v: 3.366,
            cell_k_v_per_ah: 0.0152,
            cell_r0_ohm: 0.02,
            cell_capacity_ah: 2.3,
        }
    }
}

/// The temperature effects' coefficients, derived once from the two parameter sets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrhenius {
    /// `1/T1` [1/K].
    pub inverse_nominal_k: f64,
    pub nominal_c: f64,
    /// ∂E/∂T = (E0(T2) − E0(T1))/(T2 − T1) [V/K].
    pub e0_v_per_k: f64,
    /// α = ln(K(T2)/K(T1)) / (1/T2 − 1/T1) [K].
    pub k_activation_k: f64,
    /// β = ln(R(T2)/R(T1)) / (1/T2 − 1/T1) [K].
    pub r_activation_k: f64,
    /// ΔQ/ΔT = (Q(T2) − Q(T1))/(T2 − T1) [Ah/K].
    pub capacity_ah_per_k: f64,
}

impl Arrhenius {
    /// The coefficients of effects `e` on the cell `nominal` (Table 2's values, at T1), `None`
    /// when they are off.
    pub fn of(nominal: &CellConstants, e: &TemperatureEffectsParams) -> Option<Self> {
        if e.model == EffectsModel::None {
            return None;
        }
        let (t1_c, t2_c) = (e.nominal_ambient_c, e.second_ambient_c);
        let inverse_nominal_k = 1.0 / (t1_c + ZERO_CELSIUS_K);
        let inverse_span = 1.0 / (t2_c + ZERO_CELSIUS_K) - inverse_nominal_k;
        let activation = |at_t1: f64, at_t2: f64| (at_t2 / at_t1).ln() / inverse_span;
        Some(Self {
            inverse_nominal_k,
            nominal_c: t1_c,
            e0_v_per_k: (e.cell_e0_v - nominal.e0_v) / (t2_c - t1_c),
            k_activation_k: activation(nominal.k_v_per_ah, e.cell_k_v_per_ah),
            r_activation_k: activation(nominal.r0_ohm, e.cell_r0_ohm),
            capacity_ah_per_k: (e.cell_capacity_ah - nominal.capacity_ah) / (t2_c - t1_c),
        })
    }

    /// `exp(a·(1/T − 1/T1))`: an Arrhenius factor at the cell temperature `t_c`.
    #[inline]
    fn factor(&self, activation_k: f64, t_c: f64) -> f64 {
        (activation_k * (1.0 / (t_c + ZERO_CELSIUS_K) - self.inverse_nominal_k)).exp()
    }
}

/// The four constants of eq. 15 that depend on temperature, as one step uses them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellConstants {
    pub e0_v: f64,
    pub k_v_per_ah: f64,
    pub r0_ohm: f64,
    pub capacity_ah: f64,
    /// ∂E/∂T [V/K], 0 without temperature effects: the reversible heat's coefficient.
    pub e0_v_per_k: f64,
}

impl CellConstants {
    /// The nominal cell `self` (Table 2's values, at T1) at `cell_c` in an ambient of
    /// `ambient_c` [°C]; `self` when `effects` is `None`.
    #[inline]
    pub fn at(self, effects: Option<&Arrhenius>, cell_c: f64, ambient_c: f64) -> Self {
        let nominal = self;
        match effects {
            None => nominal,
            Some(a) => Self {
                e0_v: nominal.e0_v + a.e0_v_per_k * (cell_c - a.nominal_c),
                k_v_per_ah: nominal.k_v_per_ah * a.factor(a.k_activation_k, cell_c),
                r0_ohm: nominal.r0_ohm * a.factor(a.r_activation_k, cell_c),
                capacity_ah: nominal.capacity_ah + a.capacity_ah_per_k * (ambient_c - a.nominal_c),
                e0_v_per_k: a.e0_v_per_k,
            },
        }
    }

    /// Reversible (entropic) heat of one cell at `cell_c` carrying `cell_current_a` (positive
    /// discharging), Bernardi's `−i·T·∂E/∂T` [W]: a cell whose E0 rises with temperature
    /// absorbs heat discharging and gives it off charging.
    #[inline]
    pub fn reversible_heat_w(&self, cell_current_a: f64, cell_c: f64) -> f64 {
        -self.e0_v_per_k * cell_current_a * (cell_c + ZERO_CELSIUS_K)
    }
}

/// What one step of the lumped model did with the pack's heat [J].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HeatStep {
    /// Generated in the cells.
    pub generated_j: f64,
    /// Put in by the pack's conditioning (negative cooling).
    pub conditioning_j: f64,
    /// Into the cells' heat capacity (`N·C_th·ΔT`).
    pub stored_j: f64,
    /// To the ambient: the rest.
    pub to_ambient_j: f64,
}

/// Advance the cell temperature `cell_c` by one step of `dt_s` with the cells' heat
/// `pack_heat_w` and the conditioning's `conditioning_w` held over it. Lumped:
/// `C·dT/dt = q − (T − T_a)/R_th`, whose exact solution for a held `q` is
/// `T ← T + g·(T_a + q·R_th − T)`, `g = gain = 1 − exp(−dt/τ)`; the heat to the ambient is
/// then `q·dt − C·ΔT`, the exact integral of `(T − T_a)/R_th` over the step.
#[allow(clippy::too_many_arguments)] // each is one physical input of the step
#[inline]
pub fn step(
    thermal: &ThermalParams,
    cells: u32,
    ambient_c: f64,
    cell_c: &mut f64,
    pack_heat_w: f64,
    conditioning_w: f64,
    dt_s: f64,
    gain: f64,
) -> HeatStep {
    let generated_j = pack_heat_w * dt_s;
    let conditioning_j = conditioning_w * dt_s;
    let stored_j = match thermal.model {
        ThermalModel::None => 0.0,
        ThermalModel::Lumped => {
            let n = f64::from(cells);
            let heat_w = pack_heat_w + conditioning_w;
            let settled_c = ambient_c + heat_w / n * thermal.cell_thermal_resistance_k_per_w;
            let rise_c = gain * (settled_c - *cell_c);
            *cell_c += rise_c;
            n * thermal.cell_heat_capacity_j_per_k() * rise_c
        }
    };
    HeatStep {
        generated_j,
        conditioning_j,
        stored_j,
        to_ambient_j: generated_j + conditioning_j - stored_j,
    }
}

/// Whether the pack's power limit follows its temperature (`battery.derating.model`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeratingModel {
    #[default]
    None,
    /// Full power inside a window, linear to none at its two outer temperatures.
    Window,
}

/// `battery.derating.*`: the discharge limit `V_oc²/4R0` times a factor of the cell temperature,
/// 1 from `cold_full_c` to `hot_full_c`, falling linearly to 0 at `cold_zero_c` and `hot_zero_c`.
///
/// The defaults are ASSUMED, not measured: a window of 10 to 45 °C, no power at −30 and 60 °C.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeratingParams {
    pub model: DeratingModel,
    pub cold_zero_c: f64,
    pub cold_full_c: f64,
    pub hot_full_c: f64,
    pub hot_zero_c: f64,
}

impl Default for DeratingParams {
    fn default() -> Self {
        Self {
            model: DeratingModel::None,
            cold_zero_c: -30.0,
            cold_full_c: 10.0,
            hot_full_c: 45.0,
            hot_zero_c: 60.0,
        }
    }
}

impl DeratingParams {
    /// The share of the pack's power limit left at `cell_c`, in [0, 1].
    #[inline]
    pub fn factor(&self, cell_c: f64) -> f64 {
        let cold = (cell_c - self.cold_zero_c) / (self.cold_full_c - self.cold_zero_c);
        let hot = (self.hot_zero_c - cell_c) / (self.hot_zero_c - self.hot_full_c);
        cold.min(hot).clamp(0.0, 1.0)
    }
}
