//! The energy ledger: where every joule drawn from the battery terminals went.
//!
//! `battery = aux + hvac_cabin + hvac_battery + motor_inverter_loss + drivetrain_loss + aero +
//! rolling + grade + friction_brake + kinetic` must hold to rounding (the HVAC terms are 0
//! without a cabin or the pack's conditioning). Regen is inside it (wheel energy that came
//! back minus its losses) and is also kept on its own, as are the battery's internal ohmic
//! losses (energy the cells lost before the terminals).

/// Energies accumulated since the start [J].
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnergyLedger {
    /// `∫ P_batt dt` at the pack terminals, positive out of the battery.
    pub battery_j: f64,
    pub auxiliary_j: f64,
    pub motor_inverter_loss_j: f64,
    pub drivetrain_loss_j: f64,
    pub aero_j: f64,
    pub rolling_j: f64,
    /// Work against grade, negative downhill.
    pub grade_j: f64,
    pub friction_brake_j: f64,
    /// Change of kinetic energy of the vehicle including rotating masses (`½·M·δ·v²`).
    pub kinetic_j: f64,
    /// Electrical energy regen put back into the battery (positive).
    pub regen_recovered_j: f64,
    /// Mechanical energy the motor absorbed at the wheels while regenerating.
    pub regen_wheel_j: f64,
    /// Traction energy drawn by the motor/inverter while motoring.
    pub traction_electrical_j: f64,
    /// Ohmic loss inside the cells (not part of the terminal balance).
    pub battery_ohmic_j: f64,
    /// Heat generated in the cells: the ohmic loss and the reversible heat (docs/model.md,
    /// "Battery temperature"); `= battery_heat_stored_j + battery_heat_to_ambient_j`.
    #[serde(default)]
    pub battery_heat_j: f64,
    /// Heat held in the cells' heat capacity, `N·C_th·(T − T_start)`.
    #[serde(default)]
    pub battery_heat_stored_j: f64,
    /// Heat the cells gave to the ambient.
    #[serde(default)]
    pub battery_heat_to_ambient_j: f64,
    /// Heat the pack's conditioning put into the cells (negative cooling; docs/model.md,
    /// "Cabin and climate control").
    #[serde(default)]
    pub battery_heat_conditioning_j: f64,
    /// Electrical energy of the cabin's HVAC, from the pack.
    #[serde(default)]
    pub hvac_cabin_j: f64,
    /// Electrical energy of the pack's conditioning, from the pack.
    #[serde(default)]
    pub hvac_battery_j: f64,
    /// The cabin's heat: from the HVAC (negative cooling), from the sun, held in its heat
    /// capacity, to the ambient; `hvac + sun = stored + to ambient`.
    #[serde(default)]
    pub cabin_heat_hvac_j: f64,
    #[serde(default)]
    pub cabin_heat_sun_j: f64,
    #[serde(default)]
    pub cabin_heat_stored_j: f64,
    #[serde(default)]
    pub cabin_heat_to_ambient_j: f64,
}

/// What the climate controls did over one step, when they are on.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ClimateFlows {
    pub hvac_cabin_j: f64,
    pub hvac_battery_j: f64,
    pub cabin: super::climate::CabinHeat,
}

/// What one step moved, as the ledger books it: every energy is force × the step's
/// displacement or power × dt (docs/model.md, "Energy ledger").
#[derive(Debug, Clone, Copy)]
pub struct StepFlows {
    pub dt_s: f64,
    /// `1/dt`, as the step computed it.
    pub per_dt: f64,
    pub distance_m: f64,
    pub start_speed_mps: f64,
    pub end_speed_mps: f64,
    pub effective_mass_kg: f64,
    pub pack_power_w: f64,
    pub aux_w: f64,
    pub traction_electrical_w: f64,
    pub traction_shaft_w: f64,
    pub tractive_n: f64,
    /// A brake pedal was pressed: the regen and friction terms below are booked.
    pub braking: bool,
    pub regen_shaft_w: f64,
    pub regen_electrical_w: f64,
    pub regen_force_n: f64,
    pub friction_force_n: f64,
    pub aero_n: f64,
    pub rolling_n: f64,
    pub grade_n: f64,
    pub battery_ohmic_w: f64,
    pub battery_heat: super::thermal::HeatStep,
    /// `None` without a cabin or the pack's conditioning: nothing to book.
    pub climate: Option<ClimateFlows>,
}

