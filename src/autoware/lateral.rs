//! The kinematic lateral component beside the paper's longitudinal model: a bicycle with the
//! reference point on the rear axle (Autoware's `base_link`), steered through a first-order lag
//! and a rate limit, moved each step by the distance the longitudinal model drove. The arc is
//! integrated exactly for the step's curvature, so a constant steering angle traces the circle
//! of radius `wheelbase / tan(δ)` to rounding. On a grade the distance splits into a horizontal
//! part (the arc) and a climb (z), and the pose pitches with the road (README "Autoware").

use nalgebra::{Isometry3, Matrix3, Matrix6, Translation3, UnitQuaternion, Vector3};

use crate::model::low_pass_gain;

/// Steering and geometry of the bicycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteeringParams {
    pub wheelbase_m: f64,
    /// First-order lag of the tire angle behind its command [s]; 0: none.
    pub time_constant_s: f64,
    /// Fastest tire-angle change [rad/s].
    pub rate_limit_radps: f64,
    /// Largest tire angle either way [rad].
    pub max_angle_rad: f64,
}

/// Where the vehicle is: the planar pose in the map frame, its height and the road's pitch.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kinematics {
    pub x_m: f64,
    pub y_m: f64,
    pub z_m: f64,
    pub yaw_rad: f64,
    /// Road grade under the vehicle [rad], positive uphill.
    pub grade_rad: f64,
    /// Tire angle [rad], positive left.
    pub steering_rad: f64,
    /// Over the last step [rad/s].
    pub yaw_rate_radps: f64,
}

/// Yaw [rad] of a rotation given as a (possibly unnormalised) quaternion; `None` when it is not
/// a rotation (NaN, infinite or zero).
pub fn yaw_of(x: f64, y: f64, z: f64, w: f64) -> Option<f64> {
    let q = nalgebra::Quaternion::new(w, x, y, z);
    let norm = q.norm();
    if !norm.is_finite() || norm < 1e-9 {
        return None;
    }
    Some(UnitQuaternion::from_quaternion(q).euler_angles().2)
}

impl Kinematics {
    /// At `(x, y, z)` heading `yaw_rad`, wheels straight.
    pub fn at(x_m: f64, y_m: f64, z_m: f64, yaw_rad: f64) -> Self {
        Self {
            x_m,
            y_m,
            z_m,
            yaw_rad,
            ..Self::default()
        }
    }

    /// The steering after `dt_s` towards `command_rad`: clamped to the largest angle, lagged,
    /// then rate-limited.
    fn steer(&self, p: &SteeringParams, command_rad: f64, dt_s: f64) -> f64 {
        let target = command_rad.clamp(-p.max_angle_rad, p.max_angle_rad);
        let gain = if p.time_constant_s > 0.0 {
            low_pass_gain(dt_s, p.time_constant_s)
        } else {
            1.0
        };
        let max_change = p.rate_limit_radps * dt_s;
        let change = ((target - self.steering_rad) * gain).clamp(-max_change, max_change);
        self.steering_rad + change
    }

    /// Advance over a step of `dt_s` in which the longitudinal model drove `distance_m` (along
    /// the road) on `grade_rad`, with the steering commanded to `command_rad`.
    pub fn step(
        &mut self,
        p: &SteeringParams,
        command_rad: f64,
        distance_m: f64,
        grade_rad: f64,
        dt_s: f64,
    ) {
        let start_steering = self.steering_rad;
        self.steering_rad = self.steer(p, command_rad, dt_s);
        let mean_steering = 0.5 * (start_steering + self.steering_rad);
        let curvature_per_m = mean_steering.tan() / p.wheelbase_m;
        let horizontal_m = distance_m * grade_rad.cos();
        let turn_rad = curvature_per_m * horizontal_m;
        let (sin0, cos0) = self.yaw_rad.sin_cos();
        if turn_rad.abs() < 1e-12 {
            self.x_m += horizontal_m * cos0;
            self.y_m += horizontal_m * sin0;
        } else {
            let (sin1, cos1) = (self.yaw_rad + turn_rad).sin_cos();
            self.x_m += (sin1 - sin0) / curvature_per_m;
            self.y_m += (cos0 - cos1) / curvature_per_m;
        }
        self.yaw_rad = wrap_angle(self.yaw_rad + turn_rad);
        self.z_m += distance_m * grade_rad.sin();
        self.grade_rad = grade_rad;
        self.yaw_rate_radps = if dt_s > 0.0 { turn_rad / dt_s } else { 0.0 };
    }

    /// The rotation of `base_link` in the map frame: the heading, pitched nose-up on an uphill
    /// grade (a positive pitch about y turns the nose down, REP 103).
    pub fn orientation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(0.0, -self.grade_rad, self.yaw_rad)
    }

    /// map → base_link, the pose Odometry and TF both carry.
    pub fn pose(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.x_m, self.y_m, self.z_m),
            self.orientation(),
        )
    }
}

