//! `drive_cycle`: see [`ev_plant::ros::drive_cycle`]. Usage: `drive_cycle --help` (parameters, topics, an example) or `drive_cycle [--ros-args -p NAME:=VALUE --params-file FILE -r FROM:=TO ...]`.

use std::process::ExitCode;

use ev_plant::nodes;
use ev_plant::ros::{drive_cycle, node};

fn main() -> ExitCode {
    node::main(drive_cycle::doc(), nodes::parameter_names, drive_cycle::run)
}