impl EnergyLedger {
    /// Book one step.
    #[inline(always)]
    pub fn record(&mut self, f: &StepFlows) {
        let dt_s = f.dt_s;
        let distance_m = f.distance_m;
        self.battery_j += f.pack_power_w * dt_s;
        self.auxiliary_j += f.aux_w * dt_s;
        self.traction_electrical_j += f.traction_electrical_w * dt_s;
        let traction_inverter_loss_j = (f.traction_electrical_w - f.traction_shaft_w) * dt_s;
        let traction_drivetrain_loss_j =
            (f.traction_shaft_w - f.tractive_n * distance_m * f.per_dt) * dt_s;
        if f.braking {
            self.motor_inverter_loss_j +=
                traction_inverter_loss_j + (f.regen_shaft_w + f.regen_electrical_w) * dt_s;
            self.drivetrain_loss_j += traction_drivetrain_loss_j
                + (f.regen_force_n * distance_m - f.regen_shaft_w * dt_s);
            self.friction_brake_j += f.friction_force_n * distance_m;
            self.regen_wheel_j += f.regen_force_n * distance_m;
            self.regen_recovered_j += -f.regen_electrical_w * dt_s;
        } else {
            // No brake pedal: every braking term above is an exact ±0, and a sum that starts at
            // +0 is never −0, so leaving them out changes no bit of the ledger.
            self.motor_inverter_loss_j += traction_inverter_loss_j;
            self.drivetrain_loss_j += traction_drivetrain_loss_j;
        }
        self.aero_j += f.aero_n * distance_m;
        self.rolling_j += f.rolling_n * distance_m;
        self.grade_j += f.grade_n * distance_m;
        self.kinetic_j += 0.5
            * f.effective_mass_kg
            * (f.end_speed_mps * f.end_speed_mps - f.start_speed_mps * f.start_speed_mps);
        self.battery_ohmic_j += f.battery_ohmic_w * dt_s;
        self.battery_heat_j += f.battery_heat.generated_j;
        self.battery_heat_stored_j += f.battery_heat.stored_j;
        self.battery_heat_to_ambient_j += f.battery_heat.to_ambient_j;
        if let Some(c) = &f.climate {
            self.battery_heat_conditioning_j += f.battery_heat.conditioning_j;
            self.hvac_cabin_j += c.hvac_cabin_j;
            self.hvac_battery_j += c.hvac_battery_j;
            self.cabin_heat_hvac_j += c.cabin.from_hvac_j;
            self.cabin_heat_sun_j += c.cabin.from_sun_j;
            self.cabin_heat_stored_j += c.cabin.stored_j;
            self.cabin_heat_to_ambient_j += c.cabin.to_ambient_j;
        }
    }

    /// Sum of the places energy went.
    pub fn accounted_j(&self) -> f64 {
        self.auxiliary_j
            + self.hvac_j()
            + self.motor_inverter_loss_j
            + self.drivetrain_loss_j
            + self.aero_j
            + self.rolling_j
            + self.grade_j
            + self.friction_brake_j
            + self.kinetic_j
    }

    /// `|battery − accounted| / max(|battery|, 1 J)`: the integration's closure error.
    pub fn closure_error(&self) -> f64 {
        (self.battery_j - self.accounted_j()).abs() / self.battery_j.abs().max(1.0)
    }

    /// Electrical energy of the cabin's HVAC and the pack's conditioning.
    pub fn hvac_j(&self) -> f64 {
        self.hvac_cabin_j + self.hvac_battery_j
    }

    /// `|hvac + sun − stored − to ambient| / max(|hvac| + sun, 1 J)`: the cabin's heat balance.
    pub fn cabin_heat_closure_error(&self) -> f64 {
        let input_j = self.cabin_heat_hvac_j + self.cabin_heat_sun_j;
        (input_j - self.cabin_heat_stored_j - self.cabin_heat_to_ambient_j).abs()
            / (self.cabin_heat_hvac_j.abs() + self.cabin_heat_sun_j.abs()).max(1.0)
    }

    pub fn battery_wh(&self) -> f64 {
        self.battery_j / 3600.0
    }

    /// `|heat + conditioning − stored − to ambient| / max(|heat| + |conditioning|, 1 J)`: the
    /// thermal balance's closure error.
    pub fn heat_closure_error(&self) -> f64 {
        let input_j = self.battery_heat_j + self.battery_heat_conditioning_j;
        (input_j - self.battery_heat_stored_j - self.battery_heat_to_ambient_j).abs()
            / (self.battery_heat_j.abs() + self.battery_heat_conditioning_j.abs()).max(1.0)
    }
}
