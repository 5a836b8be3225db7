//! `driver_model`: see [`ev_plant::ros::driver`]. Usage: `driver_model --help` (parameters, topics, an example) or `driver_model [--ros-args -p NAME:=VALUE --params-file FILE -r FROM:=TO ...]`.

use std::process::ExitCode;

use ev_plant::nodes;
use ev_plant::ros::{driver, node};

fn main() -> ExitCode {
    node::main(driver::doc(), nodes::parameter_names, driver::run)
}
