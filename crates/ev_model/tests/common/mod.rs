//! Helpers the model's integration tests share: the safari vehicle with overrides, loaded or
//! refused as `--set` gives them.

use ev_model::config;
use ev_model::model::Params;

/// The safari vehicle with `overrides` (`key=value`) applied; panics if refused.
pub fn with(overrides: &[&str]) -> Params {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    config::load(None, "vehicle_plant", &overrides).expect("valid overrides")
}

/// The key and the message of the refusal of `overrides`; panics if they load.
pub fn refusal(overrides: &[&str]) -> (Option<String>, String) {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let e = config::load(None, "vehicle_plant", &overrides).expect_err("refused");
    (e.key.clone(), e.to_string())
}
