//! `ev_plant sweep`: points equal single runs whatever the threads, shards merge into the
//! single run, objectives answer clearly, bad ranges are refused.

mod common {
    pub mod run;
}

use common::run::{ev_plant, stderr, stdout};

use std::path::{Path, PathBuf};
use std::process::Output;

use ev_plant::config;
use ev_plant::cycle::Cycle;
use ev_plant::sim::{self, RunOptions};
use ev_plant::study::grid::{parse_axis, Grid, Shard};
use ev_plant::study::sweep::{self, SweepSpec};
use serde_json::Value;

/// A 70 s cycle with two launches: short enough for many runs, long enough to bind limits.
fn short_cycle(dir: &Path) -> PathBuf {
    let path = dir.join("short.csv");
    let mut text = String::from("time_s,speed_kmh\n");
    let profile = [
        (0, 0.0),
        (5, 0.0),
        (20, 45.0),
        (30, 45.0),
        (40, 0.0),
        (45, 0.0),
        (55, 30.0),
        (65, 0.0),
        (70, 0.0),
    ];
    for w in profile.windows(2) {
        let ((t0, v0), (t1, v1)) = (w[0], w[1]);
        for t in t0..t1 {
            let v = v0 + (v1 - v0) * f64::from(t - t0) / f64::from(t1 - t0);
            text.push_str(&format!("{t},{v}\n"));
        }
    }
    text.push_str("70,0\n");
    std::fs::write(&path, text).unwrap();
    path
}

/// `ev_plant sweep --cycle CYCLE --dt 0.05 ARGS…`.
fn sweep_on(cycle: &Path, args: &[&str]) -> Output {
    let mut all = vec!["sweep", "--cycle", cycle.to_str().unwrap(), "--dt", "0.05"];
    all.extend_from_slice(args);
    ev_plant(&all)
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn spec_for(sets: &[&str], cycle: &str, objective: Option<&str>) -> (SweepSpec, serde_yaml::Value) {
    let axes = sets
        .iter()
        .map(|s| parse_axis(s).unwrap().expect("a range"))
        .collect();
    let grid = Grid::new(axes).unwrap();
    let (tree, _) = config::load_tree(None, "vehicle_plant", &[]).unwrap();
    let spec = SweepSpec {
        params: config::EMBEDDED_SAFARI.into(),
        fixed: vec![],
        grid_points: grid.len(),
        grid,
        cycle: cycle.into(),
        dt_s: 0.02,
        until_empty: false,
        objective: objective.map(str::to_string),
    };
    (spec, tree)
}

#[test]
fn sweep_points_are_bit_identical_to_single_runs_with_one_or_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let cycle_path = short_cycle(dir.path());
    let cycle = Cycle::load(cycle_path.to_str().unwrap()).unwrap();
    let (spec, tree) = spec_for(
        &[
            "vehicle.gear_ratio=3.5:9.5:2",
            "motor.peak_power_w=30000:40000:10000",
        ],
        cycle_path.to_str().unwrap(),
        None,
    );
    let one = sweep::run(&spec, &tree, "test", &cycle, None, 1).unwrap();
    let two = sweep::run(&spec, &tree, "test", &cycle, None, 2).unwrap();
    assert_eq!(one.points, two.points);
    assert_eq!(one.points.len(), 8);
    for point in &one.points {
        let gear = point["vehicle.gear_ratio"].as_f64().unwrap();
        let power = point["motor.peak_power_w"].as_f64().unwrap();
        let params = config::load(
            None,
            "vehicle_plant",
            &[
                format!("vehicle.gear_ratio={gear}"),
                format!("motor.peak_power_w={power}"),
            ],
        )
        .unwrap();
        let options = RunOptions {
            dt_s: 0.02,
            ..RunOptions::default()
        };
        let single = sim::run(&params, &cycle, &options, |_| {}).unwrap();
        let Value::Object(single) = serde_json::to_value(&single).unwrap() else {
            panic!("summary is an object")
        };
        for (key, value) in &single {
            if key != "wall_time_s" {
                assert_eq!(&point[key], value, "{key} at {gear}:1, {power} W");
            }
        }
    }
    // The ratio matters: these are not eight copies of one run.
    let accel: Vec<f64> = one
        .points
        .iter()
        .map(|p| p["accel_0_50_s"].as_f64().unwrap())
        .collect();
    assert!(accel[0] > accel[6], "{accel:?}");
}

