//! The short fuzz run of the inputs `calibrate` and the Autoware adapter read (the long one is
//! `scripts/fuzz.sh` with cargo fuzz): the seeds of fuzz/seeds/ with a random slice replaced by
//! random bytes, and plain random bytes, must never panic. PROPTEST_CASES sets the cases.

use proptest::prelude::*;

/// `base` with a random slice replaced by random bytes.
fn mutated(base: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    let len = base.len();
    (
        0..len,
        0..64usize,
        prop::collection::vec(any::<u8>(), 0..64),
    )
        .prop_map(move |(at, cut, insert)| {
            let mut bytes = base.clone();
            let end = (at + cut).min(len);
            bytes.splice(at..end, insert);
            bytes
        })
}

/// Any seed of `target`, mutated.
fn seeds(target: &str) -> impl Strategy<Value = Vec<u8>> {
    let mut files: Vec<_> = std::fs::read_dir(format!("fuzz/seeds/{target}"))
        .unwrap()
        .map(|e| std::fs::read(e.unwrap().path()).unwrap())
        .collect();
    files.sort();
    prop::sample::select(files).prop_flat_map(mutated)
}

fn cases(default: u32) -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES").map_or(default, |v| {
        v.parse()
            .unwrap_or_else(|_| panic!("PROPTEST_CASES must be a whole number, got {v:?}"))
    });
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(cases(300))]

    #[test]
    fn a_mutated_measured_log_never_panics(data in prop_oneof![seeds("measured_log"), prop::collection::vec(any::<u8>(), 0..512)]) {
        ev_plant::fuzzing::measured_log(&data);
    }

    #[test]
    fn a_mutated_bag_never_panics(data in seeds("battery_bag")) {
        ev_plant::fuzzing::battery_bag(&data);
    }

    #[test]
    fn a_mutated_autoware_parameter_file_never_panics(data in prop_oneof![seeds("autoware_params"), prop::collection::vec(any::<u8>(), 0..512)]) {
        ev_plant::fuzzing::autoware_params(&data);
    }
}
