//! Determinism: the same parameters and inputs give bit-identical outputs across runs —
//! two `ev_plant simulate` processes write the same per-step CSV and JSON summary byte for byte
//! (the wall time aside), with and without the options beyond the paper and over repeated laps
//! — and a sweep writes the same files with 1, 2 and 4 worker threads. The offline runner
//! against the lockstep graph is tested over DDS (tests/python/test_ros_nodes.py, test_soak.py).

mod common {
    pub mod run;
}

use std::path::{Path, PathBuf};

use common::run::{bin, ok};

/// A 70 s cycle with two launches (as tests/sweep.rs): quick, and it binds the limits.
fn short_cycle(dir: &Path) -> PathBuf {
    let path = dir.join("short.csv");
    std::fs::write(
        &path,
        "time_s,speed_kmh\n0,0\n5,0\n20,45\n30,45\n40,0\n45,0\n55,30\n65,0\n70,0\n",
    )
    .unwrap();
    path
}

/// The JSON summary's text without its `wall_time_s` line (the only key that may differ).
fn summary_text_without_wall_time(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.contains("\"wall_time_s\""),
        "{}: no wall_time_s",
        path.display()
    );
    text.lines()
        .filter(|l| !l.trim_start().starts_with("\"wall_time_s\""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Run `simulate ARGS --csv --json` in `dir/name.*`; the two outputs.
fn simulate_into(dir: &Path, name: &str, args: &[&str]) -> (Vec<u8>, String) {
    let csv = dir.join(format!("{name}.csv"));
    let json = dir.join(format!("{name}.json"));
    ok(bin()
        .arg("simulate")
        .args(args)
        .arg("--csv")
        .arg(&csv)
        .arg("--json")
        .arg(&json)
        .arg("-q")
        .output()
        .unwrap());
    (
        std::fs::read(&csv).unwrap(),
        summary_text_without_wall_time(&json),
    )
}

#[test]
fn two_simulate_processes_write_byte_identical_traces_and_summaries() {
    let dir = tempfile::tempdir().unwrap();
    let overlay = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/params/pm_motor_30kw_loss_map.yaml"
    );
    let runs: [&[&str]; 3] = [
        &["--cycle", "wltc_class1"],
        &["--cycle", "us06", "--laps", "2", "--dt", "0.005"],
        &[
            "--cycle",
            "udds",
            "--overlay",
            overlay,
            "--set",
            "battery.model=ecm",
        ],
    ];
    for (i, args) in runs.iter().enumerate() {
        let (csv_a, json_a) = simulate_into(dir.path(), &format!("a{i}"), args);
        let (csv_b, json_b) = simulate_into(dir.path(), &format!("b{i}"), args);
        assert!(csv_a.len() > 100_000, "{args:?}: a real trace");
        assert!(csv_a == csv_b, "{args:?}: the per-step CSVs differ");
        assert_eq!(json_a, json_b, "{args:?}: the summaries differ");
    }
}

#[test]
fn sweep_output_files_are_byte_identical_with_1_2_and_4_threads() {
    let dir = tempfile::tempdir().unwrap();
    let cycle = short_cycle(dir.path());
    let files: Vec<(Vec<u8>, Vec<u8>)> = ["1", "2", "4"]
        .iter()
        .map(|threads| {
            let csv = dir.path().join(format!("sweep{threads}.csv"));
            let json = dir.path().join(format!("sweep{threads}.json"));
            ok(bin()
                .args(["sweep", "--cycle", cycle.to_str().unwrap(), "--dt", "0.05"])
                .args([
                    "--set",
                    "vehicle.gear_ratio=3:9:1",
                    "--set",
                    "vehicle.mass_kg=1200:1600:200",
                ])
                .args([
                    "--objective",
                    "min wh_per_km subject to off_cycle.time_s <= 30",
                ])
                .args(["--threads", threads, "-q", "--csv"])
                .arg(&csv)
                .arg("--json")
                .arg(&json)
                .output()
                .unwrap());
            (std::fs::read(&csv).unwrap(), std::fs::read(&json).unwrap())
        })
        .collect();
    let points = String::from_utf8_lossy(&files[0].0).lines().count() - 1;
    assert_eq!(points, 21, "7 ratios × 3 masses");
    for (i, threads) in ["2", "4"].iter().enumerate() {
        assert!(
            files[0].0 == files[i + 1].0,
            "CSV with 1 and {threads} threads differ"
        );
        assert!(
            files[0].1 == files[i + 1].1,
            "JSON with 1 and {threads} threads differ"
        );
    }
}

#[test]
fn simulate_laps_drive_the_cycle_back_to_back() {
    let dir = tempfile::tempdir().unwrap();
    let cycle = short_cycle(dir.path());
    let cycle = cycle.to_str().unwrap();
    let json = |laps: &str| {
        let path = dir.path().join(format!("laps{laps}.json"));
        ok(bin()
            .args(["simulate", "--cycle", cycle, "--laps", laps, "-q", "--json"])
            .arg(&path)
            .output()
            .unwrap());
        serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&path).unwrap()).unwrap()
    };
    let (one, three) = (json("1"), json("3"));
    assert_eq!(one["laps"], 1);
    assert_eq!(three["laps"], 3);
    assert_eq!(one["steps"], 7000);
    assert_eq!(three["steps"], 21000);
    let (d1, d3) = (
        one["distance_km"].as_f64().unwrap(),
        three["distance_km"].as_f64().unwrap(),
    );
    // Each lap starts and ends at rest: three laps drive three times as far, to rounding of
    // the driver's lag, and the battery keeps discharging across the seams.
    assert!((d3 / d1 - 3.0).abs() < 1e-3, "{d1} km vs {d3} km");
    assert!(three["soc_end"].as_f64() < one["soc_end"].as_f64());

    for (args, expected) in [
        (&["--laps", "0"][..], "--laps"),
        (&["--laps", "2", "--until-empty"][..], "cannot be used with"),
    ] {
        let out = bin()
            .args(["simulate", "--cycle", cycle])
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} accepted");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}
