//! The `autoware_interface` node: stands where Autoware's planning simulator would, in front of
//! an unchanged `vehicle_plant`. Each `vehicle/state` of the plant moves the kinematic pose by the
//! distance the step drove and is republished as Autoware's localization and vehicle status,
//! stamped with the plant's time; each step is answered with one `cmd/driver` stamped with that
//! state's stamp (so a plant in lockstep takes it), made from Autoware's latest command by
//! [`super::control::Adapter`]. With `lockstep` the adapter itself waits, as the plant does, for
//! the command stamped with the state's stamp: a controller that answers each velocity report
//! then runs the whole graph deterministically (README "Autoware"). The control-mode service
//! switches between AUTONOMOUS and MANUAL as Autoware's vehicle interfaces do.

use futures::StreamExt;

use crate::model::Params;
use crate::ros::clock::{Answer, Answered};
use crate::ros::msgs::{
    Covariance, DriverCommand, Header, Odometry, PoseWithCovariance, Quaternion, Time,
    TwistWithCovariance, Vector3, VehicleState,
};
use crate::ros::node::{shutdown_signal, NodeDoc, RosNode, TopicDoc};
use crate::ros::node_error::NodeError;
use crate::ros::params::{node_parameters, ParamTable, Range};
use crate::ros::plant_topics::{self, Topic};
use crate::route::Route;
use crate::sim::ns_to_s;

use super::control::{
    check_actuation, check_control, AccelResponse, Adapter, ControlMode, Decision, Gear, Tuning,
};
use super::lateral::{self, Kinematics, SteeringParams};
use super::maps::{MapsError, PedalMaps};
use super::msgs::*;
use super::noise::Gaussian;
use super::vehicle_model::{VehicleModel, VehicleModelError};

pub const NAME: &str = "autoware_interface";

