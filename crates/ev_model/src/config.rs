//! Parameter files: the ROS 2 parameter-file shape (`<node>: ros__parameters: {...}`) read into
//! the typed [`Params`], with `--set KEY=VALUE` overrides and errors that name the file, the key
//! and the reason.

use std::fmt;
use std::path::Path;

use serde_yaml::{Mapping, Value};

use crate::model::{ParamProblem, Params};
use crate::{catalog, library};

/// The hint for an unknown key: the known key nearest to it, and every key of a group.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KeyHint {
    pub nearest: String,
    /// The group the unknown key names when it exists, else the nearest key's.
    pub group: String,
    /// The group's keys, relative to it (`mass_kg` in `vehicle`).
    pub members: Vec<String>,
}

/// Where a parameter set came from, for error messages.
pub const EMBEDDED_SAFARI: &str = "<embedded params/safari.yaml>";

/// A parameter set that cannot be used.
#[derive(Debug)]
pub struct ConfigError {
    /// File (or `override`, or the embedded default) the value came from.
    pub source: String,
    /// Dotted key path, when one key is at fault.
    pub key: Option<String>,
    pub reason: ConfigProblem,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.key {
            Some(key) => write!(f, "{}: key `{}`: {}", self.source, key, self.reason),
            None => write!(f, "{}: {}", self.source, self.reason),
        }
    }
}

impl std::error::Error for ConfigError {}

