//! Traction motor and inverter: the torque–speed envelope and the electrical power.

use serde::{Deserialize, Serialize};

use super::efficiency_map::EfficiencyMap;

/// `motor.*` parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorParams {
    /// `T_max`: torque of a full accelerator (eq. 14), and the regen torque ceiling.
    pub max_torque_nm: f64,
    /// `η_M`, constant (the paper assumes constants for want of a map).
    pub efficiency: f64,
    /// `η_I`, constant.
    pub inverter_efficiency: f64,
    /// Envelope table: speeds [rpm], strictly increasing; the torque is 0 above the last one.
    pub torque_curve_rpm: Vec<f64>,
    /// Envelope table: maximum shaft torque [N·m] at each speed.
    pub torque_curve_nm: Vec<f64>,
    /// Optional efficiency or loss map of motor + inverter (docs/model.md, "Motor"); off by default.
    #[serde(default)]
    pub efficiency_map: EfficiencyMap,
}

/// Where the last envelope look-up ended.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TableCursor {
    index: usize,
}

/// What [`MotorParams::traction_torque`] gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TractionTorque {
    /// Shaft torque the motor delivers [N·m].
    pub torque_nm: f64,
    /// `min(T_max, T_env)` at the speed: also the ceiling of the regen torque.
    pub available_nm: f64,
    pub bound_by: Option<EnvelopeRegion>,
}

/// Which part of the envelope bounds the torque at a speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EnvelopeRegion {
    /// The table gives `T_max` or more: the flat, torque-limited region.
    Torque,
    /// The table falls below `T_max`: the power-limited region.
    Power,
    /// Above the table's last speed: no torque at all.
    OverSpeed,
}

/// The most shaft power the points of an envelope table give [W].
pub fn envelope_peak_power_w(torque_curve_rpm: &[f64], torque_curve_nm: &[f64]) -> f64 {
    torque_curve_rpm
        .iter()
        .zip(torque_curve_nm)
        .map(|(rpm, nm)| rpm * std::f64::consts::PI / 30.0 * nm)
        .fold(0.0, f64::max)
}

impl MotorParams {
    /// Largest speed of the envelope [rpm].
    pub fn max_speed_rpm(&self) -> f64 {
        *self.torque_curve_rpm.last().unwrap_or(&0.0)
    }

    /// The most shaft power the envelope's points give [W] (FASTSim's `pwr_out_max_watts`).
    pub fn envelope_peak_power_w(&self) -> f64 {
        envelope_peak_power_w(&self.torque_curve_rpm, &self.torque_curve_nm)
    }

    /// `T_env(rpm)`: linear interpolation in the table, 0 above its last speed, the first value
    /// below its first speed.
    #[inline]
    pub fn envelope_torque_nm(&self, speed_rpm: f64) -> f64 {
        self.envelope_torque_from(speed_rpm, &mut TableCursor::default())
    }

    /// [`Self::envelope_torque_nm`] starting the search where the previous call ended: a vehicle's
    /// speed changes little between steps, so this is O(1) where a bisection would mispredict.
    #[inline(always)]
    pub fn envelope_torque_from(&self, speed_rpm: f64, cursor: &mut TableCursor) -> f64 {
        // Most steps stay in the segment of the previous one: interpolate there directly (the
        // same arithmetic as the search below), without its end checks and bounds checks.
        let lo = cursor.index;
        if let (Some(&[rpm_lo, rpm_hi]), Some(&[nm_lo, nm_hi])) = (
            self.torque_curve_rpm.get(lo..lo + 2),
            self.torque_curve_nm.get(lo..lo + 2),
        ) {
            if rpm_lo < speed_rpm && speed_rpm <= rpm_hi {
                let w = (speed_rpm - rpm_lo) / (rpm_hi - rpm_lo);
                return nm_lo + w * (nm_hi - nm_lo);
            }
        }
        self.envelope_torque_search(speed_rpm, cursor)
    }

    /// [`Self::envelope_torque_from`] where the speed left the cursor's segment.
    #[inline(never)]
    fn envelope_torque_search(&self, speed_rpm: f64, cursor: &mut TableCursor) -> f64 {
        let rpm = &self.torque_curve_rpm;
        let nm = &self.torque_curve_nm;
        let n = rpm.len();
        if speed_rpm > rpm[n - 1] {
            return 0.0;
        }
        if speed_rpm <= rpm[0] {
            return nm[0];
        }
        // Find lo with rpm[lo] < speed <= rpm[lo + 1]; both loops stop inside the table because of
        // the checks above.
        let mut lo = cursor.index.min(n - 2);
        while rpm[lo] >= speed_rpm {
            lo -= 1;
        }
        while rpm[lo + 1] < speed_rpm {
            lo += 1;
        }
        cursor.index = lo;
        let w = (speed_rpm - rpm[lo]) / (rpm[lo + 1] - rpm[lo]);
        nm[lo] + w * (nm[lo + 1] - nm[lo])
    }

