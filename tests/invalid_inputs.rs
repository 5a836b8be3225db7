//! A corpus of invalid parameter files and cycle CSVs (tests/invalid/), each with the exact error
//! it must give in `<file>.expected`. Run with `UPDATE_EXPECTED=1` to rewrite the expectations
//! after an intended change of wording — then read the diff.

use std::path::{Path, PathBuf};

use ev_plant::config;
use ev_plant::cycle::Cycle;

fn corpus(dir: &str, ext: &str) -> Vec<PathBuf> {
    // Relative paths: the messages name the file as the user gave it.
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    assert!(files.len() >= 10, "corpus {dir} has {} files", files.len());
    files
}

fn check(file: &Path, message: String, mismatches: &mut Vec<String>) {
    let expected_path = PathBuf::from(format!("{}.expected", file.display()));
    if std::env::var_os("UPDATE_EXPECTED").is_some() {
        std::fs::write(&expected_path, format!("{message}\n")).unwrap();
        return;
    }
    let expected = std::fs::read_to_string(&expected_path).unwrap_or_else(|_| {
        panic!(
            "{} is missing (UPDATE_EXPECTED=1 writes it)",
            expected_path.display()
        )
    });
    if expected.trim_end() != message {
        mismatches.push(format!(
            "{}:\n  expected: {}\n  got:      {message}",
            file.display(),
            expected.trim_end()
        ));
    }
    // Every message names the file it is about.
    assert!(message.contains(&file.display().to_string()), "{message}");
}

#[test]
fn invalid_parameter_files_give_their_exact_errors() {
    let mut mismatches = Vec::new();
    for file in corpus("tests/invalid/params", "yaml") {
        let err =
            config::load(Some(&file), "vehicle_plant", &[]).expect_err(&file.display().to_string());
        check(&file, err.to_string(), &mut mismatches);
    }
    assert!(mismatches.is_empty(), "{}", mismatches.join("\n"));
}

#[test]
fn invalid_cycle_files_give_their_exact_errors() {
    let mut mismatches = Vec::new();
    for file in corpus("tests/invalid/cycles", "csv") {
        let err = Cycle::load(file.to_str().unwrap()).expect_err(&file.display().to_string());
        check(&file, err.to_string(), &mut mismatches);
    }
    assert!(mismatches.is_empty(), "{}", mismatches.join("\n"));
}

#[test]
fn fuzz_entry_points_accept_the_whole_corpus_without_panicking() {
    let mut seen = 0;
    for dir in [
        "tests/invalid/params",
        "tests/invalid/cycles",
        "params",
        "cycles",
        "fuzz/corpus/params_file",
        "fuzz/corpus/cycle_csv",
    ] {
        let Ok(entries) = std::fs::read_dir(dir) else {
            continue;
        };
        for entry in entries {
            let path = entry.unwrap().path();
            if !path.is_file() {
                continue;
            }
            let data = std::fs::read(&path).unwrap();
            ev_model::fuzzing::params_file(&data);
            ev_model::fuzzing::cycle_csv(&data);
            seen += 1;
        }
    }
    assert!(seen > 40, "{seen} files");
}

/// The seeds of the fuzz targets above the model crate (fuzz/seeds/TARGET/, and a cargo fuzz
/// run's corpus in fuzz/corpus/TARGET/ when there is one) with their entry points.
type FuzzEntry = fn(&[u8]) -> bool;

const SEEDED_TARGETS: [(&str, FuzzEntry); 3] = [
    ("measured_log", ev_plant::fuzzing::measured_log),
    ("battery_bag", ev_plant::fuzzing::battery_bag),
    ("autoware_params", ev_plant::fuzzing::autoware_params),
];

fn files_in(dir: &str) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

#[test]
fn the_calibrate_and_autoware_fuzz_targets_take_their_seeds_and_every_other_input() {
    let mut seeds = Vec::new();
    for (target, _) in SEEDED_TARGETS {
        let own = files_in(&format!("fuzz/seeds/{target}"));
        assert!(own.len() >= 2, "fuzz/seeds/{target}: {} seeds", own.len());
        seeds.extend(own);
        seeds.extend(files_in(&format!("fuzz/corpus/{target}")));
    }
    // Every input through every target (a bag's bytes as a log, a log as a parameter file…):
    // none may panic, and each target accepts its own `ok_` seeds, so they stay useful.
    for path in &seeds {
        let data = std::fs::read(path).unwrap();
        for (target, entry) in SEEDED_TARGETS {
            let accepted = entry(&data);
            let own_ok = path.starts_with(format!("fuzz/seeds/{target}"))
                && path
                    .file_name()
                    .unwrap()
                    .to_str()
                    .unwrap()
                    .starts_with("ok_");
            assert!(
                accepted || !own_ok,
                "{target} refuses its seed {}",
                path.display()
            );
        }
    }
}
