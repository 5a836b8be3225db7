//! Entry points for the fuzzers of the inputs read above the model crate (fuzz/, and the tests
//! that replay their seeds and mutate them): measured logs as `calibrate` reads them, the bags
//! it reads, and the Autoware adapter's parameter files. Each takes arbitrary bytes, must never
//! panic or hang, and answers bad input with a typed error (the model crate's loaders are
//! `ev_model::fuzzing`).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use ev_calib::{Trip, TripOptions};

use crate::bag::{battery, reference};
use crate::cycle::{Cycle, CycleCursor};
use crate::measured::{cycle_from_measured, Mapping, Measured, Signal};
use crate::ros::args::ParamSource;

/// The prefix of a log line that the measured-log target reads as one `--map` (to the CSV
/// reader it is a comment), so that the fuzzer mutates the mappings with the table.
pub const MAP_LINE: &str = "#map ";

/// Between the two parts of a bag input: `metadata.yaml` before it, the MCAP file after.
pub const BAG_SEPARATOR: &[u8] = b"\n--- mcap ---\n";

/// The bag input's topics: what the metadata of an input without [`BAG_SEPARATOR`] lists.
pub const BAG_BATTERY_TOPIC: &str = "/battery/state";
/// The plant's Float64 speed topic (README "ROS 2 nodes").
pub const BAG_SPEED_TOPIC: &str = "/vehicle/speed";

/// A fresh directory under the system's temporary one, removed when dropped (the inputs are
/// files: a bag is a directory, a parameter file a path).
struct ScratchDir(PathBuf);

