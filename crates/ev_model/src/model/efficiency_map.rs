//! Motor + inverter as a 2-D table over (shaft speed, shaft torque): an efficiency map or a loss
//! map in watts, bilinearly interpolated; or as a 1-D efficiency over shaft power, the form
//! FASTSim's vehicle files give (docs/model.md, "Motor"). The paper assumes constants for want of
//! a map; constants stay the default (`kind: none`).
//!
//! The table describes the whole drive between the battery terminals and the shaft, so with a map
//! `motor.efficiency` and `motor.inverter_efficiency` are not used. Tables are flat, row-major
//! `[speed][torque]` arrays (a ROS parameter cannot be a nested array): cell `[i][j]` is at
//! `i·torque_nm.len() + j`. Torque is the shaft torque's magnitude; a `*_generating` table left
//! empty means the motoring table serves both directions.

use serde::{Deserialize, Serialize};

/// What the map's cells are.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MapKind {
    /// No map: the constant `motor.efficiency × motor.inverter_efficiency`.
    #[default]
    None,
    /// Cells are the drive efficiency `η ∈ (0, 1]`.
    Efficiency,
    /// Cells are the drive's loss [W] (≥ 0).
    Loss,
    /// `eta` over the shaft power's magnitude (`power_w`), one value per point.
    Power,
}

/// How a `kind: power` map is read between its points.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MapInterpolation {
    /// Straight lines between the points.
    #[default]
    Linear,
    /// The value of the highest point at or below the power (FASTSim's `LeftNearest`).
    Step,
}

/// `motor.efficiency_map.*` parameters.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EfficiencyMap {
    pub kind: MapKind,
    /// Speed axis [rpm], strictly increasing from 0 to at least the envelope's top speed.
    pub speed_rpm: Vec<f64>,
    /// Torque axis [N·m], strictly increasing from 0 to at least the torque the motor can give.
    pub torque_nm: Vec<f64>,
    /// `kind: efficiency`: η while motoring (and generating, if `eta_generating` is empty).
    pub eta: Vec<f64>,
    pub eta_generating: Vec<f64>,
    /// `kind: loss`: drive loss while motoring (and generating, if `loss_generating_w` is empty).
    pub loss_w: Vec<f64>,
    pub loss_generating_w: Vec<f64>,
    /// `kind: power`: shaft power axis [W], strictly increasing from 0; above its last point
    /// the last value holds.
    pub power_w: Vec<f64>,
    /// `kind: power`: how `eta` is read between the points of `power_w`.
    pub interpolation: MapInterpolation,
}

/// Index `i` of the axis segment `[axis[i], axis[i+1]]` holding `x`, and the weight of
/// `axis[i+1]`; outside the axis the end value holds.
#[inline]
fn segment(axis: &[f64], x: f64) -> (usize, f64) {
    let i = axis.partition_point(|&a| a <= x).clamp(1, axis.len() - 1) - 1;
    let w = ((x - axis[i]) / (axis[i + 1] - axis[i])).clamp(0.0, 1.0);
    (i, w)
}

impl MapKind {
    /// The kind as a parameter file spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Efficiency => "efficiency",
            Self::Loss => "loss",
            Self::Power => "power",
        }
    }
}

impl EfficiencyMap {
    pub fn is_on(&self) -> bool {
        self.kind != MapKind::None
    }

    /// Bilinear interpolation in a row-major `[speed][torque]` table. A table of equal cells gives
    /// that value exactly (every difference is 0), so a constant map equals the constant model.
    #[inline]
    pub fn interpolate(&self, table: &[f64], speed_rpm: f64, torque_nm: f64) -> f64 {
        let n_torque = self.torque_nm.len();
        let (i, ws) = segment(&self.speed_rpm, speed_rpm);
        let (j, wt) = segment(&self.torque_nm, torque_nm);
        let cell = |a: usize, b: usize| table[a * n_torque + b];
        let low = cell(i, j) + ws * (cell(i + 1, j) - cell(i, j));
        let high = cell(i, j + 1) + ws * (cell(i + 1, j + 1) - cell(i, j + 1));
        low + wt * (high - low)
    }

    /// A `kind: power` table at a shaft power's magnitude.
    #[inline]
    pub fn interpolate_power(&self, table: &[f64], power_w: f64) -> f64 {
        let (i, w) = segment(&self.power_w, power_w);
        match self.interpolation {
            MapInterpolation::Linear => table[i] + w * (table[i + 1] - table[i]),
            MapInterpolation::Step if w >= 1.0 => table[i + 1],
            MapInterpolation::Step => table[i],
        }
    }

    /// The generating table: its own, or the motoring one when it has none.
    fn generating<'a>(own: &'a [f64], motoring: &'a [f64]) -> &'a [f64] {
        if own.is_empty() {
            motoring
        } else {
            own
        }
    }

    /// Electrical power at the drive's DC side [W] for a shaft power [W] (positive motoring) at a
    /// shaft speed and torque magnitude. `None` for `kind: none`. With no shaft power the inverter
    /// is idle and draws nothing (the spin loss of an unexcited motor is not modelled).
    #[inline(always)]
    pub fn electrical_power_w(
        &self,
        shaft_power_w: f64,
        speed_rpm: f64,
        torque_nm: f64,
    ) -> Option<f64> {
        // The default motor has no map: that test stays in the step loop, the lookup does not.
        if self.kind == MapKind::None {
            return None;
        }
        self.map_power_w(shaft_power_w, speed_rpm, torque_nm)
    }

    #[inline(never)]
    fn map_power_w(&self, shaft_power_w: f64, speed_rpm: f64, torque_nm: f64) -> Option<f64> {
        let torque_nm = torque_nm.abs();
        let motoring = shaft_power_w >= 0.0;
        Some(match self.kind {
            MapKind::None => return None,
            MapKind::Efficiency if motoring => {
                shaft_power_w * (1.0 / self.interpolate(&self.eta, speed_rpm, torque_nm))
            }
            MapKind::Efficiency => {
                let table = Self::generating(&self.eta_generating, &self.eta);
                shaft_power_w * self.interpolate(table, speed_rpm, torque_nm)
            }
            MapKind::Power if motoring => {
                shaft_power_w * (1.0 / self.interpolate_power(&self.eta, shaft_power_w))
            }
            MapKind::Power => {
                let table = Self::generating(&self.eta_generating, &self.eta);
                shaft_power_w * self.interpolate_power(table, -shaft_power_w)
            }
            MapKind::Loss if shaft_power_w == 0.0 => 0.0,
            MapKind::Loss if motoring => {
                shaft_power_w + self.interpolate(&self.loss_w, speed_rpm, torque_nm)
            }
            MapKind::Loss => {
                let table = Self::generating(&self.loss_generating_w, &self.loss_w);
                shaft_power_w + self.interpolate(table, speed_rpm, torque_nm)
            }
        })
    }
}
