//! The ROS 2 layer (README "ROS 2 nodes"): three nodes over the model core, on `ros2-client` (pure
//! Rust, RustDDS). One module per ROS concept; the executables in `src/bin/` only call
//! [`node::main`] with a node's parameters and loop.
//!
//! - [`args`]: the `--ros-args` subset and the ROS environment variables.
//! - [`context`]: the DDS participant (loopback only, secured, when the environment asks).
//! - [`security`]: DDS Security from the `ROS_SECURITY_*` variables and `--enclave`.
//! - [`msgs`]: message structs mirroring the `.msg` definitions.
//! - [`clock`]: wall, sim-time and lockstep time.
//! - [`params`]: each node's parameter table (typed, described, ranged), validated as a whole on
//!   every change; [`param_services`]: the parameter services answered from it.
//! - [`safety`]: command validation, counting and the timeout.
//! - [`plant_topics`]: the plant I/O table: each topic the plant publishes with its type and
//!   message, and the writer sets (DDS, bag) that walk it.
//! - [`plant_bag`]: those topics and their messages written into a bag (offline runs, recorder).
//! - [`report`]: model outputs as messages.
//! - [`limits`]: battery-limit events as log lines (once per event).
//! - [`stall`]: replacing a writer that a frozen reliable subscriber has wedged.
//! - [`node`]: what every node does the same way; [`node_error`]: what stops a node, as data.
//! - [`plant`], [`driver`], [`drive_cycle`]: the nodes; [`operator`]: constant pedals and a
//!   printout of the state (a scriptable test driver).

pub mod args;
pub mod clock;
pub mod context;
pub mod drive_cycle;
pub mod driver;
pub mod limits;
// The messages, from the `ev_msgs` crate the bags use too (its `ros2` feature: publishable).
pub use ev_msgs as msgs;
pub mod node;
pub mod node_error;
pub mod operator;
pub mod param_services;
pub mod params;
pub mod plant;
pub mod plant_bag;
pub mod plant_topics;
pub mod report;
pub mod safety;
pub mod security;
pub mod stall;

pub use node_error::NodeError;