#[test]
fn a_sweep_point_equals_simulate_json_with_the_same_set() {
    let dir = tempfile::tempdir().unwrap();
    let cycle = short_cycle(dir.path());
    let (sweep_json, sim_json) = (dir.path().join("s.json"), dir.path().join("one.json"));
    let c = cycle.to_str().unwrap();
    let o = ev_plant(&[
        "sweep",
        "--cycle",
        c,
        "--dt",
        "0.02",
        "--set",
        "vehicle.gear_ratio=7.5:8.0:0.5",
        "--set",
        "battery.cells_parallel=100",
        "--json",
        sweep_json.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = ev_plant(&[
        "simulate",
        "--cycle",
        c,
        "--dt",
        "0.02",
        "--set",
        "battery.cells_parallel=100",
        "--set",
        "vehicle.gear_ratio=8",
        "--json",
        sim_json.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let sweep = read_json(&sweep_json);
    let point = &sweep["points"][1];
    assert_eq!(point["vehicle.gear_ratio"], serde_json::json!(8.0));
    let Value::Object(single) = read_json(&sim_json) else {
        panic!()
    };
    for (key, value) in &single {
        if key != "wall_time_s" {
            assert_eq!(&point[key], value, "{key}");
        }
    }
}

#[test]
fn shards_merged_equal_one_run_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let cycle = short_cycle(dir.path());
    let c = cycle.to_str().unwrap();
    let base = [
        "sweep",
        "--cycle",
        c,
        "--dt",
        "0.05",
        "--set",
        "vehicle.gear_ratio=3:10:1",
        "--set",
        "vehicle.mass_kg=1200:1600:400",
        "--objective",
        "min wh_per_km subject to accel_0_50_s <= 9",
        "-q",
    ];
    let whole = dir.path().join("whole.json");
    let mut args = base.to_vec();
    args.extend(["--json", whole.to_str().unwrap()]);
    let o = ev_plant(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut shards = Vec::new();
    for k in 1..=3 {
        let path = dir.path().join(format!("shard{k}.json"));
        let shard = format!("{k}/3");
        let mut args = base.to_vec();
        args.extend(["--shard", &shard, "--json", path.to_str().unwrap()]);
        let o = ev_plant(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        shards.push(path);
    }
    let merged = dir.path().join("merged.json");
    let mut args = vec!["sweep", "merge"];
    args.extend(shards.iter().rev().map(|p| p.to_str().unwrap()));
    args.extend(["--json", merged.to_str().unwrap(), "-q"]);
    let o = ev_plant(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(&whole).unwrap(),
        std::fs::read(&merged).unwrap()
    );
    assert_eq!(read_json(&whole)["points"].as_array().unwrap().len(), 16);
    assert_eq!(read_json(&whole)["best"]["satisfied"], Value::Bool(true));

    // A missing shard, or a shard given twice, is refused.
    let o = ev_plant(&[
        "sweep",
        "merge",
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("grid points are missing"),
        "{}",
        stderr(&o)
    );
    let (a, b) = (shards[0].to_str().unwrap(), shards[0].to_str().unwrap());
    let o = ev_plant(&[
        "sweep",
        "merge",
        a,
        b,
        shards[1].to_str().unwrap(),
        shards[2].to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("is in both"), "{}", stderr(&o));
}

#[test]
fn shards_partition_the_grid_in_the_library_too() {
    let dir = tempfile::tempdir().unwrap();
    let cycle_path = short_cycle(dir.path());
    let cycle = Cycle::load(cycle_path.to_str().unwrap()).unwrap();
    let (spec, tree) = spec_for(
        &["vehicle.gear_ratio=3:9:2"],
        cycle_path.to_str().unwrap(),
        None,
    );
    let whole = sweep::run(&spec, &tree, "test", &cycle, None, 2).unwrap();
    let files: Vec<(String, Value)> = (1..=2)
        .map(|k| {
            let out = sweep::run(&spec, &tree, "test", &cycle, Some(Shard { k, n: 2 }), 1).unwrap();
            (format!("{k}"), out.to_json())
        })
        .collect();
    assert_eq!(sweep::merge(&files).unwrap().to_json(), whole.to_json());
}

#[test]
fn an_unmeetable_constraint_gets_a_clear_answer_with_the_closest_point() {
    let dir = tempfile::tempdir().unwrap();
    let cycle = short_cycle(dir.path());
    let json = dir.path().join("s.json");
    let o = sweep_on(
        &cycle,
        &[
            "--set",
            "vehicle.gear_ratio=3:10:1",
            "--objective",
            "min wh_per_km subject to accel_0_50_s <= 2 and top_speed_kmh >= 20",
            "--json",
            json.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains(
            "no point satisfies accel_0_50_s <= 2 and top_speed_kmh >= 20; \
             closest: vehicle.gear_ratio = 10.0 with accel_0_50_s = 7.98"
        ),
        "{out}"
    );
    let best = &read_json(&json)["best"];
    assert_eq!(best["satisfied"], Value::Bool(false));
    assert_eq!(best["point"]["vehicle.gear_ratio"], serde_json::json!(10.0));
}

#[test]
fn a_point_the_model_refuses_is_reported_with_its_reason() {
    let dir = tempfile::tempdir().unwrap();
    let cycle = short_cycle(dir.path());
    let (json, csv) = (dir.path().join("s.json"), dir.path().join("s.csv"));
    let o = sweep_on(
        &cycle,
        &[
            "--set",
            "vehicle.transmission_efficiency=0.8:1.1:0.1",
            "--json",
            json.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let points = read_json(&json)["points"].as_array().unwrap().clone();
    assert_eq!(points.len(), 4);
    assert!(points[..3].iter().all(|p| p.get("error").is_none()));
    let error = points[3]["error"].as_str().unwrap();
    assert!(
        error.contains("vehicle.transmission_efficiency") && error.contains("(0, 1]"),
        "{error}"
    );
    assert!(
        stdout(&o).contains("1 of 4 points refused"),
        "{}",
        stdout(&o)
    );
    let csv = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(csv.lines().count(), 5);
    assert!(csv.lines().next().unwrap().ends_with(",error"));
}

#[test]
fn bad_ranges_and_unknown_keys_are_refused_before_anything_runs() {
    for (set, message) in [
        ("vehicle.gear_ratio=3:10:0", "STEP must be > 0"),
        ("vehicle.gear_ratio=10:3:1", "START (10) is above STOP (3)"),
        ("vehicle.gear_ratio=3:ten:1", "`ten` is not a finite number"),
        (
            "vehicle.gear_rati=3:10:1",
            "unknown parameter `vehicle.gear_rati` (did you mean `vehicle.gear_ratio`?)",
        ),
        ("battery.cells_parallel=60:61:0.5", "is a count"),
    ] {
        let o = ev_plant(&["sweep", "--set", set]);
        assert!(!o.status.success(), "{set} accepted");
        assert!(stderr(&o).contains(message), "{set}: {}", stderr(&o));
    }
    let o = ev_plant(&[
        "sweep",
        "--set",
        "vehicle.gear_ratio=3:4:1",
        "--objective",
        "min wh_per_kmh",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no key `wh_per_kmh`"), "{}", stderr(&o));
}

#[test]
fn plots_are_pngs_one_per_figure() {
    let dir = tempfile::tempdir().unwrap();
    let cycle = short_cycle(dir.path());
    let plots = dir.path().join("plots");
    let o = sweep_on(
        &cycle,
        &[
            "--set",
            "vehicle.gear_ratio=3:10:1",
            "--objective",
            "max range_km subject to off_cycle.time_s <= 5",
            "--plot",
            plots.to_str().unwrap(),
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for name in [
        "wh_per_km",
        "range_km",
        "accel_0_50_s",
        "top_speed_kmh",
        "off_cycle_time_s",
    ] {
        let bytes = std::fs::read(plots.join(format!("{name}.png"))).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}");
        assert!(
            bytes.len() > 5000,
            "{name}: {} bytes, nothing drawn?",
            bytes.len()
        );
    }
}

/// A 4-point gear sweep at dt 0.05 on the short cycle, checked against `check`, `extra` args.
fn checked_sweep(dir: &Path, check: &str, extra: &[&str]) -> (Output, Value) {
    let cycle = short_cycle(dir);
    let json = dir.join("checked.json");
    let mut args = vec![
        "--set",
        "vehicle.gear_ratio=6:9:1",
        "--dt-check",
        check,
        "--json",
        json.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = sweep_on(&cycle, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    (o, read_json(&json))
}

/// `ev_plant simulate --json` of the short cycle at `dt` with gear ratio 9.
fn simulate_gear_9(dir: &Path, dt: &str) -> Value {
    let json = dir.join(format!("sim_{dt}.json"));
    let o = ev_plant(&[
        "simulate",
        "--cycle",
        short_cycle(dir).to_str().unwrap(),
        "--dt",
        dt,
        "--set",
        "vehicle.gear_ratio=9",
        "--json",
        json.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    read_json(&json)
}

#[test]
fn the_dt_check_difference_is_that_of_two_simulate_runs() {
    let dir = tempfile::tempdir().unwrap();
    let (o, json) = checked_sweep(dir.path(), "0.01:2", &[]);
    let check = &json["dt_check"];
    // Two samples spread over four points: the first and the last.
    assert_eq!(check["points"], serde_json::json!([0, 3]));
    assert_eq!(check["dt_s"], serde_json::json!(0.05));
    assert_eq!(check["fine_dt_s"], serde_json::json!(0.01));
    let (coarse, fine) = (
        simulate_gear_9(dir.path(), "0.05"),
        simulate_gear_9(dir.path(), "0.01"),
    );
    let sample = &check["samples"][1];
    assert_eq!(sample["index"], serde_json::json!(3));
    for value in sample["values"].as_array().unwrap() {
        let metric = value[0].as_str().unwrap();
        assert_eq!(value[1], coarse[metric], "{metric} at dt 0.05");
        assert_eq!(value[2], fine[metric], "{metric} at dt 0.01");
    }
    let (c, f) = (
        coarse["wh_per_km"].as_f64().unwrap(),
        fine["wh_per_km"].as_f64().unwrap(),
    );
    let wh = check["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["metric"] == "wh_per_km")
        .unwrap();
    let first = &check["samples"][0]["values"][0];
    let first_rel = (first[1].as_f64().unwrap() - first[2].as_f64().unwrap()).abs()
        / first[2].as_f64().unwrap().abs();
    let rel = (c - f).abs() / f.abs();
    assert!(rel > 0.0, "the steps give the same Wh/km");
    assert_eq!(wh["max_rel"].as_f64().unwrap(), rel.max(first_rel));
    assert_eq!(wh["mean_rel"].as_f64().unwrap(), (rel + first_rel) / 2.0);
    assert!(stdout(&o).contains("dt check: dt 0.05 s against 0.01 s on 2 points (indices 0, 3)"));
    assert!(check["warning"].is_null() && check["exceeded"].is_null());
}

/// The largest relative difference of any metric the check reports.
fn max_difference(check: &Value) -> f64 {
    check["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["max_rel"].as_f64().unwrap())
        .fold(0.0, f64::max)
}

#[test]
fn the_dt_tolerance_warns_only_when_the_difference_is_above_it() {
    let dir = tempfile::tempdir().unwrap();
    let (_, json) = checked_sweep(dir.path(), "0.01:2", &[]);
    let measured = max_difference(&json["dt_check"]);
    let tight = format!("{}", measured / 2.0);
    let (o, json) = checked_sweep(dir.path(), "0.01:2", &["--dt-tolerance", &tight, "-q"]);
    let check = &json["dt_check"];
    assert_eq!(check["exceeded"], Value::Bool(true));
    let warning = check["warning"].as_str().unwrap();
    assert!(stderr(&o).contains(warning), "{}", stderr(&o));
    let worst = check["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["max_rel"].as_f64().unwrap() == measured)
        .unwrap();
    let names = format!(
        "{} at point {} (vehicle.gear_ratio = ",
        worst["metric"].as_str().unwrap(),
        worst["worst_index"]
    );
    assert!(warning.starts_with("warning: dt 0.05 s is outside --dt-tolerance"));
    assert!(warning.contains(&names), "{warning}");

    let loose = format!("{}", measured * 2.0);
    let (o, json) = checked_sweep(dir.path(), "0.01:2", &["--dt-tolerance", &loose]);
    assert_eq!(json["dt_check"]["exceeded"], Value::Bool(false));
    assert!(json["dt_check"]["warning"].is_null());
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
}

#[test]
fn a_bad_dt_check_is_refused_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let cycle = short_cycle(dir.path());
    let refused = |args: &[&str], says: &str| {
        let mut all = vec!["--set", "vehicle.gear_ratio=6:9:1"];
        all.extend_from_slice(args);
        let o = sweep_on(&cycle, &all);
        assert!(!o.status.success(), "{args:?} ran");
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    };
    refused(
        &["--dt-check", "0.05"],
        "--dt-check: the fine step 0.05 s is not smaller than the sweep's --dt 0.05 s",
    );
    refused(
        &["--dt-check", "0.1:3"],
        "the fine step 0.1 s is not smaller than the sweep's --dt 0.05 s",
    );
    refused(&["--dt-check", "0.01:0"], "--dt-check 0.01:0: N = 0");
    refused(&["--dt-check", "0.01:x"], "--dt-check 0.01:x: N is not");
    refused(&["--dt-tolerance", "0.01"], "--dt-check");
    refused(
        &["--dt-check", "0.01", "--dt-tolerance", "-1"],
        "--dt-tolerance -1: expected a fraction > 0",
    );
}

#[test]
fn shards_check_their_own_points_and_the_merge_pools_them() {
    let dir = tempfile::tempdir().unwrap();
    let cycle = short_cycle(dir.path());
    let mut files = Vec::new();
    let mut maxima = Vec::new();
    for k in 1..=2 {
        let path = dir.path().join(format!("shard{k}.json"));
        let shard = format!("{k}/2");
        let o = sweep_on(
            &cycle,
            &[
                "--set",
                "vehicle.gear_ratio=6:9:1",
                "--shard",
                &shard,
                "--dt-check",
                "0.01:1",
                "--json",
                path.to_str().unwrap(),
                "-q",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        maxima.push(max_difference(&read_json(&path)["dt_check"]));
        files.push(path);
    }
    let merged = dir.path().join("merged.json");
    let o = ev_plant(&[
        "sweep",
        "merge",
        files[0].to_str().unwrap(),
        files[1].to_str().unwrap(),
        "--json",
        merged.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let check = &read_json(&merged)["dt_check"];
    // Shard 1 has points 0 and 2, shard 2 points 1 and 3: one sample each, the first.
    assert_eq!(check["points"], serde_json::json!([0, 1]));
    assert_eq!(max_difference(check), maxima[0].max(maxima[1]));
    assert!(stdout(&o).contains("dt check: dt 0.05 s against 0.01 s on 2 points"));
}
