//! The node executables as a set, above the modules that define them (`ros`, `autoware`): what a
//! parameter file shared by all of them may hold.

use crate::ros::params::ParamTable;

/// Every node parameter of the nodes (model parameters excluded): what a shared parameter file
/// may hold besides the model's keys and the node's own.
pub fn parameter_names() -> Vec<&'static str> {
    let mut names: Vec<&'static str> = [
        crate::ros::plant::PlantParams::table(),
        crate::ros::driver::DriverParams::table(),
        crate::ros::drive_cycle::DriveCycleParams::table(),
        crate::ros::operator::OperatorParams::table(),
        crate::autoware::node::AutowareParams::table(),
        crate::ros::node::CommonParams::table(),
    ]
    .iter()
    .flatten()
    .map(|p| p.name)
    .collect();
    names.sort_unstable();
    names.dedup();
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_nodes_parameters_are_known_to_a_shared_file() {
        let names = parameter_names();
        for name in ["rate_hz", "input_mode", "cycle", "wheelbase_m", "qos_depth"] {
            assert!(names.contains(&name), "{name} missing from {names:?}");
        }
        assert!(names.windows(2).all(|w| w[0] < w[1]), "sorted, once each");
    }
}
