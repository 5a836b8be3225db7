//! The `autoware_interface` node: stands where Autoware's planning simulator would, in front of
//! an unchanged `vehicle_plant`. Each `vehicle/state` of the plant moves the kinematic pose by the
//! distance the step drove and is republished as Autoware's localization and vehicle status,
//! stamped with the plant's time; each step is answered with one `cmd/driver` stamped with that
//! state's stamp (so a plant in lockstep takes it), made from Autoware's latest command by
//! [`super::control::Adapter`]. With `lockstep` the adapter itself waits, as the plant does, for
//! the command stamped with the state's stamp: a controller that answers each velocity report
//! then runs the whole graph deterministically (README "Autoware").

use futures::StreamExt;
use ros2_client::ParameterValue;

use crate::model::Params;
use crate::ros::clock::{Answer, Answered};
use crate::ros::msgs::{
    Covariance, DriverCommand, Header, Odometry, PoseWithCovariance, Quaternion, Time,
    TwistWithCovariance, Vector3, VehicleState,
};
use crate::ros::node::{shutdown_signal, RosNode};
use crate::ros::params::{checks, NodeParam, ParamHandle};
use crate::ros::plant_topics;
use crate::route::Route;
use crate::sim::ns_to_s;

use super::control::{check_actuation, check_control, Adapter, Decision, Gear, Tuning};
use super::lateral::{self, Kinematics, SteeringParams};
use super::maps::PedalMaps;
use super::msgs::*;

pub const NAME: &str = "autoware_interface";

/// The topics, as the planning simulator's launch file remaps them (absolute: Autoware's graph
/// has no namespace per vehicle), and the plant's (relative, so `__ns` puts the pair anywhere).
pub mod topics {
    pub const CONTROL_CMD: &str = "/control/command/control_cmd";
    pub const ACTUATION_CMD: &str = "/control/command/actuation_cmd";
    pub const GEAR_CMD: &str = "/control/command/gear_cmd";
    pub const ENGAGE: &str = "/vehicle/engage";
    pub const INITIAL_POSE: &str = "/initialpose3d";
    pub const TF: &str = "/tf";
    pub const KINEMATIC_STATE: &str = "/localization/kinematic_state";
    pub const ACCELERATION: &str = "/localization/acceleration";
    pub const VELOCITY_STATUS: &str = "/vehicle/status/velocity_status";
    pub const STEERING_STATUS: &str = "/vehicle/status/steering_status";
    pub const GEAR_STATUS: &str = "/vehicle/status/gear_status";
    pub const CONTROL_MODE: &str = "/vehicle/status/control_mode";
    pub const ACTUATION_STATUS: &str = "/vehicle/status/actuation_status";
    pub const BATTERY_CHARGE: &str = "/vehicle/status/battery_charge";
    /// The plant's input the adapter drives.
    pub const PLANT_COMMAND: &str = "cmd/driver";
}

const INPUT: &str = "input";
const LOCKSTEP: &str = "lockstep";
const COMMAND_TIMEOUT_S: &str = "command_timeout_s";
const TIMEOUT_BRAKE: &str = "timeout_brake";
const WHEELBASE_M: &str = "wheelbase_m";
const STEER_TIME_CONSTANT_S: &str = "steer_time_constant_s";
const STEER_RATE_LIMIT_RADPS: &str = "steer_rate_limit_radps";
const MAX_STEER_ANGLE_RAD: &str = "max_steer_angle_rad";
const ACCEL_FEEDBACK_KI: &str = "accel_feedback_ki_per_s";
const VELOCITY_GAIN: &str = "velocity_gain_per_s";
const INITIAL_GEAR: &str = "initial_gear";
const INITIAL_ENGAGE: &str = "initial_engage_state";
const MAP_FRAME_ID: &str = "map_frame_id";
const BASE_FRAME_ID: &str = "base_frame_id";
const ROUTE: &str = "route";
const LONGITUDINAL_STDDEV_M: &str = "longitudinal_stddev_m";
const LATERAL_STDDEV_M: &str = "lateral_stddev_m";
const YAW_STDDEV_RAD: &str = "yaw_stddev_rad";
const SPEED_STDDEV_MPS: &str = "speed_stddev_mps";
const ACCELERATION_STDDEV_MPS2: &str = "acceleration_stddev_mps2";

