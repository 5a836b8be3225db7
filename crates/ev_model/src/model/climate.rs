//! Cabin and climate control (docs/model.md, "Cabin and climate control"): an optional lumped
//! cabin (one heat capacity behind one conductance to the ambient, a solar load) with an HVAC
//! that holds a set point, and optional active heating and cooling of the pack. Both draw their
//! electrical power from the pack beside the auxiliaries. Off by default (the safari vehicle is
//! open): then the step takes one branch on [`Prepared`](super::Prepared) and no bit changes.

use serde::{Deserialize, Serialize};

/// Whether the vehicle has a closed cabin (`cabin.model`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CabinModel {
    /// Open (the safari vehicle): no cabin temperature, no HVAC.
    #[default]
    None,
    /// One lumped heat capacity behind a conductance to the ambient.
    Lumped,
}

/// Whether a climate control acts (`cabin.hvac.model`, `battery.thermal.conditioning.model`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlModel {
    #[default]
    None,
    /// Heats below and cools above the window `set_point_c ± deadband_k`.
    Active,
}

/// How a climate control heats (`heating`); it always cools by vapour compression.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeatSource {
    /// Every electrical watt becomes a watt of heat (COP 1).
    #[default]
    Resistive,
    /// `heating_cop` watts of heat per electrical watt.
    HeatPump,
}

/// Where a climate control's defaults differ: the cabin's and the pack's (a key a file leaves
/// out takes its own group's).
pub trait ControlDefaults: std::fmt::Debug + Clone + PartialEq {
    const DEADBAND_K: f64;
    const PROPORTIONAL_GAIN_W_PER_K: f64;
    const INTEGRAL_GAIN_W_PER_K_S: f64;
}

/// The cabin HVAC's defaults: FASTSim 3.1's 2020 Bolt's cabin controller.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CabinDefaults;

impl ControlDefaults for CabinDefaults {
    const DEADBAND_K: f64 = 0.5;
    const PROPORTIONAL_GAIN_W_PER_K: f64 = 880.0;
    const INTEGRAL_GAIN_W_PER_K_S: f64 = 34.0;
}

/// The pack conditioning's defaults: FASTSim 3.1's 2020 Bolt's pack controller, idle from 7 to
/// 37 °C, gentle.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PackDefaults;

impl ControlDefaults for PackDefaults {
    const DEADBAND_K: f64 = 15.0;
    const PROPORTIONAL_GAIN_W_PER_K: f64 = 7.8;
    const INTEGRAL_GAIN_W_PER_K_S: f64 = 1.0;
}

/// The cabin's HVAC (`cabin.hvac.*`).
pub type CabinHvac = ClimateControl<CabinDefaults>;
/// The pack's conditioning (`battery.thermal.conditioning.*`).
pub type PackConditioning = ClimateControl<PackDefaults>;

/// A climate control: a proportional-integral controller on the temperature's distance from
/// a set point, idle inside a deadband, bounded in heat and in electrical power.
///
/// The defaults are FASTSim 3.1's 2020 Bolt's (docs/model.md, "Cabin and climate control")
/// with constant COPs ASSUMED: 3 both ways, resistive heating.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    default,
    bound(deserialize = "D: ControlDefaults", serialize = "")
)]
pub struct ClimateControl<D: ControlDefaults> {
    pub model: ControlModel,
    /// The temperature it holds [°C].
    pub set_point_c: f64,
    /// Half-width of the window around the set point where it is idle [K].
    pub deadband_k: f64,
    /// Heat per kelvin from the set point [W/K].
    pub proportional_gain_w_per_k: f64,
    /// Growth of the integral term per kelvin and second [W/(K·s)].
    pub integral_gain_w_per_k_s: f64,
    /// Most heat the integral term holds [W].
    pub integral_max_w: f64,
    /// Most heat it moves, heating or cooling [W].
    pub max_thermal_power_w: f64,
    /// Most electrical power it draws [W].
    pub max_electrical_power_w: f64,
    pub heating: HeatSource,
    /// Heat per electrical watt with `heating: heat_pump`.
    pub heating_cop: f64,
    /// Heat removed per electrical watt when cooling.
    pub cooling_cop: f64,
    #[serde(skip)]
    defaults: std::marker::PhantomData<D>,
}

impl<D: ControlDefaults> Default for ClimateControl<D> {
    fn default() -> Self {
        Self {
            model: ControlModel::None,
            set_point_c: 22.0,
            deadband_k: D::DEADBAND_K,
            proportional_gain_w_per_k: D::PROPORTIONAL_GAIN_W_PER_K,
            integral_gain_w_per_k_s: D::INTEGRAL_GAIN_W_PER_K_S,
            integral_max_w: 15_000.0,
            max_thermal_power_w: 15_000.0,
            max_electrical_power_w: 5_000.0,
            heating: HeatSource::Resistive,
            heating_cop: 3.0,
            cooling_cop: 3.0,
            defaults: std::marker::PhantomData,
        }
    }
}

/// What a climate control asks for over one step [W].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Demand {
    /// Heat into what it conditions: positive heating, negative cooling.
    pub thermal_w: f64,
    /// Electrical power from the pack (≥ 0).
    pub electrical_w: f64,
}

