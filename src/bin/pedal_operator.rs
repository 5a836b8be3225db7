//! `pedal_operator`: see [`ev_plant::ros::operator`]. Usage: `pedal_operator --help` (parameters, topics, an example) or `pedal_operator [--ros-args -p accelerator:=0.5 -p duration_s:=10 --enclave /ev/operator ...]`.

use std::process::ExitCode;

use ev_plant::nodes;
use ev_plant::ros::{node, operator};

fn main() -> ExitCode {
    node::main(operator::doc(), nodes::parameter_names, operator::run)
}
