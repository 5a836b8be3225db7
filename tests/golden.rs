//! Golden runs: with every option beyond the paper off, the simulator's outputs stay bit-identical to
//! the runs recorded before those options existed (the CSV of every step, hashed, and the JSON
//! summary minus its wall time).
//!
//! `EV_PLANT_UPDATE_GOLDEN=1 cargo test --test golden` rewrites the files; only do that for a
//! change that is meant to alter the default model's numbers, and say so in the commit.

use std::path::{Path, PathBuf};
use std::process::Command;

/// FNV-1a, 64 bit: a stable hash (no dependency, same on every platform and Rust version).
fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// The JSON summary's lines but `wall_time_s`. Compared as text: a parse and re-print of the
/// JSON could itself move a last digit.
fn summary_without_wall_time(json: &Path) -> String {
    std::fs::read_to_string(json)
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with("\"wall_time_s\""))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// Run `ev_plant simulate ARGS --csv --json` and compare against `tests/golden/NAME.*`.
fn assert_golden(name: &str, args: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("run.csv");
    let json = dir.path().join("run.json");
    let o = Command::new(env!("CARGO_BIN_EXE_ev_plant"))
        .arg("simulate")
        .args(args)
        .args(["--csv", csv.to_str().unwrap()])
        .args(["--json", json.to_str().unwrap(), "-q"])
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv_bytes = std::fs::read(&csv).unwrap();
    let csv_hash = format!(
        "{:016x} {} rows\n",
        fnv1a64(&csv_bytes),
        csv_bytes.iter().filter(|&&b| b == b'\n').count()
    );
    let summary_text = summary_without_wall_time(&json);

    let hash_path = golden_dir().join(format!("{name}.csv.fnv1a64"));
    let summary_path = golden_dir().join(format!("{name}.summary.txt"));
    if std::env::var_os("EV_PLANT_UPDATE_GOLDEN").is_some() {
        std::fs::write(&hash_path, &csv_hash).unwrap();
        std::fs::write(&summary_path, &summary_text).unwrap();
        return;
    }
    let expected_summary = std::fs::read_to_string(&summary_path).unwrap();
    // Without per-step output `simulate` runs its own instance of the loop (the fast one): its
    // summary must be the golden one too.
    let json_only = dir.path().join("run_no_csv.json");
    let o = Command::new(env!("CARGO_BIN_EXE_ev_plant"))
        .arg("simulate")
        .args(args)
        .args(["--json", json_only.to_str().unwrap(), "-q"])
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        summary_without_wall_time(&json_only),
        summary_text,
        "{name}: the run without --csv summarizes differently from the run with it"
    );
    // The summary first: when it differs it says where; the hash only says that.
    let differing: Vec<String> = summary_text
        .lines()
        .zip(expected_summary.lines())
        .filter(|(now, then)| now != then)
        .map(|(now, then)| format!("now {now} / golden {then}"))
        .collect();
    assert!(
        differing.is_empty() && summary_text == expected_summary,
        "{name}: summary differs from the golden run:\n{}",
        differing.join("\n")
    );
    assert_eq!(
        csv_hash,
        std::fs::read_to_string(&hash_path).unwrap(),
        "{name}: per-step CSV differs from the golden run"
    );
}

#[test]
fn wltc_class1_default_is_bit_identical_to_the_golden_run() {
    assert_golden("wltc_class1", &["--cycle", "wltc_class1"]);
}

#[test]
fn us06_on_a_constant_grade_at_5_ms_is_bit_identical_to_the_golden_run() {
    assert_golden(
        "us06_grade2_dt5ms",
        &[
            "--cycle",
            "us06",
            "--set",
            "road.grade_deg=2",
            "--dt",
            "0.005",
        ],
    );
}

#[test]
fn time_graded_user_cycle_is_bit_identical_to_the_golden_run() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hill.csv");
    std::fs::write(
        &path,
        "time_s,speed_kmh,grade_pct\n0,0,0\n20,40,5\n60,40,5\n80,30,-6\n120,30,-6\n140,0,0\n",
    )
    .unwrap();
    assert_golden("time_graded_hill", &["--cycle", path.to_str().unwrap()]);
}

#[test]
fn battery_power_limited_us06_is_bit_identical_to_the_golden_run() {
    // A weak pack (25 times the cell resistance): the battery power limit scales the torque
    // down in about half of the steps.
    assert_golden(
        "us06_battery_limited",
        &["--cycle", "us06", "--set", "battery.cell_r0_ohm=0.25"],
    );
}
