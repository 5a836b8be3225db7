//! `autoware_interface`: see [`ev_plant::autoware::node`]. Usage: `autoware_interface --help` (parameters, topics, an example) or `autoware_interface [--ros-args -p NAME:=VALUE --params-file FILE -r FROM:=TO ...]`.

use std::process::ExitCode;

use ev_plant::autoware::node;
use ev_plant::nodes;
use ev_plant::ros::node as ros_node;

fn main() -> ExitCode {
    ros_node::main(node::doc(), nodes::parameter_names, node::run)
}