fn input_check(v: &ParameterValue) -> Result<(), String> {
    match v {
        ParameterValue::String(s) if s == "control" || s == "actuation" => Ok(()),
        other => Err(format!("must be `control` or `actuation`, got {other:?}")),
    }
}

fn gear_check(v: &ParameterValue) -> Result<(), String> {
    match v {
        ParameterValue::String(s) if Gear::parse(s).is_some() => Ok(()),
        other => Err(format!(
            "must be `park`, `neutral` or `drive`, got {other:?}"
        )),
    }
}

/// The adapter's node parameters (the model's are declared beside them: the maps need them).
pub fn parameters() -> Vec<NodeParam> {
    use ParameterValue::{Boolean, Double, String as Str};
    vec![
        NodeParam::new(INPUT, Str("control".into())).check(input_check),
        NodeParam::new(LOCKSTEP, Boolean(false)),
        NodeParam::new(COMMAND_TIMEOUT_S, Double(0.5)).check(checks::positive),
        NodeParam::new(TIMEOUT_BRAKE, Double(0.3)).check(checks::fraction),
        // The safari vehicle's wheelbase is not published: a typical 4x4's, assumed.
        NodeParam::new(WHEELBASE_M, Double(2.8)).check(checks::positive),
        // Steering dynamics: the planning simulator's defaults.
        NodeParam::new(STEER_TIME_CONSTANT_S, Double(0.27)).check(checks::non_negative),
        NodeParam::new(STEER_RATE_LIMIT_RADPS, Double(5.0)).check(checks::positive),
        NodeParam::new(MAX_STEER_ANGLE_RAD, Double(0.7)).check(checks::positive),
        NodeParam::new(ACCEL_FEEDBACK_KI, Double(1.0)).check(checks::non_negative),
        NodeParam::new(VELOCITY_GAIN, Double(1.0)).check(checks::non_negative),
        NodeParam::new(INITIAL_GEAR, Str("park".into())).check(gear_check),
        NodeParam::new(INITIAL_ENGAGE, Boolean(true)),
        NodeParam::new(MAP_FRAME_ID, Str("map".into())),
        NodeParam::new(BASE_FRAME_ID, Str("base_link".into())),
        NodeParam::new(ROUTE, Str(String::new())).check(crate::ros::plant::route_check),
        NodeParam::new(LONGITUDINAL_STDDEV_M, Double(0.05)).check(checks::non_negative),
        NodeParam::new(LATERAL_STDDEV_M, Double(0.01)).check(checks::non_negative),
        NodeParam::new(YAW_STDDEV_RAD, Double(0.001)).check(checks::non_negative),
        NodeParam::new(SPEED_STDDEV_MPS, Double(0.01)).check(checks::non_negative),
        NodeParam::new(ACCELERATION_STDDEV_MPS2, Double(0.05)).check(checks::non_negative),
    ]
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
    fn new(node: &mut RosNode) -> anyhow::Result<Self> {
        Ok(Self {
            tf: node.publisher(topics::TF)?,
            odometry: node.publisher(topics::KINEMATIC_STATE)?,
            acceleration: node.publisher(topics::ACCELERATION)?,
            velocity: node.publisher(topics::VELOCITY_STATUS)?,
            steering: node.publisher(topics::STEERING_STATUS)?,
            gear: node.publisher(topics::GEAR_STATUS)?,
            control_mode: node.publisher(topics::CONTROL_MODE)?,
            actuation: node.publisher(topics::ACTUATION_STATUS)?,
            battery: node.publisher(topics::BATTERY_CHARGE)?,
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

/// Publish what Autoware reads of the vehicle at `state`; returns how many publishes failed.
fn publish_state(
    out: &Outputs,
    params: &ParamHandle,
    state: &VehicleState,
    kinematics: &Kinematics,
    adapter: &Adapter,
) -> usize {
    let stamp = state.header.stamp;
    let map_frame = params.string(MAP_FRAME_ID);
    let base_frame = params.string(BASE_FRAME_ID);
    let header = |frame: &str| Header {
        stamp,
        frame_id: frame.to_string(),
    };
    let pose = kinematics.pose();
    let position = vector(&pose.translation.vector);
    let q = pose.rotation;
    let orientation = Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    };
    let yaw_sd = params.f64(YAW_STDDEV_RAD);
    let body = lateral::diagonal_covariance(
        [
            params.f64(LONGITUDINAL_STDDEV_M),
            params.f64(LATERAL_STDDEV_M),
            params.f64(LATERAL_STDDEV_M),
        ],
        [yaw_sd, yaw_sd, yaw_sd],
    );
    let pose_covariance = lateral::to_row_major(&lateral::rotate_covariance(&body, &q));
    let speed_sd = params.f64(SPEED_STDDEV_MPS);
    let twist_covariance =
        lateral::to_row_major(&lateral::diagonal_covariance([speed_sd; 3], [yaw_sd; 3]));
    let accel_sd = params.f64(ACCELERATION_STDDEV_MPS2);
    let accel_covariance =
        lateral::to_row_major(&lateral::diagonal_covariance([accel_sd; 3], [accel_sd; 3]));
    let speed = state.speed_mps;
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
                    y: speed * yaw_rate,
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
                steering_tire_angle: kinematics.steering_rad as f32,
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
                mode: if adapter.engaged {
                    control_mode::AUTONOMOUS
                } else {
                    control_mode::MANUAL
                },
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

pub async fn run(mut node: RosNode) -> anyhow::Result<()> {
    let params = node.params.clone();
    let lockstep = params.bool(LOCKSTEP);
    let use_actuation = params.string(INPUT) == "actuation";
    let route_name = params.string(ROUTE);
    let route = if route_name.is_empty() {
        None
    } else {
        Some(Route::load(std::path::Path::new(&route_name))?)
    };
    let tuning = |p: &ParamHandle| Tuning {
        command_timeout_ns: (p.f64(COMMAND_TIMEOUT_S) * 1e9).round() as u64,
        timeout_brake: p.f64(TIMEOUT_BRAKE),
        accel_feedback_ki_per_s: p.f64(ACCEL_FEEDBACK_KI),
        velocity_gain_per_s: p.f64(VELOCITY_GAIN),
    };
    let steering = |p: &ParamHandle| SteeringParams {
        wheelbase_m: p.f64(WHEELBASE_M),
        time_constant_s: p.f64(STEER_TIME_CONSTANT_S),
        rate_limit_radps: p.f64(STEER_RATE_LIMIT_RADPS),
        max_angle_rad: p.f64(MAX_STEER_ANGLE_RAD),
    };
    let build_maps = |model: &Params| PedalMaps::compute(model, model.battery.soc_initial, None);

    let states = node.subscription::<VehicleState>(plant_topics::STATE.name)?;
    let controls = node.subscription::<Control>(topics::CONTROL_CMD)?;
    let actuations = node.subscription::<ActuationCommandStamped>(topics::ACTUATION_CMD)?;
    let gears = node.subscription::<GearCommand>(topics::GEAR_CMD)?;
    let engages = node.subscription::<Engage>(topics::ENGAGE)?;
    let poses = node.subscription::<PoseWithCovarianceStamped>(topics::INITIAL_POSE)?;
    let commands = node.publisher::<DriverCommand>(topics::PLANT_COMMAND)?;
    let outputs = Outputs::new(&mut node)?;

    let mut model = params.model();
    let mut version = params.version();
    let mut maps = build_maps(&model)?;
    let initial_gear = Gear::parse(&params.string(INITIAL_GEAR)).unwrap_or(Gear::Park);
    let mut adapter = Adapter::new(tuning(&params), initial_gear, params.bool(INITIAL_ENGAGE));
    node.info(&format!(
        "{} from {}, gear {:?}, {}; feed-forward maps {} x {} up to {:.1} m/s",
        if use_actuation {
            "actuation"
        } else {
            "control"
        },
        node.topic_name(if use_actuation {
            topics::ACTUATION_CMD
        } else {
            topics::CONTROL_CMD
        }),
        adapter.gear,
        if lockstep {
            "lockstep (each state waits for the command stamped with it)"
        } else {
            "latest command"
        },
        maps.accel.pedals.len(),
        maps.accel.speeds_mps.len(),
        maps.accel.speeds_mps.last().copied().unwrap_or(0.0)
    ));

    let mut kinematics = Kinematics::default();
    // The last state taken: its stamp and distance.
    let mut previous: Option<(u64, f64)> = None;
    let mut latest: Option<VehicleState> = None;
    let mut answered: Answered<Decision> = Answered::default();
    let mut pending_stamp: Option<u64> = None;
    let (mut states_received, mut commands_sent, mut publishes_failed) = (0u64, 0u64, 0u64);
    let mut ignored_stamps = 0u64;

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
                        publishes_failed += publish_state(&outputs, &params, &state, &kinematics, &adapter) as u64;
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
                        adapter.tuning = tuning(&params);
                    }
                    if let Some((stamp0, distance0)) = previous {
                        let dt_s = ns_to_s(stamp_ns.saturating_sub(stamp0));
                        let command = adapter.last_steering_rad();
                        kinematics.step(
                            &steering(&params),
                            command,
                            state.distance_m - distance0,
                            grade_rad(&model, route.as_ref(), distance0),
                            dt_s,
                        );
                        adapter.observe(state.acceleration_mps2, state.speed_mps, dt_s);
                    } else {
                        kinematics.grade_rad = grade_rad(&model, route.as_ref(), state.distance_m);
                    }
                    previous = Some((stamp_ns, state.distance_m));
                    latest = Some(state.clone());
                }
                publishes_failed += publish_state(&outputs, &params, &state, &kinematics, &adapter) as u64;
                pending_stamp = Some(stamp_ns);
                if !lockstep {
                    arrived = Some(stamp_ns);
                }
            }
            msg = control_stream.next() => {
                let Some(Ok((control, _))) = msg else { continue };
                if use_actuation { continue }
                arrived = accept(&mut adapter, &node, latest.as_ref(), lockstep, pending_stamp, control.stamp.to_ns(), check_control(&control), topics::CONTROL_CMD, &mut ignored_stamps);
            }
            msg = actuation_stream.next() => {
                let Some(Ok((actuation, _))) = msg else { continue };
                if !use_actuation { continue }
                let stamp_ns = actuation.header.stamp.to_ns();
                arrived = accept(&mut adapter, &node, latest.as_ref(), lockstep, pending_stamp, stamp_ns, check_actuation(&actuation), topics::ACTUATION_CMD, &mut ignored_stamps);
            }
            msg = gear_stream.next() => {
                let Some(Ok((command, _))) = msg else { continue };
                let before = adapter.gear;
                match adapter.gear_command(command.command) {
                    Ok(()) if adapter.gear != before => node.info(&format!("gear {:?} -> {:?}", before, adapter.gear)),
                    Ok(()) => {}
                    Err(reason) => node.warn(&format!("{}: gear {}: {reason}", topics::GEAR_CMD, command.command)),
                }
            }
            msg = engage_stream.next() => {
                let Some(Ok((engage, _))) = msg else { continue };
                if engage.engage != adapter.engaged {
                    adapter.engaged = engage.engage;
                    node.info(if engage.engage { "engaged: Autoware's commands apply" } else { "disengaged: Autoware's commands are ignored, the vehicle stops" });
                }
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
                    _ => node.warn(&format!("{}: a pose with NaN, infinite or zero values is ignored", topics::INITIAL_POSE)),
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
         commands for another step ignored",
        adapter.bad.rejected, adapter.bad.clamped
    ));
    Ok(())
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
    what: &str,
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
