//! The vehicle library: parameter files embedded in the model, each reachable by name wherever
//! a parameter file is taken (`--params leaf_2016_30kwh`, a node's `--params-file`, the FMU
//! export, Python's `Params.from_yaml`). `params/vehicles/` holds the imported production BEVs;
//! each file names its source and licence (README, "Vehicle library").

/// One library vehicle: its name and the parameter file's text.
#[derive(Debug, Clone, Copy)]
pub struct Vehicle {
    pub name: &'static str,
    /// The file in the repository, for messages.
    pub path: &'static str,
    pub text: &'static str,
}

macro_rules! vehicle {
    ($name:literal, $path:literal) => {
        Vehicle {
            name: $name,
            path: $path,
            text: include_str!(concat!("../", $path)),
        }
    };
}

/// Every library vehicle, in the order `ev_plant label --help` and the README list them.
pub const VEHICLES: &[Vehicle] = &[
    vehicle!("safari", "params/safari.yaml"),
    vehicle!("safari_as_built", "params/safari_as_built.yaml"),
    // FASTSim 3.1.0's bundled BEVs.
    vehicle!("leaf_2016_30kwh", "params/vehicles/leaf_2016_30kwh.yaml"),
    vehicle!("bolt_2020", "params/vehicles/bolt_2020.yaml"),
    // bolt_2020 with FASTSim's cabin, HVAC and pack thermal model (benches/fastsim_thermal.py).
    vehicle!(
        "bolt_2020_thermal",
        "params/vehicles/bolt_2020_thermal.yaml"
    ),
    vehicle!("model3_rwd_2022", "params/vehicles/model3_rwd_2022.yaml"),
    vehicle!("zoe_ze50_2022", "params/vehicles/zoe_ze50_2022.yaml"),
    // FASTSim 2.1.5's database BEVs with EPA label values.
    vehicle!("bolt_2017", "params/vehicles/bolt_2017.yaml"),
    vehicle!("spark_ev_2016", "params/vehicles/spark_ev_2016.yaml"),
    vehicle!("leaf_2016_24kwh", "params/vehicles/leaf_2016_24kwh.yaml"),
    vehicle!(
        "leaf_2016_30kwh_vehdb",
        "params/vehicles/leaf_2016_30kwh_vehdb.yaml"
    ),
    vehicle!("imiev_2016", "params/vehicles/imiev_2016.yaml"),
    vehicle!("model_s60_2016", "params/vehicles/model_s60_2016.yaml"),
];

/// The library vehicle called `name`.
pub fn find(name: &str) -> Option<&'static Vehicle> {
    VEHICLES.iter().find(|v| v.name == name)
}

/// The library's names, comma-separated, for an error that lists them.
pub fn names() -> String {
    VEHICLES
        .iter()
        .map(|v| v.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Could `text` be meant as a library name rather than a path (no directory, no extension)?
pub fn looks_like_name(text: &str) -> bool {
    !text.is_empty() && !text.contains(['/', '\\', '.'])
}