/// What stops the adapter: what stops any node, feed-forward maps the model cannot give, or a
/// vehicle model type it cannot carry out.
#[derive(Debug, thiserror::Error)]
pub enum AdapterError {
    #[error(transparent)]
    Node(#[from] NodeError),
    #[error(transparent)]
    Maps(#[from] MapsError),
    #[error(transparent)]
    VehicleModel(#[from] VehicleModelError),
}

/// The topics and the service, with their types, as the planning simulator's launch file remaps
/// them (absolute: Autoware's graph has no namespace per vehicle), and the plant's (relative, so
/// `__ns` puts the pair anywhere).
pub mod topics {
    use super::*;

    pub const CONTROL_CMD: Topic<Control> = Topic::new("/control/command/control_cmd");
    pub const ACTUATION_CMD: Topic<ActuationCommandStamped> =
        Topic::new("/control/command/actuation_cmd");
    pub const GEAR_CMD: Topic<GearCommand> = Topic::new("/control/command/gear_cmd");
    pub const ENGAGE: Topic<Engage> = Topic::new("/vehicle/engage");
    pub const INITIAL_POSE: Topic<PoseWithCovarianceStamped> = Topic::new("/initialpose3d");
    pub const TF: Topic<TfMessage> = Topic::new("/tf");
    pub const KINEMATIC_STATE: Topic<Odometry> = Topic::new("/localization/kinematic_state");
    pub const ACCELERATION: Topic<AccelWithCovarianceStamped> =
        Topic::new("/localization/acceleration");
    pub const VELOCITY_STATUS: Topic<VelocityReport> =
        Topic::new("/vehicle/status/velocity_status");
    pub const STEERING_STATUS: Topic<SteeringReport> =
        Topic::new("/vehicle/status/steering_status");
    pub const GEAR_STATUS: Topic<GearReport> = Topic::new("/vehicle/status/gear_status");
    pub const CONTROL_MODE: Topic<ControlModeReport> = Topic::new("/vehicle/status/control_mode");
    pub const ACTUATION_STATUS: Topic<ActuationStatusStamped> =
        Topic::new("/vehicle/status/actuation_status");
    pub const BATTERY_CHARGE: Topic<BatteryStatus> = Topic::new("/vehicle/status/battery_charge");
    /// The service `autoware_vehicle_msgs/srv/ControlModeCommand` is served on.
    pub const CONTROL_MODE_REQUEST: &str = "/control/control_mode_request";
    /// The plant's state the adapter reads.
    pub const PLANT_STATE: Topic<VehicleState> = plant_topics::STATE;
    /// The plant's input the adapter drives.
    pub const PLANT_COMMAND: Topic<DriverCommand> = plant_topics::CMD_DRIVER;
}

node_parameters! {
    /// The adapter's node parameters (the model's are declared beside them: the maps need them).
    /// From `vehicle_model_type` on they are the planning simulator's, by its own names (its
    /// node and parameter file; README "Autoware" says what each does here).
    pub struct AutowareParams {
        /// Autoware's command the adapter takes: `control` (control_cmd) or `actuation` (actuation_cmd).
        input: String = "control", "", Range::OneOf(&["control", "actuation"]), Restart;
        /// Answer each state only with the command stamped with its stamp (with the plant's lockstep).
        lockstep: bool = false, "", Range::Any, Restart;
        /// Plant time without a valid Autoware command after which the vehicle is stopped.
        command_timeout_s: f64 = 0.5, "s", Range::POSITIVE, Runtime;
        /// Brake pedal applied on a timeout, while disengaged or in MANUAL (the accelerator is released).
        timeout_brake: f64 = 0.3, "", Range::FRACTION, Runtime;
        /// Wheelbase of the kinematic bicycle (the safari vehicle's is not published: assumed).
        wheelbase_m: f64 = 2.8, "m", Range::POSITIVE, Runtime;
        /// Integral gain on the acceleration error the plant reports.
        accel_feedback_ki_per_s: f64 = 1.0, "1/s", Range::NON_NEGATIVE, Runtime;
        /// Control with is_defined_acceleration false: aim at velocity_gain_per_s times the velocity error instead of its acceleration.
        velocity_error_law: bool = false, "", Range::Any, Runtime;
        /// Target acceleration per m/s of velocity error, with velocity_error_law.
        velocity_gain_per_s: f64 = 1.0, "1/s", Range::NON_NEGATIVE, Runtime;
        /// Gear at start: park, neutral or drive.
        initial_gear: String = "park", "", Range::OneOf(&["park", "neutral", "drive"]), Restart;
        /// Route CSV (distance_m, grade_pct), the plant's: z and pitch by distance; empty for none.
        route: String = "", "", Range::Text(crate::ros::plant::route_check), Restart;
        /// Declared pose standard deviation along the heading.
        longitudinal_stddev_m: f64 = 0.05, "m", Range::NON_NEGATIVE, Restart;
        /// Declared pose standard deviation across the heading (and vertical).
        lateral_stddev_m: f64 = 0.01, "m", Range::NON_NEGATIVE, Restart;
        /// Declared orientation standard deviation (each axis).
        yaw_stddev_rad: f64 = 0.001, "rad", Range::NON_NEGATIVE, Restart;
        /// Declared twist standard deviation.
        speed_stddev_mps: f64 = 0.01, "m/s", Range::NON_NEGATIVE, Restart;
        /// Declared acceleration standard deviation.
        acceleration_stddev_mps2: f64 = 0.05, "m/s^2", Range::NON_NEGATIVE, Restart;
        /// How the command reaches the vehicle: IDEAL_STEER_ACC_GEARED or DELAY_STEER_ACC_GEARED.
        vehicle_model_type: String = "IDEAL_STEER_ACC_GEARED", "", Range::Text(VehicleModel::check), Restart;
        /// Engaged at start (Autoware's commands apply).
        initial_engage_state: bool = true, "", Range::Any, Restart;
        /// frame_id of /tf and the kinematic state.
        origin_frame_id: String = "map", "", Range::Any, Restart;
        /// child_frame_id of /tf and the kinematic state.
        simulated_frame_id: String = "base_link", "", Range::Any, Restart;
        /// ORIGIN or INITIAL_POSE_TOPIC: the pose starts at the origin either way and /initialpose3d moves it.
        initialize_source: String = "INITIAL_POSE_TOPIC", "", Range::OneOf(&["ORIGIN", "INITIAL_POSE_TOPIC"]), Restart;
        /// Taken and not used: the plant's rate_hz sets the step.
        timer_sampling_time_ms: i64 = 25, "ms", Range::COUNT, Restart;
        /// Gaussian noise on the published pose, velocity and steering (the state stays exact).
        add_measurement_noise: bool = false, "", Range::Any, Restart;
        /// Standard deviation of the noise on x and y.
        pos_noise_stddev: f64 = 0.01, "m", Range::NON_NEGATIVE, Restart;
        /// Standard deviation of the noise on the longitudinal velocity.
        vel_noise_stddev: f64 = 0.01, "m/s", Range::NON_NEGATIVE, Restart;
        /// Standard deviation of the noise on the yaw.
        rpy_noise_stddev: f64 = 0.0001, "rad", Range::NON_NEGATIVE, Restart;
        /// Standard deviation of the noise on the steering report.
        steer_noise_stddev: f64 = 0.0001, "rad", Range::NON_NEGATIVE, Restart;
        /// Added to the pose covariance's x-x entry, as the simulator writes it (the number itself).
        x_stddev: f64 = 0.0001, "m", Range::NON_NEGATIVE, Restart;
        /// Added to the pose covariance's y-y entry, as the simulator writes it (the number itself).
        y_stddev: f64 = 0.0001, "m", Range::NON_NEGATIVE, Restart;
        /// No positive acceleration is aimed for at or above this speed (delay model).
        vel_lim: f64 = 50.0, "m/s", Range::POSITIVE, Restart;
        /// Largest commanded acceleration either way (delay model).
        vel_rate_lim: f64 = 7.0, "m/s^2", Range::POSITIVE, Restart;
        /// Largest tire angle either way (delay model).
        steer_lim: f64 = 1.0, "rad", Range::POSITIVE, Restart;
        /// Fastest tire-angle change (delay model).
        steer_rate_lim: f64 = 5.0, "rad/s", Range::POSITIVE, Restart;
        /// Dead time of the acceleration command (delay model).
        acc_time_delay: f64 = 0.1, "s", Range::NON_NEGATIVE, Restart;
        /// First-order time constant of the acceleration (delay model; at least 0.03).
        acc_time_constant: f64 = 0.1, "s", Range::NON_NEGATIVE, Restart;
        /// Dead time of the steering command (delay model).
        steer_time_delay: f64 = 0.24, "s", Range::NON_NEGATIVE, Restart;
        /// First-order time constant of the tire angle (delay model; at least 0.03).
        steer_time_constant: f64 = 0.27, "s", Range::NON_NEGATIVE, Restart;
        /// A tire-angle error within this is left alone (delay model).
        steer_dead_band: f64 = 0.0, "rad", Range::NON_NEGATIVE, Restart;
        /// The pose climbs and pitches with the plant's grade (road.grade_deg and route).
        enable_road_slope_simulation: bool = true, "", Range::Any, Restart;
        /// Seed of the measurement noise (the same seed, the same noise).
        measurement_noise_seed: i64 = 0, "", Range::Any, Restart;
    }
}

/// The adapter executable: parameters, topics, an example.
pub fn doc() -> NodeDoc {
    use topics::*;
    let out = |topic| TopicDoc::publishes(topic, "");
    NodeDoc {
        name: NAME,
        about: "ev_plant in the place of Autoware's planning simulator, in front of vehicle_plant",
        params: AutowareParams::table(),
        with_model: true,
        topics: vec![
            TopicDoc::subscribes(PLANT_STATE.graph(), ""),
            TopicDoc::subscribes(CONTROL_CMD.graph(), "input control"),
            TopicDoc::subscribes(ACTUATION_CMD.graph(), "input actuation"),
            TopicDoc::subscribes(GEAR_CMD.graph(), ""),
            TopicDoc::subscribes(ENGAGE.graph(), ""),
            TopicDoc::subscribes(INITIAL_POSE.graph(), ""),
            out(PLANT_COMMAND.graph()),
            out(TF.graph()),
            out(KINEMATIC_STATE.graph()),
            out(ACCELERATION.graph()),
            out(VELOCITY_STATUS.graph()),
            out(STEERING_STATUS.graph()),
            out(GEAR_STATUS.graph()),
            out(CONTROL_MODE.graph()),
            out(ACTUATION_STATUS.graph()),
            out(BATTERY_CHARGE.graph()),
        ],
        example: "autoware_interface --ros-args -p initial_gear:=drive",
    }
}

/// Everything published for one state.
struct Outputs {
    tf: ros2_client::Publisher<TfMessage>,
    odometry: ros2_client::Publisher<Odometry>,
    acceleration: ros2_client::Publisher<AccelWithCovarianceStamped>,
    velocity: ros2_client::Publisher<VelocityReport>,
    steering: ros2_client::Publisher<SteeringReport>,
    gear: ros2_client::Publisher<GearReport>,
    control_mode: ros2_client::Publisher<ControlModeReport>,
    actuation: ros2_client::Publisher<ActuationStatusStamped>,
    battery: ros2_client::Publisher<BatteryStatus>,
}

impl Outputs {
    fn new(node: &mut RosNode) -> Result<Self, NodeError> {
        Ok(Self {
            tf: node.publisher(topics::TF.name)?,
            odometry: node.publisher(topics::KINEMATIC_STATE.name)?,
            acceleration: node.publisher(topics::ACCELERATION.name)?,
            velocity: node.publisher(topics::VELOCITY_STATUS.name)?,
            steering: node.publisher(topics::STEERING_STATUS.name)?,
            gear: node.publisher(topics::GEAR_STATUS.name)?,
            control_mode: node.publisher(topics::CONTROL_MODE.name)?,
            actuation: node.publisher(topics::ACTUATION_STATUS.name)?,
            battery: node.publisher(topics::BATTERY_CHARGE.name)?,
        })
    }
}

fn vector(v: &nalgebra::Vector3<f64>) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// What the published pose, velocity and steering carry on top of the exact state
/// (`add_measurement_noise`), drawn once per state so a republished state repeats it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Noise {
    x_m: f64,
    y_m: f64,
    yaw_rad: f64,
    speed_mps: f64,
    steering_rad: f64,
}

impl Noise {
    fn draw(g: &mut Gaussian, p: &AutowareParams) -> Self {
        Self {
            x_m: g.sample(p.pos_noise_stddev),
            y_m: g.sample(p.pos_noise_stddev),
            yaw_rad: g.sample(p.rpy_noise_stddev),
            speed_mps: g.sample(p.vel_noise_stddev),
            steering_rad: g.sample(p.steer_noise_stddev),
        }
    }
}

/// The pose (map frame) and twist covariances, row-major: the declared body-frame deviations
/// turned into the map frame, the simulator's `x_stddev`/`y_stddev` on x-x and y-y as it writes
/// them, and with `add_measurement_noise` the variance of the noise added.
fn covariances(
    params: &AutowareParams,
    orientation: &nalgebra::UnitQuaternion<f64>,
) -> ([f64; 36], [f64; 36]) {
    let yaw_sd = params.yaw_stddev_rad;
    let body = lateral::diagonal_covariance(
        [
            params.longitudinal_stddev_m,
            params.lateral_stddev_m,
            params.lateral_stddev_m,
        ],
        [yaw_sd, yaw_sd, yaw_sd],
    );
    let mut pose = lateral::rotate_covariance(&body, orientation);
    pose[(0, 0)] += params.x_stddev;
    pose[(1, 1)] += params.y_stddev;
    let speed_sd = params.speed_stddev_mps;
    let mut twist = lateral::diagonal_covariance([speed_sd; 3], [yaw_sd; 3]);
    if params.add_measurement_noise {
        let (pos, rpy, vel) = (
            params.pos_noise_stddev,
            params.rpy_noise_stddev,
            params.vel_noise_stddev,
        );
        pose[(0, 0)] += pos * pos;
        pose[(1, 1)] += pos * pos;
        pose[(5, 5)] += rpy * rpy;
        twist[(0, 0)] += vel * vel;
    }
    (lateral::to_row_major(&pose), lateral::to_row_major(&twist))
}

/// Publish what Autoware reads of the vehicle at `state`; returns how many publishes failed.
fn publish_state(
    out: &Outputs,
    params: &AutowareParams,
    state: &VehicleState,
    kinematics: &Kinematics,
    adapter: &Adapter,
    noise: &Noise,
) -> usize {
    let stamp = state.header.stamp;
    let map_frame = params.origin_frame_id.clone();
    let base_frame = params.simulated_frame_id.clone();
    let header = |frame: &str| Header {
        stamp,
        frame_id: frame.to_string(),
    };
    let mut seen = *kinematics;
    seen.x_m += noise.x_m;
    seen.y_m += noise.y_m;
    seen.yaw_rad += noise.yaw_rad;
    if !params.enable_road_slope_simulation {
        seen.grade_rad = 0.0;
    }
    let pose = lateral::pose(&seen);
    let position = vector(&pose.translation.vector);
    let q = pose.rotation;
    let orientation = Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    };
    let (pose_covariance, twist_covariance) = covariances(params, &q);
    let accel_sd = params.acceleration_stddev_mps2;
    let accel_covariance =
        lateral::to_row_major(&lateral::diagonal_covariance([accel_sd; 3], [accel_sd; 3]));
    let speed = state.speed_mps + noise.speed_mps;
    let yaw_rate = kinematics.yaw_rate_radps;
    let mut failed = 0;
    let mut count = |ok: bool| failed += usize::from(!ok);
    count(
        out.tf
            .publish(TfMessage {
                transforms: vec![TransformStamped {
                    header: header(&map_frame),
                    child_frame_id: base_frame.clone(),
                    translation: position,
                    rotation: orientation,
                }],
            })
            .is_ok(),
    );
    count(
        out.odometry
            .publish(Odometry {
                header: header(&map_frame),
                child_frame_id: base_frame.clone(),
                pose: PoseWithCovariance {
                    position,
                    orientation,
                    covariance: Covariance(pose_covariance),
                },
                twist: TwistWithCovariance {
                    linear: vector(&lateral::body_velocity(speed)),
                    angular: Vector3 {
                        x: 0.0,
                        y: 0.0,
                        z: yaw_rate,
                    },
                    covariance: Covariance(twist_covariance),
                },
            })
            .is_ok(),
    );
    count(
        out.acceleration
            .publish(AccelWithCovarianceStamped {
                header: header(&base_frame),
                // Along the path, and the centripetal part of the turn.
                linear: Vector3 {
                    x: state.acceleration_mps2,
                    y: state.speed_mps * yaw_rate,
                    z: 0.0,
                },
                angular: Vector3::default(),
                covariance: Covariance(accel_covariance),
            })
            .is_ok(),
    );
    count(
        out.velocity
            .publish(VelocityReport {
                header: header(&base_frame),
                longitudinal_velocity: speed as f32,
                lateral_velocity: 0.0,
                heading_rate: yaw_rate as f32,
            })
            .is_ok(),
    );
    count(
        out.steering
            .publish(SteeringReport {
                stamp,
                steering_tire_angle: (kinematics.steering_rad + noise.steering_rad) as f32,
            })
            .is_ok(),
    );
    count(
        out.gear
            .publish(GearReport {
                stamp,
                report: adapter.gear.report(),
            })
            .is_ok(),
    );
    count(
        out.control_mode
            .publish(ControlModeReport {
                stamp,
                mode: adapter.mode.report(),
            })
            .is_ok(),
    );
    count(
        out.actuation
            .publish(ActuationStatusStamped {
                header: header(&base_frame),
                accel_status: state.accelerator_cmd,
                brake_status: state.brake_cmd,
                steer_status: kinematics.steering_rad,
            })
            .is_ok(),
    );
    count(
        out.battery
            .publish(BatteryStatus {
                stamp,
                energy_level: (state.soc * 100.0) as f32,
            })
            .is_ok(),
    );
    failed
}

/// The grade under the vehicle at `distance_m` [rad]: the road's, plus the route's.
fn grade_rad(model: &Params, route: Option<&Route>, distance_m: f64) -> f64 {
    model.road.grade_deg.to_radians() + route.map_or(0.0, |r| r.grade_rad_at_distance(distance_m))
}

/// The adapter's tuning from its parameters, under the vehicle model type.
fn tuning(p: &AutowareParams, model: VehicleModel) -> Tuning {
    Tuning {
        command_timeout_ns: (p.command_timeout_s * 1e9).round() as u64,
        timeout_brake: p.timeout_brake,
        accel_feedback_ki_per_s: p.accel_feedback_ki_per_s,
        velocity_error_gain_per_s: p.velocity_error_law.then_some(p.velocity_gain_per_s),
        accel: match model {
            VehicleModel::IdealSteerAccGeared => AccelResponse::IDEAL,
            VehicleModel::DelaySteerAccGeared => AccelResponse {
                delay_s: model.delay_s(p.acc_time_delay),
                time_constant_s: model.time_constant_s(p.acc_time_constant),
                limit_mps2: model.limit(p.vel_rate_lim),
                speed_limit_mps: model.limit(p.vel_lim),
            },
        },
        steer_delay_s: model.delay_s(p.steer_time_delay),
    }
}

/// The bicycle's steering under the vehicle model type.
fn steering(p: &AutowareParams, model: VehicleModel) -> SteeringParams {
    match model {
        VehicleModel::IdealSteerAccGeared => SteeringParams::ideal(p.wheelbase_m),
        VehicleModel::DelaySteerAccGeared => SteeringParams {
            wheelbase_m: p.wheelbase_m,
            time_constant_s: model.time_constant_s(p.steer_time_constant),
            rate_limit_radps: model.limit(p.steer_rate_lim),
            max_angle_rad: model.limit(p.steer_lim),
            dead_band_rad: p.steer_dead_band,
        },
    }
}

/// The adapter's parameters from parameter files and overrides (`--ros-args --params-file`,
/// `-p`), as the node `/autoware_interface` resolves them at start, without DDS.
pub fn resolve_parameters(
    sources: &[crate::ros::args::ParamSource],
) -> Result<crate::ros::params::ParamHandle, crate::config::ConfigError> {
    crate::ros::params::ParamHandle::resolve(
        AutowareParams::table(),
        true,
        &crate::nodes::parameter_names(),
        sources,
        "/autoware_interface",
    )
}

/// What the adapter derives from resolved parameters before it opens any topic: the vehicle
/// model type, its tuning and steering, the feed-forward pedal maps. A parameter set the adapter
/// refuses at start is refused here with the same error.
pub fn startup_configuration(
    params: &crate::ros::params::ParamHandle,
) -> Result<(Tuning, SteeringParams, PedalMaps), AdapterError> {
    let own: AutowareParams = params.node();
    let vehicle_model = VehicleModel::parse(&own.vehicle_model_type)?;
    let model = params.model();
    let maps = PedalMaps::compute(&model, model.battery.soc_initial, None)?;
    Ok((
        tuning(&own, vehicle_model),
        steering(&own, vehicle_model),
        maps,
    ))
}

pub async fn run(mut node: RosNode) -> Result<(), AdapterError> {
    let params = node.params.clone();
    let mut own: AutowareParams = params.node();
    let lockstep = own.lockstep;
    let use_actuation = own.input == "actuation";
    let vehicle_model = VehicleModel::parse(&own.vehicle_model_type)?;
    let route = if own.route.is_empty() {
        None
    } else {
        Some(Route::load(std::path::Path::new(&own.route)).map_err(NodeError::Cycle)?)
    };
    let build_maps = |model: &Params| PedalMaps::compute(model, model.battery.soc_initial, None);

    let states = loop_input::<VehicleState>(&mut node, lockstep, topics::PLANT_STATE.name)?;
    let controls = loop_input::<Control>(&mut node, lockstep, topics::CONTROL_CMD.name)?;
    let actuations =
        loop_input::<ActuationCommandStamped>(&mut node, lockstep, topics::ACTUATION_CMD.name)?;
    let gears = node.subscription::<GearCommand>(topics::GEAR_CMD.name)?;
    let engages = node.subscription::<Engage>(topics::ENGAGE.name)?;
    let poses = node.subscription::<PoseWithCovarianceStamped>(topics::INITIAL_POSE.name)?;
    let commands = node.publisher::<DriverCommand>(topics::PLANT_COMMAND.name)?;
    let mode_server = node.server::<ControlModeCommandRequest, ControlModeCommandResponse>(
        topics::CONTROL_MODE_REQUEST,
        CONTROL_MODE_COMMAND,
    )?;
    let outputs = Outputs::new(&mut node)?;

    let mut model = params.model();
    let mut version = params.version();
    let mut maps = build_maps(&model)?;
    let initial_gear = Gear::parse(&own.initial_gear).unwrap_or(Gear::Park);
    let mut adapter = Adapter::new(
        tuning(&own, vehicle_model),
        initial_gear,
        own.initial_engage_state,
    );
    let mut gaussian = Gaussian::new(own.measurement_noise_seed as u64);
    let mut noise = Noise::default();
    let input = if use_actuation {
        topics::ACTUATION_CMD.name
    } else {
        topics::CONTROL_CMD.name
    };
    node.info(&format!(
        "{} from {}, gear {:?}, {}; {} ({}); feed-forward maps {} x {} up to {:.1} m/s",
        if use_actuation { "actuation" } else { "control" },
        node.topic_name(input),
        adapter.gear,
        if lockstep {
            "lockstep (each state waits for the command stamped with it)"
        } else {
            "latest command"
        },
        own.vehicle_model_type,
        match vehicle_model {
            VehicleModel::IdealSteerAccGeared => "acceleration and steering as commanded".to_string(),
            VehicleModel::DelaySteerAccGeared => {
                let t = adapter.tuning;
                let s = steering(&own, vehicle_model);
                format!(
                    "acceleration: dead time {} s, time constant {} s; steering: dead time {} s, time constant {} s",
                    t.accel.delay_s, t.accel.time_constant_s, t.steer_delay_s, s.time_constant_s
                )
            }
        },
        maps.accel.pedals.len(),
        maps.accel.speeds_mps.len(),
        maps.accel.speeds_mps.last().copied().unwrap_or(0.0)
    ));
    if own.add_measurement_noise {
        node.info(&format!(
            "measurement noise (seed {}): position {} m, yaw {} rad, velocity {} m/s, steering {} rad (standard deviations, also in the covariances)",
            own.measurement_noise_seed, own.pos_noise_stddev, own.rpy_noise_stddev, own.vel_noise_stddev, own.steer_noise_stddev
        ));
    }

    let mut kinematics = Kinematics::default();
    // The last state taken: its stamp and distance.
    let mut previous: Option<(u64, f64)> = None;
    let mut latest: Option<VehicleState> = None;
    let mut answered: Answered<Decision> = Answered::default();
    let mut pending_stamp: Option<u64> = None;
    let (mut states_received, mut commands_sent, mut publishes_failed) = (0u64, 0u64, 0u64);
    let mut ignored_stamps = 0u64;
    let mut ignored_in_manual = 0u64;

    let send = |stamp_ns: u64, d: &Decision| {
        commands
            .publish(DriverCommand {
                header: Header {
                    stamp: Time::from_ns(stamp_ns),
                    frame_id: String::new(),
                },
                accelerator: d.pedals.accelerator,
                brake: d.pedals.brake,
            })
            .is_ok()
    };

    let mut state_stream = states.async_stream().boxed();
    let mut control_stream = controls.async_stream().boxed();
    let mut actuation_stream = actuations.async_stream().boxed();
    let mut gear_stream = gears.async_stream().boxed();
    let mut engage_stream = engages.async_stream().boxed();
    let mut pose_stream = poses.async_stream().boxed();
    let mut mode_stream = mode_server.receive_request_stream().boxed();
    let mut shutdown = Box::pin(shutdown_signal());

    let reason = loop {
        // The step whose command may now be decided.
        let mut arrived: Option<u64> = None;
        tokio::select! {
            biased;
            sig = &mut shutdown => break sig,
            msg = state_stream.next() => {
                let Some(Ok((state, _))) = msg else { continue };
                states_received += 1;
                let stamp_ns = state.header.stamp.to_ns();
                match answered.lookup(stamp_ns) {
                    Answer::Ignore => continue,
                    Answer::Repeat(d) => {
                        // A republished state (lockstep start-up): the same outputs and answer.
                        publishes_failed += publish_state(&outputs, &own, &state, &kinematics, &adapter, &noise) as u64;
                        commands_sent += u64::from(send(stamp_ns, &d));
                        continue;
                    }
                    Answer::Compute => {}
                }
                if latest.as_ref().map(|s| s.header.stamp) != Some(state.header.stamp) {
                    if params.version() != version {
                        version = params.version();
                        model = params.model();
                        maps = build_maps(&model)?;
                        own = params.node();
                        adapter.tuning = tuning(&own, vehicle_model);
                    }
                    if let Some((stamp0, distance0)) = previous {
                        let dt_s = ns_to_s(stamp_ns.saturating_sub(stamp0));
                        let command = adapter.last_steering_rad();
                        kinematics.step(
                            &steering(&own, vehicle_model),
                            command,
                            state.distance_m - distance0,
                            grade_rad(&model, route.as_ref(), distance0),
                            dt_s,
                        );
                        adapter.observe(state.acceleration_mps2, state.speed_mps, dt_s);
                    } else {
                        kinematics.grade_rad = grade_rad(&model, route.as_ref(), state.distance_m);
                    }
                    if own.add_measurement_noise {
                        noise = Noise::draw(&mut gaussian, &own);
                    }
                    previous = Some((stamp_ns, state.distance_m));
                    latest = Some(state.clone());
                }
                publishes_failed += publish_state(&outputs, &own, &state, &kinematics, &adapter, &noise) as u64;
                pending_stamp = Some(stamp_ns);
                if !lockstep {
                    arrived = Some(stamp_ns);
                }
            }
            msg = control_stream.next() => {
                let Some(Ok((control, _))) = msg else { continue };
                if use_actuation { continue }
                ignored_in_manual += u64::from(adapter.mode == ControlMode::Manual);
                arrived = accept(&mut adapter, &node, latest.as_ref(), lockstep, pending_stamp, control.stamp.to_ns(), check_control(&control), topics::CONTROL_CMD.name, &mut ignored_stamps);
            }
            msg = actuation_stream.next() => {
                let Some(Ok((actuation, _))) = msg else { continue };
                if !use_actuation { continue }
                ignored_in_manual += u64::from(adapter.mode == ControlMode::Manual);
                let stamp_ns = actuation.header.stamp.to_ns();
                arrived = accept(&mut adapter, &node, latest.as_ref(), lockstep, pending_stamp, stamp_ns, check_actuation(&actuation), topics::ACTUATION_CMD.name, &mut ignored_stamps);
            }
            msg = gear_stream.next() => {
                let Some(Ok((command, _))) = msg else { continue };
                if adapter.mode == ControlMode::Manual {
                    ignored_in_manual += 1;
                    continue;
                }
                let before = adapter.gear;
                match adapter.gear_command(command.command) {
                    Ok(()) if adapter.gear != before => node.info(&format!("gear {:?} -> {:?}", before, adapter.gear)),
                    Ok(()) => {}
                    Err(reason) => node.warn(&format!("{}: gear {}: {reason}", topics::GEAR_CMD.name, command.command)),
                }
            }
            msg = engage_stream.next() => {
                let Some(Ok((engage, _))) = msg else { continue };
                if engage.engage != adapter.engaged {
                    adapter.engaged = engage.engage;
                    node.info(if engage.engage { "engaged: Autoware's commands apply" } else { "disengaged: Autoware's commands are ignored, the vehicle stops" });
                }
            }
            msg = mode_stream.next() => {
                let Some(Ok((id, request))) = msg else { continue };
                let speed = latest.as_ref().map_or(0.0, |s| s.speed_mps);
                let success = match ControlMode::from_request(request.mode) {
                    Some(mode) => {
                        if mode != adapter.mode {
                            adapter.mode = mode;
                            node.info(&match mode {
                                ControlMode::Manual => format!(
                                    "control mode MANUAL (requested at {speed:.3} m/s): Autoware's commands on {} and {} are ignored, the vehicle stops with the timeout brake",
                                    node.topic_name(input), node.topic_name(topics::GEAR_CMD.name)
                                ),
                                ControlMode::Autonomous => format!("control mode AUTONOMOUS (requested at {speed:.3} m/s): Autoware's commands apply"),
                            });
                        }
                        true
                    }
                    None => {
                        node.error(&format!(
                            "{}: mode {} not supported (AUTONOMOUS {} and MANUAL {} are): refused",
                            topics::CONTROL_MODE_REQUEST, request.mode, control_mode::AUTONOMOUS, control_mode::MANUAL
                        ));
                        false
                    }
                };
                let _ = mode_server.async_send_response(id, ControlModeCommandResponse { success }).await;
            }
            msg = pose_stream.next() => {
                let Some(Ok((pose, _))) = msg else { continue };
                let p = pose.position;
                let o = pose.orientation;
                match lateral::yaw_of(o.x, o.y, o.z, o.w) {
                    Some(yaw) if p.x.is_finite() && p.y.is_finite() && p.z.is_finite() => {
                        let grade = kinematics.grade_rad;
                        kinematics = Kinematics::at(p.x, p.y, p.z, yaw);
                        kinematics.grade_rad = grade;
                        node.info(&format!("initial pose ({:.3}, {:.3}, {:.3}) m, yaw {:.4} rad", p.x, p.y, p.z, yaw));
                    }
                    _ => node.warn(&format!("{}: a pose with NaN, infinite or zero values is ignored", topics::INITIAL_POSE.name)),
                }
            }
        }
        let Some(stamp_ns) = arrived else { continue };
        let Some(state) = latest.as_ref() else {
            continue;
        };
        if answered.lookup(stamp_ns) != Answer::Compute || state.header.stamp.to_ns() != stamp_ns {
            continue;
        }
        let (decision, line) = adapter.decide(stamp_ns, state.speed_mps, &maps);
        if let Some(line) = line {
            node.warn(&line);
        }
        answered.remember(stamp_ns, decision);
        commands_sent += u64::from(send(stamp_ns, &decision));
    };
    node.info(&format!(
        "stopping ({reason}): {states_received} states received, {commands_sent} commands sent, \
         {publishes_failed} publishes refused, {} commands rejected, {} clamped, {ignored_stamps} \
         commands for another step ignored, {ignored_in_manual} ignored in MANUAL",
        adapter.bad.rejected, adapter.bad.clamped
    ));
    Ok(())
}

/// An input of the step loop: in lockstep a republished state (and the controller's answer to
/// it again) repairs a lost one, so the reader need not hold newer samples back for a resend.
fn loop_input<M: ros2_client::Message + crate::ros::msgs::RosType + 'static>(
    node: &mut RosNode,
    lockstep: bool,
    name: &str,
) -> Result<ros2_client::Subscription<M>, NodeError> {
    if lockstep {
        node.loop_subscription(name)
    } else {
        node.subscription(name)
    }
}

