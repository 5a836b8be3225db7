//! Every node executable answers `--help` with its parameters, topics and an example, and exits 0
//! without starting DDS.

use std::process::Command;

use ev_plant::ros::params::ParamTable;
use ev_plant::ros::{drive_cycle, driver, node, operator, plant};

fn help(exe: &str) -> String {
    let out = Command::new(exe).arg("--help").output().unwrap();
    assert!(out.status.success(), "{exe}: {out:?}");
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn every_node_prints_its_parameters_topics_and_an_example_on_help() {
    for (exe, doc) in [
        (env!("CARGO_BIN_EXE_vehicle_plant"), plant::doc()),
        (env!("CARGO_BIN_EXE_driver_model"), driver::doc()),
        (env!("CARGO_BIN_EXE_drive_cycle"), drive_cycle::doc()),
        (env!("CARGO_BIN_EXE_pedal_operator"), operator::doc()),
    ] {
        let text = help(exe);
        assert!(text.starts_with(&format!("{}: ", doc.name)), "{text}");
        let common = node::CommonParams::table();
        for p in doc.params.iter().chain(&common) {
            let line = text
                .lines()
                .find(|l| l.trim_start().starts_with(&format!("{} ", p.name)))
                .unwrap_or_else(|| panic!("{}: no line for {}:\n{text}", doc.name, p.name));
            assert!(line.contains(p.description), "{line}");
            if !p.unit.is_empty() {
                assert!(line.contains(p.unit), "{line}");
            }
        }
        for t in &doc.topics {
            assert!(
                text.contains(t.topic.name),
                "{}: {}",
                doc.name,
                t.topic.name
            );
            assert!(
                text.contains(&t.topic.full_type()),
                "{}",
                t.topic.full_type()
            );
        }
        assert!(
            text.contains(&format!("Example:\n  {}", doc.name)),
            "{text}"
        );
        assert_eq!(
            doc.with_model,
            text.contains("every model parameter"),
            "{text}"
        );
    }
    let plant = help(env!("CARGO_BIN_EXE_vehicle_plant"));
    assert!(plant.contains("publishes  vehicle/state"), "{plant}");
    assert!(plant.contains("rate_hz"), "{plant}");
}

#[test]
fn an_unknown_argument_is_refused_with_a_pointer_to_help() {
    let out = Command::new(env!("CARGO_BIN_EXE_drive_cycle"))
        .arg("--bogus")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("unexpected argument `--bogus`") && err.contains("--help"),
        "{err}"
    );
}
