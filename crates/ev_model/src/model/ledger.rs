//! The energy ledger: where every joule drawn from the battery terminals went.
//!
//! `battery = aux + motor_inverter_loss + drivetrain_loss + aero + rolling + grade +
//! friction_brake + kinetic` must hold to rounding. Regen is inside it (wheel energy that came
//! back minus its losses) and is also kept on its own, as are the battery's internal ohmic
//! losses (energy the cells lost before the terminals).

/// Energies accumulated since the start [J].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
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
}

impl EnergyLedger {
    /// Sum of the places energy went.
    pub fn accounted_j(&self) -> f64 {
        self.auxiliary_j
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

    pub fn battery_wh(&self) -> f64 {
        self.battery_j / 3600.0
    }
}
