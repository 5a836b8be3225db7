//! The driver (paper §2.4): PD on the speed error with a filtered derivative, plus a
//! feed-forward of the reference acceleration, turned into one pedal at a time.
//!
//! The controller's output is a wheel-force demand `M·δ·(k_ff·a_ref + k_p·e + k_d·ė)`; it is
//! scaled by the full-accelerator force (≈ 1960 N for the safari vehicle) when positive and by
//! the full-brake force (≈ 11 700 N) when negative — one scale cannot fit both pedals.
//! The reference acceleration is the backward difference of the references the driver has
//! received, so a driver in another process, fed the same reference stream, computes the same
//! commands as the offline runner.

use serde::{Deserialize, Serialize};

/// `driver.*` parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriverParams {
    /// Proportional gain [1/s]: demanded acceleration per m/s of speed error.
    pub kp: f64,
    /// Derivative gain [-]: demanded acceleration per m/s² of error rate.
    pub kd: f64,
    /// Feed-forward gain [-] on the reference acceleration.
    pub feedforward_gain: f64,
    /// Time constant of the derivative's first-order filter [s].
    pub derivative_filter_tau_s: f64,
}

/// Pedal positions, each in [0, 1].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Pedals {
    pub accelerator: f64,
    pub brake: f64,
}

/// The driver's memory between steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DriverState {
    pub(crate) previous_reference_mps: Option<f64>,
    pub(crate) previous_error_mps: f64,
    pub(crate) filtered_error_rate_mps2: f64,
}

/// The forces a full pedal produces, which scale the controller's force demand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PedalScales {
    pub full_accelerator_force_n: f64,
    pub full_brake_force_n: f64,
    pub effective_mass_kg: f64,
}

/// `a.is_finite() && b.is_finite()` in four float instructions: `x − x` is +0 for every finite
/// `x` and NaN for ±inf and NaN (the integer tests of `is_finite` take twice as many).
#[inline(always)]
#[allow(clippy::eq_op)] // x − x is the test here, not a way of writing 0
fn both_finite(a: f64, b: f64) -> bool {
    (a - a) + (b - b) == 0.0
}

/// One driver decision for the step that starts now. `filter_gain = 1 − exp(−dt/τ_d)`.
#[inline]
pub fn command(
    params: &DriverParams,
    scales: &PedalScales,
    state: &mut DriverState,
    reference_mps: f64,
    speed_mps: f64,
    dt_s: f64,
    filter_gain: f64,
) -> Pedals {
    if !both_finite(reference_mps, speed_mps) {
        // A bad reference must not poison the controller's memory.
        return Pedals::default();
    }
    let error_mps = reference_mps - speed_mps;
    // Multiplications by reciprocals of per-run constants: a divide on the speed's dependency
    // chain costs more than the rest of the controller.
    let per_dt = 1.0 / dt_s;
    let (reference_accel_mps2, raw_error_rate_mps2) = match state.previous_reference_mps {
        Some(previous) => (
            (reference_mps - previous) * per_dt,
            (error_mps - state.previous_error_mps) * per_dt,
        ),
        // First step: no history, no derivative kick.
        None => (0.0, 0.0),
    };
    state.filtered_error_rate_mps2 +=
        filter_gain * (raw_error_rate_mps2 - state.filtered_error_rate_mps2);
    state.previous_reference_mps = Some(reference_mps);
    state.previous_error_mps = error_mps;

    let demanded_accel_mps2 = params.feedforward_gain * reference_accel_mps2
        + params.kp * error_mps
        + params.kd * state.filtered_error_rate_mps2;
    let force_n = scales.effective_mass_kg * demanded_accel_mps2;
    if force_n > 0.0 {
        Pedals {
            accelerator: (force_n * (1.0 / scales.full_accelerator_force_n)).min(1.0),
            brake: 0.0,
        }
    } else if force_n < 0.0 {
        Pedals {
            accelerator: 0.0,
            brake: (-force_n * (1.0 / scales.full_brake_force_n)).min(1.0),
        }
    } else {
        Pedals::default()
    }
}

#[cfg(test)]
mod tests {
    use super::both_finite;

    #[test]
    fn both_finite_is_is_finite_of_both() {
        let values = [0.0, -0.0, 1.5, -3e300, f64::MAX, f64::MIN_POSITIVE, 5e-324];
        let bad = [f64::INFINITY, f64::NEG_INFINITY, f64::NAN];
        for &a in values.iter().chain(&bad) {
            for &b in values.iter().chain(&bad) {
                assert_eq!(both_finite(a, b), a.is_finite() && b.is_finite(), "{a} {b}");
            }
        }
    }
}