    /// The torque available at a speed, `min(T_max, T_env)`, and which limit sets it.
    #[inline]
    pub fn available_torque_nm(&self, speed_rpm: f64) -> (f64, EnvelopeRegion) {
        self.available_torque_from(speed_rpm, &mut TableCursor::default())
    }

    /// [`Self::available_torque_nm`] with a search cursor.
    #[inline(always)]
    pub fn available_torque_from(
        &self,
        speed_rpm: f64,
        cursor: &mut TableCursor,
    ) -> (f64, EnvelopeRegion) {
        let env = self.envelope_torque_from(speed_rpm, cursor);
        // Above the table the envelope is 0; the table's speeds are finite, so a speed that
        // compares greater is exactly the over-speed case (checked only when the torque is 0).
        if env == 0.0 && speed_rpm > self.max_speed_rpm() {
            return (0.0, EnvelopeRegion::OverSpeed);
        }
        if env >= self.max_torque_nm {
            (self.max_torque_nm, EnvelopeRegion::Torque)
        } else {
            (env, EnvelopeRegion::Power)
        }
    }

    /// The motor's answer to the accelerator at a speed (eq. 14): the demand `a·T_max` bounded
    /// by the envelope, and which part of the envelope bound it (`None` below it).
    #[inline(always)]
    pub fn traction_torque(
        &self,
        accelerator: f64,
        speed_rpm: f64,
        cursor: &mut TableCursor,
    ) -> TractionTorque {
        let demand_nm = accelerator * self.max_torque_nm;
        let (available_nm, region) = self.available_torque_from(speed_rpm, cursor);
        TractionTorque {
            torque_nm: super::min_of_number(demand_nm, available_nm),
            available_nm,
            // At (or beyond) the envelope the motor, not the pedal, sets the torque.
            bound_by: (demand_nm > 0.0 && demand_nm >= available_nm).then_some(region),
        }
    }

    /// `η_M·η_I`: the drive's efficiency between battery terminals and shaft.
    #[inline]
    pub fn drive_efficiency(&self) -> f64 {
        self.efficiency * self.inverter_efficiency
    }

    /// Electrical power [W] for a shaft power [W]: positive motoring `P/(η_M·η_I)`,
    /// negative generating `P·η_M·η_I` (paper §2.3, both directions lose).
    #[inline]
    pub fn electrical_power_w(&self, shaft_power_w: f64) -> f64 {
        if shaft_power_w >= 0.0 {
            shaft_power_w * (1.0 / self.drive_efficiency())
        } else {
            shaft_power_w * self.drive_efficiency()
        }
    }

    /// [`Self::electrical_power_w`] at a shaft speed and torque: the map's value when
    /// `motor.efficiency_map` is on, the constants' otherwise.
    #[inline]
    pub fn electrical_power_at_w(&self, shaft_power_w: f64, speed_rpm: f64, torque_nm: f64) -> f64 {
        self.efficiency_map
            .electrical_power_w(shaft_power_w, speed_rpm, torque_nm)
            .unwrap_or_else(|| self.electrical_power_w(shaft_power_w))
    }

    /// The default envelope (docs/model.md, "Parameters"): `T_max` flat to the base speed of `peak_power_w`,
    /// constant power above, zero above `max_speed_rpm`. An assumption: the paper's
    /// manufacturer curve is not published.
    pub fn constant_power_table(
        max_torque_nm: f64,
        peak_power_w: f64,
        max_speed_rpm: f64,
        step_rpm: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let base_rpm = peak_power_w / max_torque_nm * 60.0 / (2.0 * std::f64::consts::PI);
        let mut rpm = vec![0.0, base_rpm];
        let mut r = (base_rpm / step_rpm).floor() * step_rpm + step_rpm;
        while r < max_speed_rpm {
            rpm.push(r);
            r += step_rpm;
        }
        rpm.push(max_speed_rpm);
        let nm = rpm
            .iter()
            .map(|&r| {
                if r <= base_rpm {
                    max_torque_nm
                } else {
                    peak_power_w / (r * 2.0 * std::f64::consts::PI / 60.0)
                }
            })
            .collect();
        (rpm, nm)
    }
}
