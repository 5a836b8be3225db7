//! ev_plant: a converted electric vehicle as a simulated plant — the forward-approach model of
//! a converted safari vehicle (its paper; `docs/`), an offline simulator, and ROS 2 nodes around it.
//!
//! - [`model`], [`cycle`], [`route`], [`stepper`], [`batch`], [`sim`], [`config`]: the ROS-free core, from
//!   the `ev_model` crate (re-exported here).
//! - [`bag`]: rosbag2 bags (MCAP) written and read natively.
//! - [`study`]: parameter sweeps over the simulator, objectives, shards and plots.
//! - [`ros`]: the ROS 2 nodes (`vehicle_plant`, `driver_model`, `drive_cycle`).
//! - [`autoware`]: the adapter that puts the plant under an Autoware graph, with its kinematic
//!   lateral model and the pedal maps.
//! - [`trace`]: a run as time series; [`plot`] and [`report`] turn it into figures and a page.
//! - [`fuzzing`]: the fuzz targets' entry points for measured logs, bags and Autoware parameter
//!   files.
//! - [`error`]: how errors are reported (typed per area; `anyhow` only in the binaries).

pub mod autoware;
pub mod bag;
pub mod compare;
pub mod error;
pub mod fastsim;
pub mod fuzzing;
pub mod label;
pub mod nodes;
pub mod plot;
pub mod report;
pub mod ros;
pub mod study;
pub mod trace;

// Complete-or-absent output files, from the bag crate that writes its metadata that way.
pub use ev_bag::output;
// The ROS-free core, re-exported so `ev_plant::model` and friends keep their paths.
pub use ev_model::{
    batch, config, cycle, inputs, library, measured, model, route, signals, sim, stepper,
};