/// Take a checked command stamped `stamp_ns`: outside lockstep any command counts; in lockstep
/// only the one for the state waiting. Returns the step it lets the adapter decide.
#[allow(clippy::too_many_arguments)]
fn accept(
    adapter: &mut Adapter,
    node: &RosNode,
    latest: Option<&VehicleState>,
    lockstep: bool,
    pending_stamp: Option<u64>,
    stamp_ns: u64,
    checked: (Option<super::control::Demand>, crate::ros::safety::Verdict),
    what: &'static str,
    ignored_stamps: &mut u64,
) -> Option<u64> {
    let now_ns = latest.map_or(0, |s| s.header.stamp.to_ns());
    if lockstep && pending_stamp != Some(stamp_ns) {
        *ignored_stamps += 1;
        return None;
    }
    if let Some(line) = adapter.command(now_ns, checked, what) {
        node.warn(&line);
    }
    lockstep.then_some(stamp_ns)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::args::ParamSource;
    use crate::ros::params::ParamHandle;

    /// Autoware's types on the wire, topic by topic, as a real Autoware graph has them: the
    /// planning simulator's node and launch file (autowarefoundation/autoware.universe
    /// b8ce82e3759e50f780a0941ca8698ff52aa57b97) and the packages msg/autoware/README.md names.
    const AUTOWARE_WIRE: [(&str, &str); 15] = [
        (
            "/control/command/control_cmd",
            "autoware_control_msgs::msg::dds_::Control_",
        ),
        (
            "/control/command/actuation_cmd",
            "tier4_vehicle_msgs::msg::dds_::ActuationCommandStamped_",
        ),
        (
            "/control/command/gear_cmd",
            "autoware_vehicle_msgs::msg::dds_::GearCommand_",
        ),
        (
            "/vehicle/engage",
            "autoware_vehicle_msgs::msg::dds_::Engage_",
        ),
        (
            "/initialpose3d",
            "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_",
        ),
        ("/tf", "tf2_msgs::msg::dds_::TFMessage_"),
        (
            "/localization/kinematic_state",
            "nav_msgs::msg::dds_::Odometry_",
        ),
        (
            "/localization/acceleration",
            "geometry_msgs::msg::dds_::AccelWithCovarianceStamped_",
        ),
        (
            "/vehicle/status/velocity_status",
            "autoware_vehicle_msgs::msg::dds_::VelocityReport_",
        ),
        (
            "/vehicle/status/steering_status",
            "autoware_vehicle_msgs::msg::dds_::SteeringReport_",
        ),
        (
            "/vehicle/status/gear_status",
            "autoware_vehicle_msgs::msg::dds_::GearReport_",
        ),
        (
            "/vehicle/status/control_mode",
            "autoware_vehicle_msgs::msg::dds_::ControlModeReport_",
        ),
        (
            "/vehicle/status/actuation_status",
            "tier4_vehicle_msgs::msg::dds_::ActuationStatusStamped_",
        ),
        (
            "/vehicle/status/battery_charge",
            "tier4_vehicle_msgs::msg::dds_::BatteryStatus_",
        ),
        (
            "/control/control_mode_request",
            "autoware_vehicle_msgs::srv::dds_::ControlModeCommand_Request_",
        ),
    ];

    #[test]
    fn every_autoware_topic_carries_the_dds_type_a_real_autoware_puts_on_it() {
        let expected = |name: &str| {
            AUTOWARE_WIRE
                .iter()
                .find(|(topic, _)| *topic == name)
                .map(|(_, dds)| *dds)
                .unwrap_or_else(|| panic!("{name} is not in Autoware's table"))
        };
        let mut seen = vec![];
        for t in doc()
            .topics
            .iter()
            .filter(|t| t.topic.name.starts_with('/'))
        {
            let wire = ros2_client::MessageTypeName::new(t.topic.package, t.topic.type_name)
                .dds_msg_type();
            assert_eq!(wire, expected(t.topic.name), "{}", t.topic.name);
            seen.push(t.topic.name);
        }
        // A service's request goes as `pkg::srv::dds_::Name_Request_` (rmw_dds_common's rule).
        let (package, name) = CONTROL_MODE_COMMAND;
        assert_eq!(
            format!("{package}::srv::dds_::{name}_Request_"),
            expected(topics::CONTROL_MODE_REQUEST)
        );
        seen.push(topics::CONTROL_MODE_REQUEST);
        for (topic, _) in AUTOWARE_WIRE {
            assert!(seen.contains(&topic), "the adapter has no {topic}");
        }
    }

    fn resolve(sources: &[ParamSource]) -> Result<ParamHandle, crate::config::ConfigError> {
        resolve_parameters(sources)
    }

    fn simulator_file() -> ParamSource {
        ParamSource::File(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/autoware/simple_planning_simulator_default.param.yaml"),
        )
    }

    #[test]
    fn the_planning_simulators_own_parameter_file_loads_unchanged_and_sets_the_delay_model() {
        let p: AutowareParams = resolve(&[simulator_file()]).unwrap().node();
        let model = VehicleModel::parse(&p.vehicle_model_type).unwrap();
        assert_eq!(model, VehicleModel::DelaySteerAccGeared);
        let t = tuning(&p, model);
        assert_eq!(
            t.accel,
            AccelResponse {
                delay_s: 0.1,
                time_constant_s: 0.1,
                limit_mps2: 30.0,
                speed_limit_mps: 30.0
            }
        );
        assert_eq!(t.steer_delay_s, 0.1);
        let s = steering(&p, model);
        assert_eq!(
            (s.time_constant_s, s.rate_limit_radps, s.max_angle_rad),
            (0.1, p.steer_rate_lim, 0.6)
        );
        assert!(!p.add_measurement_noise && p.enable_road_slope_simulation);
    }

    #[test]
    fn an_unknown_vehicle_model_type_is_refused_with_the_file_key_and_the_known_ones() {
        let e = resolve(&[ParamSource::Override(
            "vehicle_model_type".into(),
            "DELAY_STEER_ACC_GEARD".into(),
        )])
        .unwrap_err();
        assert_eq!(e.key.as_deref(), Some("vehicle_model_type"));
        let e = e.to_string();
        assert!(
            e.contains("the known ones are IDEAL_STEER_ACC_GEARED, DELAY_STEER_ACC_GEARED"),
            "{e}"
        );
        let e = resolve(&[ParamSource::Override(
            "vehicle_model_type".into(),
            "LEARNED_STEER_VEL".into(),
        )])
        .unwrap_err()
        .to_string();
        assert!(e.contains("cannot mean anything for this vehicle"), "{e}");
    }

    #[test]
    fn measurement_noise_is_said_in_the_covariances() {
        let mut p = AutowareParams::default();
        let level = nalgebra::UnitQuaternion::identity();
        let (pose0, twist0) = covariances(&p, &level);
        p.add_measurement_noise = true;
        let (pose1, twist1) = covariances(&p, &level);
        let pos = p.pos_noise_stddev;
        assert!((pose1[0] - pose0[0] - pos * pos).abs() < 1e-15);
        assert!((pose1[7] - pose0[7] - pos * pos).abs() < 1e-15);
        let rpy = p.rpy_noise_stddev;
        assert!((pose1[35] - pose0[35] - rpy * rpy).abs() < 1e-18);
        let vel = p.vel_noise_stddev;
        assert!((twist1[0] - twist0[0] - vel * vel).abs() < 1e-15);
        // The simulator's x_stddev and y_stddev, on x-x and y-y as it writes them.
        let body = p.longitudinal_stddev_m.powi(2);
        assert!((pose0[0] - body - p.x_stddev).abs() < 1e-15);
    }
}