impl ScratchDir {
    fn new() -> Self {
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let name = format!(
            "ev_plant-fuzz-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        );
        let dir = std::env::temp_dir().join(name);
        std::fs::create_dir_all(&dir).expect("a temporary directory");
        Self(dir)
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// An accepted cycle must be sampled to finite, non-negative speeds and finite grades.
fn sample_across(cycle: &Cycle) {
    let mut cursor = CycleCursor::default();
    let (start, duration) = (cycle.start_s(), cycle.duration_s());
    assert!(
        duration.is_finite() && duration > 0.0,
        "duration {duration}"
    );
    for k in 0..=16 {
        let (v, g) = cursor.sample(cycle, start + duration * f64::from(k) / 16.0);
        assert!(v.is_finite() && v >= 0.0 && g.is_finite(), "sample {v} {g}");
    }
}

/// What an accepted measured log must be: strictly increasing finite times from 0, every
/// signal one value per sample; and what `calibrate` makes of it (a trip, a replay cycle).
fn check_measured(measured: &Measured) {
    let t = &measured.time_s;
    assert!(
        t.len() >= 2 && t[0] == 0.0,
        "{} samples from {:?}",
        t.len(),
        t.first()
    );
    assert!(
        t.windows(2).all(|w| w[1] > w[0] && w[1].is_finite()),
        "times"
    );
    for (signal, values) in &measured.signals {
        assert_eq!(values.len(), t.len(), "{}", signal.name());
    }
    for skip_missing in [false, true] {
        let options = TripOptions {
            skip_missing,
            route: None,
        };
        if let Ok(trip) = Trip::from_measured(measured, &options) {
            sample_across(&trip.cycle);
            assert_eq!(trip.sample_time_s.len(), trip.quantities[0].values.len());
        }
    }
    if let Ok(cycle) = cycle_from_measured(measured) {
        sample_across(&cycle);
    }
    let _ = measured.get(Signal::VehicleSpeed);
}

/// A measured-log CSV's bytes through `calibrate`'s reader, with the `--map`s its
/// [`MAP_LINE`] lines give; true if the reader accepted the log.
pub fn measured_log(data: &[u8]) -> bool {
    let Ok(text) = std::str::from_utf8(data) else {
        return false;
    };
    let maps: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix(MAP_LINE))
        .collect();
    let Ok(mappings) = Mapping::parse_all(&maps) else {
        return false;
    };
    match Measured::parse_csv(text, "fuzz.csv", &mappings) {
        Ok(measured) => {
            check_measured(&measured);
            true
        }
        Err(_) => false,
    }
}

/// The metadata of a bag input without its own: one MCAP file and the two topics
/// `calibrate --battery-topic … --speed-topic …` reads.
fn default_metadata() -> String {
    format!(
        "rosbag2_bagfile_information:
  version: 8
  storage_identifier: mcap
  duration:
    nanoseconds: 0
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 0
  topics_with_message_count:
  - topic_metadata:
      name: {BAG_BATTERY_TOPIC}
      type: sensor_msgs/msg/BatteryState
      serialization_format: cdr
      offered_qos_profiles: ''
    message_count: 0
  - topic_metadata:
      name: {BAG_SPEED_TOPIC}
      type: std_msgs/msg/Float64
      serialization_format: cdr
      offered_qos_profiles: ''
    message_count: 0
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - fuzz_0.mcap
  files:
  - path: fuzz_0.mcap
    starting_time:
      nanoseconds_since_epoch: 0
    duration:
      nanoseconds: 0
    message_count: 0
"
    )
}

/// A bag's bytes (`metadata.yaml`, [`BAG_SEPARATOR`], the MCAP file; or the MCAP file alone
/// under [`default_metadata`]) laid out as a bag directory in `dir`, then read as `calibrate`
/// reads a bag (the battery and speed topics as a measured log) and as `--reference-bag`
/// reads one (the speed topic as a cycle). True if some pair of topics read as a measured log.
pub fn battery_bag_in(dir: &Path, data: &[u8]) -> bool {
    let (metadata, mcap) = match data
        .windows(BAG_SEPARATOR.len())
        .position(|w| w == BAG_SEPARATOR)
    {
        Some(at) => (data[..at].to_vec(), &data[at + BAG_SEPARATOR.len()..]),
        None => (default_metadata().into_bytes(), data),
    };
    std::fs::write(dir.join("metadata.yaml"), metadata).expect("a temporary directory");
    // The file the default metadata lists; a fuzzed metadata may list others (absent: an error).
    std::fs::write(dir.join("fuzz_0.mcap"), mcap).expect("a temporary directory");
    let mut accepted = false;
    for (battery_topic, speed_topic) in [
        (BAG_BATTERY_TOPIC, BAG_SPEED_TOPIC),
        ("battery/state", "odom"),
        ("battery/state", "vehicle/state"),
    ] {
        if let Ok(measured) = battery::measured_from_battery_bag(dir, battery_topic, speed_topic) {
            check_measured(&measured);
            accepted = true;
        }
    }
    if let Ok(cycle) = reference::load_cycle(dir, None) {
        sample_across(&cycle);
    }
    accepted
}

/// [`battery_bag_in`] in a fresh temporary directory.
pub fn battery_bag(data: &[u8]) -> bool {
    battery_bag_in(&ScratchDir::new().0, data)
}

/// An Autoware adapter parameter file's bytes as `--ros-args --params-file` gives it, then
/// what the adapter derives from the parameters at start (vehicle model, tuning, pedal maps);
/// true if the adapter would start with them.
pub fn autoware_params(data: &[u8]) -> bool {
    let dir = ScratchDir::new();
    let path = dir.0.join("fuzz.param.yaml");
    std::fs::write(&path, data).expect("a temporary directory");
    let Ok(params) = crate::autoware::node::resolve_parameters(&[ParamSource::File(path)]) else {
        return false;
    };
    match crate::autoware::node::startup_configuration(&params) {
        Ok((_, _, maps)) => {
            // The maps' inversion must answer any demand with a pedal in range.
            for demand_mps2 in [-20.0, -1.0, 0.0, 0.5, 20.0] {
                let pedals = maps.pedals_for(demand_mps2, 5.0);
                assert!(
                    (0.0..=1.0).contains(&pedals.accelerator)
                        && (0.0..=1.0).contains(&pedals.brake),
                    "{demand_mps2} m/s²: {pedals:?}"
                );
            }
            true
        }
        Err(_) => false,
    }
}
