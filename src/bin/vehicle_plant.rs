//! `vehicle_plant`: see [`ev_plant::ros::plant`]. Usage: `vehicle_plant --help` (parameters, topics, an example) or `vehicle_plant [--ros-args -p NAME:=VALUE --params-file FILE -r FROM:=TO ...]`.

use std::process::ExitCode;

use ev_plant::nodes;
use ev_plant::ros::{node, plant};

fn main() -> ExitCode {
    node::main(plant::doc(), nodes::parameter_names, plant::run)
}