/// An angle in (−π, π].
fn wrap_angle(a: f64) -> f64 {
    let wrapped =
        (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if wrapped == -std::f64::consts::PI {
        std::f64::consts::PI
    } else {
        wrapped
    }
}

/// A diagonal 6×6 covariance (x, y, z, roll, pitch, yaw) from standard deviations.
pub fn diagonal_covariance(linear_stddev: [f64; 3], angular_stddev: [f64; 3]) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    for i in 0..3 {
        m[(i, i)] = linear_stddev[i] * linear_stddev[i];
        m[(i + 3, i + 3)] = angular_stddev[i] * angular_stddev[i];
    }
    m
}

/// A covariance given in the body frame expressed in the frame `rotation` maps the body into:
/// `J Σ Jᵀ`, `J` the rotation on both the linear and the angular block.
pub fn rotate_covariance(body: &Matrix6<f64>, rotation: &UnitQuaternion<f64>) -> Matrix6<f64> {
    let r: Matrix3<f64> = rotation.to_rotation_matrix().into_inner();
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
    j * body * j.transpose()
}

/// Row-major `float64[36]`, the layout of every ROS covariance field.
pub fn to_row_major(m: &Matrix6<f64>) -> [f64; 36] {
    let mut out = [0.0; 36];
    for r in 0..6 {
        for c in 0..6 {
            out[r * 6 + c] = m[(r, c)];
        }
    }
    out
}

/// The body-frame velocity of `base_link` (the rear axle moves along its own x).
pub fn body_velocity(speed_mps: f64) -> Vector3<f64> {
    Vector3::new(speed_mps, 0.0, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> SteeringParams {
        SteeringParams {
            wheelbase_m: 2.8,
            time_constant_s: 0.0,
            rate_limit_radps: 100.0,
            max_angle_rad: 0.7,
        }
    }

    #[test]
    fn a_constant_steering_angle_traces_the_bicycle_circle() {
        let p = params();
        let delta = 0.2_f64;
        let radius = p.wheelbase_m / delta.tan();
        let mut k = Kinematics {
            steering_rad: delta,
            ..Kinematics::default()
        };
        for _ in 0..5000 {
            k.step(&p, delta, 0.1, 0.0, 0.01);
            // The centre of the circle is one radius to the left of the start.
            let d = (k.x_m.powi(2) + (k.y_m - radius).powi(2)).sqrt();
            assert!((d - radius).abs() < 1e-9 * radius, "{d} vs {radius}");
        }
    }

    #[test]
    fn steering_lags_and_is_rate_limited() {
        let mut p = params();
        p.time_constant_s = 0.27;
        p.rate_limit_radps = 0.5;
        let mut k = Kinematics::default();
        k.step(&p, 0.5, 0.0, 0.0, 0.01);
        assert!(
            (k.steering_rad - 0.005).abs() < 1e-15,
            "rate limit: {}",
            k.steering_rad
        );
        p.rate_limit_radps = 100.0;
        let mut k = Kinematics::default();
        k.step(&p, 0.5, 0.0, 0.0, 0.01);
        let expected = 0.5 * low_pass_gain(0.01, 0.27);
        assert!((k.steering_rad - expected).abs() < 1e-15);
        k.step(&p, 5.0, 0.0, 0.0, 100.0);
        assert_eq!(
            k.steering_rad, p.max_angle_rad,
            "clamped to the largest angle"
        );
    }

    #[test]
    fn on_a_grade_the_distance_splits_into_run_and_rise_and_the_nose_pitches_up() {
        let p = params();
        let grade = 0.1_f64;
        let mut k = Kinematics::default();
        k.step(&p, 0.0, 10.0, grade, 1.0);
        assert!((k.x_m - 10.0 * grade.cos()).abs() < 1e-12);
        assert!((k.z_m - 10.0 * grade.sin()).abs() < 1e-12);
        let nose = k.pose().rotation * Vector3::x();
        assert!((nose.z - grade.sin()).abs() < 1e-12, "{nose:?}");
    }

    #[test]
    fn yaw_comes_from_any_quaternion_scale_and_nan_is_refused() {
        let yaw = 0.7_f64;
        let (s, c) = (yaw / 2.0).sin_cos();
        assert!((yaw_of(0.0, 0.0, 3.0 * s, 3.0 * c).unwrap() - yaw).abs() < 1e-12);
        assert!(yaw_of(f64::NAN, 0.0, 0.0, 1.0).is_none());
        assert!(yaw_of(0.0, 0.0, 0.0, 0.0).is_none());
    }

    #[test]
    fn a_body_covariance_turned_a_quarter_swaps_x_and_y() {
        let body = diagonal_covariance([1.0, 0.1, 0.01], [0.0, 0.0, 0.5]);
        let turned = rotate_covariance(
            &body,
            &UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        assert!((turned[(0, 0)] - 0.01).abs() < 1e-12 && (turned[(1, 1)] - 1.0).abs() < 1e-12);
        // A standard deviation in, a variance out: 0.5².
        assert!((turned[(5, 5)] - 0.25).abs() < 1e-12);
        let flat = to_row_major(&turned);
        assert_eq!(flat[7], turned[(1, 1)]);
    }

    #[test]
    fn angles_wrap_into_the_half_open_interval() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-15);
    }
}
