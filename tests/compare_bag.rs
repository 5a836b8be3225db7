//! `ev_plant compare --measured BAG`: a recorded drive (a bag's vehicle/state) as measured data.

mod common {
    pub mod run;
}

use common::run::ev_plant;

fn compare_bag(record_overrides: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("drive");
    let mut args = vec![
        "simulate",
        "--cycle",
        "wltc_class1",
        "--until",
        "300",
        "--bag",
        bag.to_str().unwrap(),
    ];
    args.extend(["--bag-rate-hz", "10", "-q"]);
    for o in record_overrides {
        args.extend(["--set", o]);
    }
    let o = ev_plant(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json = dir.path().join("cmp.json");
    let o = ev_plant(&[
        "compare",
        "--measured",
        bag.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
}

fn signal<'a>(c: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    c["signals"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["signal"] == name)
        .unwrap_or_else(|| panic!("{name}"))
}

#[test]
fn a_bag_of_the_model_compares_close_to_itself() {
    let c = compare_bag(&[]);
    assert_eq!(signal(&c, "vehicle_speed")["samples"], 3001);
    assert!(signal(&c, "vehicle_speed")["rmse"].as_f64().unwrap() < 1.0);
    let error_pct = c["consumption"]["error_pct"].as_f64().unwrap();
    assert!(error_pct.abs() < 2.0, "{error_pct} %");
}

#[test]
fn a_bag_recorded_with_another_gear_ratio_shows_it() {
    let c = compare_bag(&["vehicle.gear_ratio=3.0"]);
    let implied = c["gear_ratio"]["measured"].as_f64().unwrap();
    assert!((implied - 3.0).abs() < 0.05, "implied gear ratio {implied}");
}

#[test]
fn a_bag_without_vehicle_state_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = ev_plant(&["compare", "--measured", dir.path().to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
}