impl<D: ControlDefaults> ClimateControl<D> {
    /// The demand at `temperature_c`, advancing the integral term `integral_w` (signed like the
    /// heat) over `dt_s`. The integral restarts inside the deadband and when heating turns to
    /// cooling or back, so it never holds the other mode's heat.
    pub fn demand(&self, temperature_c: f64, integral_w: &mut f64, dt_s: f64) -> Demand {
        if self.model == ControlModel::None {
            return Demand::default();
        }
        let error_k = temperature_c - self.set_point_c;
        if error_k.abs() <= self.deadband_k {
            *integral_w = 0.0;
            return Demand::default();
        }
        let heating = error_k < 0.0;
        if heating != (*integral_w >= 0.0) {
            *integral_w = 0.0;
        }
        let cap = self.integral_max_w;
        *integral_w =
            (*integral_w - self.integral_gain_w_per_k_s * error_k * dt_s).clamp(-cap, cap);
        let wanted_w = -self.proportional_gain_w_per_k * error_k + *integral_w;
        let max = self.max_thermal_power_w;
        // A heat that the proportional and integral terms give the wrong sign is no heat.
        let thermal_w = if heating {
            wanted_w.clamp(0.0, max)
        } else {
            wanted_w.clamp(-max, 0.0)
        };
        let cop = match (heating, self.heating) {
            (true, HeatSource::Resistive) => 1.0,
            (true, HeatSource::HeatPump) => self.heating_cop,
            (false, _) => self.cooling_cop,
        };
        let electrical_w = thermal_w.abs() / cop;
        if electrical_w > self.max_electrical_power_w {
            Demand {
                thermal_w: thermal_w.signum() * self.max_electrical_power_w * cop,
                electrical_w: self.max_electrical_power_w,
            }
        } else {
            Demand {
                thermal_w,
                electrical_w,
            }
        }
    }
}

/// `cabin.*` parameters.
///
/// The defaults are those FASTSim 3.1's 2020 Bolt gives (docs/model.md, "Cabin and climate
/// control"): 74 kJ/K, its shell and still-air film in series over its 10 m² (142 W/K), no sun.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CabinParams {
    pub model: CabinModel,
    /// The cabin's air and interior [J/K].
    pub heat_capacity_j_per_k: f64,
    /// Cabin to ambient, through the shell [W/K].
    pub conductance_w_per_k: f64,
    /// Sun absorbed by the cabin, held over the run [W].
    pub solar_load_w: f64,
    /// The cabin at the start [°C]; absent: the ambient (a cold start).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temperature_initial_c: Option<f64>,
    pub hvac: CabinHvac,
}

impl Default for CabinParams {
    fn default() -> Self {
        Self {
            model: CabinModel::None,
            heat_capacity_j_per_k: 74_400.0,
            conductance_w_per_k: 142.0,
            solar_load_w: 0.0,
            temperature_initial_c: None,
            hvac: CabinHvac::default(),
        }
    }
}

impl CabinParams {
    /// `C/UA` [s]: the cabin's time constant.
    pub fn time_constant_s(&self) -> f64 {
        self.heat_capacity_j_per_k / self.conductance_w_per_k
    }
}

/// The controllers' integral terms, carried from step to step [W].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ClimateState {
    pub cabin_integral_w: f64,
    pub battery_integral_w: f64,
}

/// Both controls' demands over one step, within what the pack has left for them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Demands {
    pub cabin: Demand,
    pub battery: Demand,
}

impl Demands {
    /// Electrical power of both [W].
    #[inline]
    pub fn electrical_w(&self) -> f64 {
        self.cabin.electrical_w + self.battery.electrical_w
    }

    /// Both scaled down alike when together they ask for more than `available_w`.
    pub fn within(mut self, available_w: f64) -> Self {
        let asked_w = self.electrical_w();
        if asked_w > available_w {
            let scale = (available_w / asked_w).max(0.0);
            for d in [&mut self.cabin, &mut self.battery] {
                d.thermal_w *= scale;
                d.electrical_w *= scale;
            }
        }
        self
    }
}

/// What one step of the cabin did with heat [J].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CabinHeat {
    pub from_hvac_j: f64,
    pub from_sun_j: f64,
    /// Into the cabin's heat capacity (`C·ΔT`).
    pub stored_j: f64,
    /// To the ambient: the rest.
    pub to_ambient_j: f64,
}

/// Advance the cabin temperature `cabin_c` by `dt_s` with `hvac_w` and the sun held over the
/// step. Lumped: `C·dT/dt = q − UA·(T − T_a)`, exact for held inputs as
/// `T ← T + g·(T_a + q/UA − T)`, `g = 1 − exp(−dt·UA/C)`.
#[inline]
pub fn cabin_step(
    cabin: &CabinParams,
    ambient_c: f64,
    cabin_c: &mut f64,
    hvac_w: f64,
    dt_s: f64,
    gain: f64,
) -> CabinHeat {
    let heat_w = hvac_w + cabin.solar_load_w;
    let settled_c = ambient_c + heat_w / cabin.conductance_w_per_k;
    let rise_c = gain * (settled_c - *cabin_c);
    *cabin_c += rise_c;
    let stored_j = cabin.heat_capacity_j_per_k * rise_c;
    CabinHeat {
        from_hvac_j: hvac_w * dt_s,
        from_sun_j: cabin.solar_load_w * dt_s,
        stored_j,
        to_ambient_j: heat_w * dt_s - stored_j,
    }
}