/// What is wrong with a parameter file, a `--set` or one value in them. Messages from another
/// library (the YAML reader, the file system) are that library's error, kept whole.
#[derive(Debug, thiserror::Error)]
pub enum ConfigProblem {
    #[error("cannot read: {0}")]
    CannotRead(std::io::Error),
    /// A bare name (no directory, no extension) that is neither a file nor a library vehicle.
    #[error("no such file, and not a library vehicle (the library: {library})")]
    NotFileNorVehicle { library: String },
    #[error("not valid YAML: {0}")]
    NotYaml(serde_yaml::Error),
    #[error("expected a mapping of node names to `ros__parameters`")]
    NotNodeMapping,
    #[error("node names must be strings")]
    NodeNameNotString,
    #[error("has no `ros__parameters` mapping")]
    NoRosParameters,
    #[error("no `/**:` or `{node}:` section with ros__parameters")]
    NoNodeSection { node: String },
    #[error("a key is a dotted path such as vehicle.gear_ratio")]
    NotDottedPath,
    /// A key path through a value that is not a mapping.
    #[error("`{group}` is not a group")]
    NotAGroup { group: String },
    #[error("`{text}` is not KEY=VALUE")]
    NotAssignment { text: String },
    #[error("`{value}` is not a value: {error}")]
    NotAValue {
        value: String,
        error: serde_yaml::Error,
    },
    #[error("missing (every parameter is required)")]
    Missing,
    /// The typed parameters refuse the value's shape (a string for a number, an unknown key).
    #[error("{0}")]
    Refused(serde_yaml::Error),
    /// The value has the right shape but no vehicle can have it.
    #[error(transparent)]
    Param(#[from] ParamProblem),
    /// A derived key (see [`DERIVED_KEYS`]) needs this key in the parameters.
    #[error("needs `{key}` in the parameters")]
    NeedsKey { key: &'static str },
    #[error("needs `{key}` to be a number")]
    NeedsNumber { key: &'static str },
    #[error("needs the list {key}")]
    NeedsList { key: &'static str },
    #[error("{key} holds a non-number")]
    NonNumberInList { key: &'static str },
    #[error("{key} must end in a number")]
    ListEndNotNumber { key: &'static str },
    #[error("must be a whole number >= 1, got {}", value_text(.got))]
    NotWholeNumber { got: Box<Value> },
    #[error("must be a number > 0, got {}", value_text(.got))]
    NotPositiveNumber { got: Box<Value> },
    /// `motor.peak_power_w` so low that the envelope would be flat past its last speed.
    #[error(
        "{power_w} W at {max_nm} N·m has its base speed at {base_rpm:.0} rpm, \
         not below the table's last {max_rpm} rpm"
    )]
    BaseSpeedTooHigh {
        power_w: f64,
        max_nm: f64,
        base_rpm: f64,
        max_rpm: f64,
    },
    /// A key no parameter set has, with the nearest known one and its group's keys.
    #[error(
        "unknown parameter `{key}` (did you mean `{}`?); `{}` has: {}",
        .hint.nearest,
        .hint.group,
        .hint.members.join(", ")
    )]
    UnknownKey { key: String, hint: Box<KeyHint> },
    #[error("`{key}` is a group, not a parameter")]
    GroupNotParameter { key: String },
    /// A key in a node's section that neither the model nor the node has.
    #[error("not a parameter of {node}")]
    NotAParameterOf { node: String },
    #[error("must be true or false")]
    NotBoolean,
    /// A node parameter (not a model key) the ROS layer on top refuses, with its own error.
    #[error("{0}")]
    NodeParameter(#[source] Box<dyn std::error::Error + Send + Sync>),
}

fn error(source: &str, key: Option<String>, reason: ConfigProblem) -> ConfigError {
    ConfigError {
        source: source.to_string(),
        key,
        reason,
    }
}

/// The `ros__parameters` tree that applies to `node_name`: the `/**` wildcard entry overlaid by
/// the node's own entry (`name` or `/name`), as ROS 2 merges them.
pub fn node_parameters(text: &str, source: &str, node_name: &str) -> Result<Value, ConfigError> {
    let doc: Value =
        serde_yaml::from_str(text).map_err(|e| error(source, None, ConfigProblem::NotYaml(e)))?;
    let Value::Mapping(nodes) = doc else {
        return Err(error(source, None, ConfigProblem::NotNodeMapping));
    };
    let wanted = [
        "/**".to_string(),
        node_name.to_string(),
        format!("/{node_name}"),
    ];
    let mut merged = Value::Mapping(Mapping::new());
    let mut found = false;
    for (name, entry) in &nodes {
        let Some(name) = name.as_str() else {
            return Err(error(source, None, ConfigProblem::NodeNameNotString));
        };
        if !wanted.iter().any(|w| w == name) && nodes.len() > 1 {
            continue; // another node's section
        }
        let params = entry.get("ros__parameters").ok_or_else(|| {
            error(
                source,
                Some(name.to_string()),
                ConfigProblem::NoRosParameters,
            )
        })?;
        merge(&mut merged, params);
        found = true;
    }
    if !found {
        return Err(error(
            source,
            None,
            ConfigProblem::NoNodeSection {
                node: node_name.to_string(),
            },
        ));
    }
    Ok(merged)
}

/// Overlay `top` onto `base`, mapping by mapping.
fn merge(base: &mut Value, top: &Value) {
    match (base, top) {
        (Value::Mapping(b), Value::Mapping(t)) => {
            for (k, v) in t {
                match b.get_mut(k) {
                    Some(existing) => merge(existing, v),
                    None => {
                        b.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        (b, t) => *b = t.clone(),
    }
}

/// The value at a dotted key (`vehicle.gear_ratio`) of a parameter tree: the one walk down the
/// tree's groups that every reader of a dotted key shares (an entry's index is the caller's).
pub fn value_at<'t>(tree: &'t Value, key: &str) -> Option<&'t Value> {
    key.split('.').try_fold(tree, |node, part| node.get(part))
}

/// [`value_at`] to change the value in place.
pub fn value_at_mut<'t>(tree: &'t mut Value, key: &str) -> Option<&'t mut Value> {
    key.split('.')
        .try_fold(tree, |node, part| node.get_mut(part))
}

/// Set a dotted key (`vehicle.gear_ratio`) in a parameter tree to a YAML value.
pub fn set_key(tree: &mut Value, key: &str, value: Value) -> Result<(), ConfigProblem> {
    let mut node = tree;
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(ConfigProblem::NotDottedPath);
    }
    for (i, part) in parts.iter().enumerate() {
        let Value::Mapping(map) = node else {
            return Err(ConfigProblem::NotAGroup {
                group: parts[..i].join("."),
            });
        };
        let k = Value::String((*part).to_string());
        if i + 1 == parts.len() {
            map.insert(k, value);
            return Ok(());
        }
        node = map
            .entry(k)
            .or_insert_with(|| Value::Mapping(Mapping::new()));
    }
    unreachable!("split yields at least one part")
}

/// Parse `KEY=VALUE` (the value as YAML, so `8`, `0.5`, `[0, 100]` all work).
pub fn parse_assignment(text: &str) -> Result<(String, Value), ConfigProblem> {
    let (key, value) = text
        .split_once('=')
        .ok_or_else(|| ConfigProblem::NotAssignment {
            text: text.to_string(),
        })?;
    let value: Value = serde_yaml::from_str(value).map_err(|error| ConfigProblem::NotAValue {
        value: value.to_string(),
        error,
    })?;
    Ok((key.trim().to_string(), value))
}

/// Turn a parameter tree into validated [`Params`].
pub fn params_from_tree(tree: Value, source: &str) -> Result<Params, ConfigError> {
    let params = typed(tree, source)?;
    params
        .validate()
        .map_err(|e| error(source, Some(e.key), e.problem.into()))?;
    Ok(params)
}

/// Does every key of the tree have its type (a number where a number belongs, no key missing or
/// unknown)? Values are not validated: a sweep's base may be completed by its axes.
pub fn check_types(tree: &Value, source: &str) -> Result<(), ConfigError> {
    typed(tree.clone(), source).map(drop)
}

/// The tree as typed [`Params`], not yet validated.
fn typed(tree: Value, source: &str) -> Result<Params, ConfigError> {
    serde_path_to_error::deserialize(tree).map_err(|e| {
        let path = e.path().to_string();
        let refusal = e.into_inner();
        let reason = refusal.to_string();
        // serde names a missing field in its message and the group in the path: put the whole
        // key in the key.
        if let Some(field) = reason
            .strip_prefix("missing field `")
            .and_then(|r| r.strip_suffix('`'))
        {
            let key = if path == "." {
                field.to_string()
            } else {
                format!("{path}.{field}")
            };
            return error(source, Some(key), ConfigProblem::Missing);
        }
        let key = (path != ".").then_some(path);
        error(source, key, ConfigProblem::Refused(refusal))
    })
}

/// Load parameters for `node_name`: the file (or the embedded safari vehicle), then each
/// `KEY=VALUE` override in order.
pub fn load(
    file: Option<&Path>,
    node_name: &str,
    overrides: &[String],
) -> Result<Params, ConfigError> {
    load_layered(file, &[], node_name, overrides)
}

/// A parameter file's text and its source for error messages (the path as given). A name
/// that is not a file, has no directory and no extension is a library vehicle
/// ([`crate::library`]); an unknown one is refused with the library's names.
pub fn read(path: &Path) -> Result<(String, String), ConfigError> {
    let source = path.display().to_string();
    let as_name = path.to_str().filter(|p| library::looks_like_name(p));
    if let Some(name) = as_name.filter(|_| !path.exists()) {
        return match library::find(name) {
            Some(vehicle) => Ok((
                vehicle.text.to_string(),
                format!("{name} (library: {})", vehicle.path),
            )),
            None => Err(error(
                &source,
                None,
                ConfigProblem::NotFileNorVehicle {
                    library: library::names(),
                },
            )),
        };
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| error(&source, None, ConfigProblem::CannotRead(e)))?;
    Ok((text, source))
}

/// Does the tree hold the dotted key (cell indices such as `[3][5]` ignored)?
fn tree_has_key(tree: &Value, key: &str) -> bool {
    value_at(tree, key.split('[').next().unwrap_or(key)).is_some()
}

/// A parameter tree before validation, with where its parts came from.
struct LayeredTree {
    tree: Value,
    source: String,
    /// Each overlay file and the tree it contributed, in order.
    layers: Vec<(String, Value)>,
    /// Keys set by `--set`.
    set_keys: Vec<String>,
}

fn build_tree(
    file: Option<&Path>,
    overlays: &[&Path],
    node_name: &str,
    overrides: &[String],
) -> Result<LayeredTree, ConfigError> {
    let (text, source) = match file {
        Some(path) => read(path)?,
        None => (Params::SAFARI_YAML.to_string(), EMBEDDED_SAFARI.to_string()),
    };
    build_tree_text(&text, source, overlays, node_name, overrides)
}

fn build_tree_text(
    text: &str,
    source: String,
    overlays: &[&Path],
    node_name: &str,
    overrides: &[String],
) -> Result<LayeredTree, ConfigError> {
    let mut tree = node_parameters(text, &source, node_name)?;
    let mut layers = Vec::new();
    let mut source = source;
    for path in overlays {
        let (text, overlay_source) = read(path)?;
        source = format!("{source} + {overlay_source}");
        let layer = node_parameters(&text, &overlay_source, node_name)?;
        merge(&mut tree, &layer);
        layers.push((overlay_source, layer));
    }
    let mut set_keys = Vec::new();
    for assignment in overrides {
        let (key, value) =
            parse_assignment(assignment).map_err(|reason| error("override", None, reason))?;
        check_key(&tree, &key).map_err(|reason| error("override", Some(key.clone()), reason))?;
        apply_override(&mut tree, &key, value)
            .map_err(|reason| error("override", Some(key.clone()), reason))?;
        set_keys.push(key);
    }
    if !overrides.is_empty() {
        source = format!("{source} with overrides {}", overrides.join(", "));
    }
    Ok(LayeredTree {
        tree,
        source,
        layers,
        set_keys,
    })
}

/// [`load`] with partial parameter files laid over the first, in order, as ROS 2 merges several
/// `--params-file`s (e.g. a vehicle, then an efficiency map). An error about a key names the
/// last file that set it.
pub fn load_layered(
    file: Option<&Path>,
    overlays: &[&Path],
    node_name: &str,
    overrides: &[String],
) -> Result<Params, ConfigError> {
    let LayeredTree {
        tree,
        source,
        layers,
        set_keys,
    } = build_tree(file, overlays, node_name, overrides)?;
    params_from_tree(tree, &source).map_err(|mut e| {
        if let Some(key) = &e.key {
            let from_set = set_keys.iter().any(|k| key.starts_with(k.as_str()));
            if let (false, Some((file, _))) = (
                from_set,
                layers
                    .iter()
                    .rev()
                    .find(|(_, layer)| tree_has_key(layer, key)),
            ) {
                e.source = file.clone();
            }
        }
        e
    })
}

/// The parameter tree [`load`] validates, and its source for error messages: for callers (a
/// sweep) that apply more overrides to one base before validating each variant.
pub fn load_tree(
    file: Option<&Path>,
    node_name: &str,
    overrides: &[String],
) -> Result<(Value, String), ConfigError> {
    let t = build_tree(file, &[], node_name, overrides)?;
    Ok((t.tree, t.source))
}

/// [`load_tree`] of a parameter file's text (`source` names it in errors): for callers that
/// hold the text rather than a path (the Python package's `Params.from_dict`).
pub fn load_tree_text(
    text: &str,
    source: &str,
    node_name: &str,
    overrides: &[String],
) -> Result<(Value, String), ConfigError> {
    let t = build_tree_text(text, source.to_string(), &[], node_name, overrides)?;
    Ok((t.tree, t.source))
}

/// A parameter file's text with partial files laid over it, in order, as `--overlay` lays them
/// (README "Beyond the paper"): the merged parameter-file text and its source (`base + overlay`),
/// not yet validated. For callers that keep a parameter set as text (the Python package).
pub fn overlay_text(
    text: &str,
    source: &str,
    overlays: &[&Path],
    node_name: &str,
) -> Result<(String, String), ConfigError> {
    let t = build_tree_text(text, source.to_string(), overlays, node_name, &[])?;
    let mut section = Mapping::new();
    section.insert("ros__parameters".into(), t.tree);
    let mut file = Mapping::new();
    file.insert("/**".into(), Value::Mapping(section));
    let merged = serde_yaml::to_string(&Value::Mapping(file))
        .map_err(|e| error(&t.source, None, ConfigProblem::NotYaml(e)))?;
    Ok((merged, t.source))
}

/// Keys that are not in the parameter file but set several of its keys consistently, so one
/// number can be swept: `(key, what it does)`.
pub const DERIVED_KEYS: &[(&str, &str)] = &[
    (
        "motor.torque_scale",
        "multiplies motor.max_torque_nm and every motor.torque_curve_nm entry (peak power scales \
         with it, and with the peak a kind power map's axis)",
    ),
    (
        "motor.peak_power_w",
        "regenerates the torque table: motor.max_torque_nm flat to the base speed of this power, \
         constant power above, up to the table's last rpm (a kind power map's axis scales with \
         the peak)",
    ),
    (
        "battery.cells_parallel",
        "sets cells_parallel and keeps cells_total = series x parallel and \
         nominal_capacity_ah = parallel x cell_capacity_ah",
    ),
    (
        "battery.cells_series",
        "sets cells_series and keeps cells_total = series x parallel, nominal_voltage_v per cell unchanged",
    ),
];

/// rpm step of a regenerated constant-power torque table (`motor.peak_power_w`): fine enough
/// that the linear interpolation of the hyperbola is within 0.1 % of constant power.
const REGENERATED_TABLE_STEP_RPM: f64 = 100.0;

fn number_at(tree: &Value, key: &'static str) -> Result<f64, ConfigProblem> {
    value_at(tree, key)
        .ok_or(ConfigProblem::NeedsKey { key })?
        .as_f64()
        .ok_or(ConfigProblem::NeedsNumber { key })
}

fn whole_number(value: Value) -> Result<u64, ConfigProblem> {
    match value.as_f64() {
        Some(x) if x >= 1.0 && x.fract() == 0.0 && x <= f64::from(u32::MAX) => Ok(x as u64),
        _ => Err(ConfigProblem::NotWholeNumber {
            got: Box::new(value),
        }),
    }
}

fn positive_number(value: Value) -> Result<f64, ConfigProblem> {
    match value.as_f64() {
        Some(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(ConfigProblem::NotPositiveNumber {
            got: Box::new(value),
        }),
    }
}

/// A list of numbers in the tree, for a derived key to rewrite.
fn list_at<'t>(tree: &'t Value, key: &'static str) -> Result<&'t [Value], ConfigProblem> {
    value_at(tree, key)
        .and_then(Value::as_sequence)
        .map(Vec::as_slice)
        .ok_or(ConfigProblem::NeedsList { key })
}

/// A list of numbers in the tree.
fn numbers_at(tree: &Value, key: &'static str) -> Result<Vec<f64>, ConfigProblem> {
    list_at(tree, key)?
        .iter()
        .map(|v| v.as_f64().ok_or(ConfigProblem::NonNumberInList { key }))
        .collect()
}

/// The envelope's peak shaft power in the tree [W].
fn envelope_peak_w(tree: &Value) -> Result<f64, ConfigProblem> {
    Ok(crate::model::motor::envelope_peak_power_w(
        &numbers_at(tree, "motor.torque_curve_rpm")?,
        &numbers_at(tree, "motor.torque_curve_nm")?,
    ))
}

/// After a derived key changed the envelope's peak power, a `kind: power` map's axis scales
/// with it: its efficiency is over the power fraction, as FASTSim's, so a larger motor keeps its
/// map (docs/model.md, "Motor").
fn rescale_power_map(tree: &mut Value, old_peak_w: f64) -> Result<(), ConfigProblem> {
    const AXIS: &str = "motor.efficiency_map.power_w";
    let is_power =
        value_at(tree, "motor.efficiency_map.kind").and_then(Value::as_str) == Some("power");
    // An envelope with no power (all zero) has no fraction to keep.
    if !is_power || old_peak_w.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Ok(());
    }
    let new_peak_w = envelope_peak_w(tree)?;
    let mut axis: Vec<f64> = numbers_at(tree, AXIS)?
        .into_iter()
        .map(|p| p * (new_peak_w / old_peak_w))
        .collect();
    if let Some(last) = axis.last_mut() {
        // Rounding must not leave the axis a few ulps short of the peak it covered.
        *last = last.max(new_peak_w);
    }
    set_key(
        tree,
        AXIS,
        Value::Sequence(axis.into_iter().map(|x| Value::Number(x.into())).collect()),
    )
}

/// A parameter value as the user wrote it (`2.5`, `refrence`), not as the parser holds it.
fn value_text(value: &Value) -> String {
    serde_yaml::to_string(value).map_or_else(|_| "?".into(), |text| text.trim_end().to_string())
}

/// Set a key as `--set` does: a derived key (see [`DERIVED_KEYS`]) sets the keys it stands
/// for; any other key is set as is (and refused later if the parameters have no such key).
pub fn apply_override(tree: &mut Value, key: &str, value: Value) -> Result<(), ConfigProblem> {
    let num = |x: f64| Value::Number(x.into());
    let int = |x: u64| Value::Number(x.into());
    match key {
        "motor.torque_scale" => {
            let old_peak_w = envelope_peak_w(tree)?;
            let scale = positive_number(value)?;
            let max_nm = number_at(tree, "motor.max_torque_nm")?;
            let table = numbers_at(tree, "motor.torque_curve_nm")?;
            set_key(tree, "motor.max_torque_nm", num(max_nm * scale))?;
            let scaled = table.iter().map(|&t| num(t * scale)).collect();
            set_key(tree, "motor.torque_curve_nm", Value::Sequence(scaled))?;
            rescale_power_map(tree, old_peak_w)
        }
        "motor.peak_power_w" => {
            let old_peak_w = envelope_peak_w(tree)?;
            let power_w = positive_number(value)?;
            let max_nm = number_at(tree, "motor.max_torque_nm")?;
            const RPM: &str = "motor.torque_curve_rpm";
            let max_rpm = list_at(tree, RPM)?
                .last()
                .and_then(Value::as_f64)
                .ok_or(ConfigProblem::ListEndNotNumber { key: RPM })?;
            let base_rpm = power_w / max_nm * 60.0 / (2.0 * std::f64::consts::PI);
            if base_rpm.is_nan() || base_rpm >= max_rpm {
                return Err(ConfigProblem::BaseSpeedTooHigh {
                    power_w,
                    max_nm,
                    base_rpm,
                    max_rpm,
                });
            }
            let (rpm, nm) = crate::model::MotorParams::constant_power_table(
                max_nm,
                power_w,
                max_rpm,
                REGENERATED_TABLE_STEP_RPM,
            );
            set_key(
                tree,
                "motor.torque_curve_rpm",
                Value::Sequence(rpm.into_iter().map(num).collect()),
            )?;
            set_key(
                tree,
                "motor.torque_curve_nm",
                Value::Sequence(nm.into_iter().map(num).collect()),
            )?;
            rescale_power_map(tree, old_peak_w)
        }
        "battery.cells_parallel" => {
            let parallel = whole_number(value)?;
            let series = number_at(tree, "battery.cells_series")?;
            let cell_ah = number_at(tree, "battery.cell_capacity_ah")?;
            set_key(tree, "battery.cells_parallel", int(parallel))?;
            set_key(tree, "battery.cells_total", int(parallel * series as u64))?;
            set_key(
                tree,
                "battery.nominal_capacity_ah",
                num(parallel as f64 * cell_ah),
            )
        }
        "battery.cells_series" => {
            let series = whole_number(value)?;
            let old_series = number_at(tree, "battery.cells_series")?;
            let parallel = number_at(tree, "battery.cells_parallel")?;
            let nominal_v = number_at(tree, "battery.nominal_voltage_v")?;
            set_key(tree, "battery.cells_series", int(series))?;
            set_key(tree, "battery.cells_total", int(series * parallel as u64))?;
            set_key(
                tree,
                "battery.nominal_voltage_v",
                num(nominal_v / old_series * series as f64),
            )
        }
        _ => set_key(tree, key, value),
    }
}

/// Does `key` take whole numbers (a cell count)? For sweeps, which must set such keys as
/// integers for the typed parameters to accept them.
pub fn is_integer_key(tree: &Value, key: &str) -> bool {
    if key.starts_with("battery.cells_") {
        return true;
    }
    matches!(value_at(tree, key), Some(Value::Number(n)) if !n.is_f64())
}

/// Is `key` a table parameter (a list, `motor.torque_curve_nm`)?
pub fn is_list_key(tree: &Value, key: &str) -> bool {
    key.split('.')
        .try_fold(tree, |node, part| node.get(part))
        .is_some_and(Value::is_sequence)
}

/// Is `key` one an override may name: a key of the parameter catalog, a leaf of `tree` or a
/// derived key? Refuses a misspelt key before anything runs, with the nearest known key and its
/// group's keys as the hint.
pub fn check_key(tree: &Value, key: &str) -> Result<(), ConfigProblem> {
    if DERIVED_KEYS.iter().any(|(k, _)| *k == key) || catalog::info(key).is_some() {
        return Ok(());
    }
    match value_at(tree, key) {
        Some(node) if node.is_mapping() => Err(ConfigProblem::GroupNotParameter {
            key: key.to_string(),
        }),
        Some(_) => Ok(()),
        None => Err(unknown_key(tree, key)),
    }
}

/// The group of a dotted key (`vehicle` of `vehicle.mass_kg`; empty at the top level).
fn group_of(key: &str) -> &str {
    key.rsplit_once('.').map_or("", |(group, _)| group)
}

fn unknown_key(tree: &Value, key: &str) -> ConfigProblem {
    let mut known: Vec<String> = catalog::PARAMETERS
        .iter()
        .map(|p| p.key.to_string())
        .collect();
    known.extend(leaves(tree).into_iter().map(|(k, _)| k));
    known.extend(DERIVED_KEYS.iter().map(|(k, _)| k.to_string()));
    let mut seen = std::collections::HashSet::new();
    known.retain(|k| seen.insert(k.clone()));
    let nearest = known
        .iter()
        .min_by_key(|k| edit_distance(k, key))
        .cloned()
        .unwrap_or_default();
    // The group the user wrote when it exists, else the nearest key's.
    let in_group = |group: &str| -> Vec<String> {
        known
            .iter()
            .filter(|k| group_of(k) == group)
            .map(|k| k[group.len()..].trim_start_matches('.').to_string())
            .collect()
    };
    let mut group = group_of(key).to_string();
    let mut members = in_group(&group);
    if members.is_empty() || group.is_empty() {
        group = group_of(&nearest).to_string();
        members = in_group(&group);
    }
    ConfigProblem::UnknownKey {
        key: key.to_string(),
        hint: Box::new(KeyHint {
            nearest,
            group,
            members,
        }),
    }
}

/// Levenshtein distance, for "did you mean" hints.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = (above + 1)
                .min(row[j] + 1)
                .min(diagonal + usize::from(ca != cb));
            diagonal = above;
        }
    }
    row[b.len()]
}

/// Every scalar or list parameter as `(dotted key, value)`, in file order: what a node declares.
pub fn flatten(params: &Params) -> Vec<(String, Value)> {
    leaves(&serde_yaml::to_value(params).expect("parameters serialize"))
}

/// Every leaf of a parameter tree as `(dotted key, value)`, in tree order: nested groups and
/// dotted keys (`vehicle.mass_kg: 1500`) both occur in ROS parameter files. An empty group is a
/// leaf (a value the typed parameters then refuse); a key that is not text is its YAML text.
pub fn leaves(tree: &Value) -> Vec<(String, Value)> {
    fn walk(prefix: &str, value: &Value, out: &mut Vec<(String, Value)>) {
        match value {
            Value::Mapping(map) if !map.is_empty() => {
                for (k, v) in map {
                    let k = match k {
                        Value::String(s) => s.clone(),
                        other => serde_yaml::to_string(other)
                            .unwrap_or_default()
                            .trim()
                            .to_string(),
                    };
                    let key = if prefix.is_empty() {
                        k
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, v, out);
                }
            }
            other => out.push((prefix.to_string(), other.clone())),
        }
    }
    let mut out = Vec::new();
    walk("", tree, &mut out);
    out
}
