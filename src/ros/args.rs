//! The `--ros-args` subset the nodes understand, and the ROS environment variables.
//!
//! ros2-client parses neither, so this follows rcl: everything between `--ros-args` and `--`
//! (or the end) is a ROS argument; `--ros-args` may appear more than once.
//! - `-p NAME:=VALUE` / `--param NAME:=VALUE`: a parameter; VALUE is YAML (`8`, `0.5`, `true`,
//!   `[1.0, 2.0]`, `reference`).
//! - `--params-file FILE`: a ROS 2 parameter file. Files and `-p` apply in command-line order, the
//!   last one wins (as rcl does).
//! - `-r FROM:=TO` / `--remap FROM:=TO`: a topic remap; `NODE:FROM:=TO` applies to node NODE only.
//! - `-r __ns:=/NS`, `-r __node:=NAME`: namespace and node name.
//! - `-e ENCLAVE` / `--enclave ENCLAVE`: the DDS Security enclave (see [`super::security`]).
//! - `--log-level LEVEL` (or `--log-level NAME:=LEVEL`), `--enable-rosout-logs`,
//!   `--disable-rosout-logs`, `--enable-stdout-logs`, `--disable-stdout-logs`: accepted, so
//!   `ros2 launch` and `ros2 run` command lines work; only the level and rosout switch are used.
//!
//! Anything else after `--ros-args` is an error (rcl refuses unknown ROS arguments too).
//! Arguments outside `--ros-args` are not ROS arguments and are returned to the caller.

use std::fmt;
use std::path::PathBuf;

use serde_yaml::Value;

use super::security::{SecurityEnv, StrategyError};

/// One parameter source, kept in command-line order.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamSource {
    File(PathBuf),
    /// `-p NAME:=VALUE`, VALUE already parsed as YAML.
    Override(String, Value),
}

/// A topic remap rule (`-r [NODE:]FROM:=TO`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Only for this node name, when given.
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

/// Parsed command line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    pub params: Vec<ParamSource>,
    pub remaps: Vec<Remap>,
    pub namespace: Option<String>,
    pub node_name: Option<String>,
    pub log_level: Option<String>,
    pub rosout: Option<bool>,
    /// `--enclave`: the enclave's name, checked when security is enabled.
    pub enclave: Option<String>,
    /// Arguments that were not ROS arguments (program name excluded).
    pub other: Vec<String>,
}

/// A command line that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ArgsError(pub String);

impl fmt::Display for ArgsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "--ros-args: {}", self.0)
    }
}

impl std::error::Error for ArgsError {}

// A bad security variable is reported as the other ROS environment variables are.
impl From<StrategyError> for ArgsError {
    fn from(e: StrategyError) -> Self {
        ArgsError(e.to_string())
    }
}

fn split_assignment<'a>(flag: &str, text: &'a str) -> Result<(&'a str, &'a str), ArgsError> {
    text.split_once(":=")
        .filter(|(name, _)| !name.is_empty())
        .ok_or_else(|| ArgsError(format!("{flag} expects NAME:=VALUE, got `{text}`")))
}

impl RosArgs {
    /// Parse the arguments after the program name.
    pub fn parse<I, S>(args: I) -> Result<Self, ArgsError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = RosArgs::default();
        let mut args = args.into_iter().map(Into::into);
        let mut in_ros = false;
        while let Some(arg) = args.next() {
            if arg == "--ros-args" {
                in_ros = true;
                continue;
            }
            if !in_ros {
                out.other.push(arg);
                continue;
            }
            if arg == "--" {
                in_ros = false;
                continue;
            }
            let mut value_of = |flag: &str| {
                args.next()
                    .ok_or_else(|| ArgsError(format!("{flag} needs a value")))
            };
            match arg.as_str() {
                "-p" | "--param" => {
                    let text = value_of(&arg)?;
                    let (name, value) = split_assignment(&arg, &text)?;
                    let value: Value = serde_yaml::from_str(value).map_err(|e| {
                        ArgsError(format!("-p {name}: `{value}` is not a value: {e}"))
                    })?;
                    out.params
                        .push(ParamSource::Override(name.to_string(), value));
                }
                "--params-file" => {
                    let path = value_of(&arg)?;
                    out.params.push(ParamSource::File(PathBuf::from(path)));
                }
                "-r" | "--remap" => {
                    let text = value_of(&arg)?;
                    let (from, to) = split_assignment(&arg, &text)?;
                    if to.is_empty() {
                        return Err(ArgsError(format!("-r {from}: empty replacement")));
                    }
                    match from {
                        "__ns" => out.namespace = Some(normalize_namespace(to)?),
                        "__node" | "__name" => out.node_name = Some(to.to_string()),
                        _ => {
                            // `node:from` — a ':' before any '/' names the node the rule is for.
                            let (node, from) = match from.split_once(':') {
                                Some((node, rest)) if !node.contains('/') => {
                                    (Some(node.to_string()), rest)
                                }
                                _ => (None, from),
                            };
                            out.remaps.push(Remap {
                                node,
                                from: from.to_string(),
                                to: to.to_string(),
                            });
                        }
                    }
                }
                "--log-level" => {
                    let level = value_of(&arg)?;
                    // `--log-level NAME:=LEVEL` sets one logger; only the default is used here.
                    if !level.contains(":=") {
                        out.log_level = Some(level.to_lowercase());
                    }
                }
                "-e" | "--enclave" => out.enclave = Some(value_of(&arg)?),
                "--enable-rosout-logs" => out.rosout = Some(true),
                "--disable-rosout-logs" => out.rosout = Some(false),
                "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs" => {}
                other => {
                    return Err(ArgsError(format!(
                        "unknown ROS argument `{other}` (understood: -p, --params-file, -r, \
                         -e/--enclave, --log-level, --enable/--disable-rosout-logs)"
                    )))
                }
            }
        }
        Ok(out)
    }

    /// The command line of this process.
    pub fn from_env() -> Result<Self, ArgsError> {
        Self::parse(std::env::args().skip(1))
    }

    /// Remaps that apply to the node called `node_name`, in order.
    pub fn remaps_for<'a>(&'a self, node_name: &'a str) -> impl Iterator<Item = &'a Remap> + 'a {
        self.remaps
            .iter()
            .filter(move |r| r.node.as_deref().is_none_or(|n| n == node_name))
    }
}

/// `/car1`, `car1` and `/car1/` all mean the namespace `/car1`; `/` is the root.
fn normalize_namespace(ns: &str) -> Result<String, ArgsError> {
    let trimmed = ns.trim_matches('/');
    if trimmed.is_empty() {
        return Ok("/".to_string());
    }
    let ok = trimmed.split('/').all(|token| {
        !token.is_empty()
            && token.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
            && token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    });
    if !ok {
        return Err(ArgsError(format!("`{ns}` is not a valid namespace")));
    }
    Ok(format!("/{trimmed}"))
}

/// A topic name made absolute: relative names go under `namespace` (`~` is not supported).
pub fn expand_name(name: &str, namespace: &str) -> String {
    if name.starts_with('/') {
        name.to_string()
    } else if namespace == "/" {
        format!("/{name}")
    } else {
        format!("{namespace}/{name}")
    }
}

/// The absolute name a topic ends up with after the remap rules (the first rule that matches
/// wins, as in rcl). Both sides of a rule are expanded in the node's namespace.
pub fn resolve_topic<'a>(
    name: &str,
    namespace: &str,
    remaps: impl IntoIterator<Item = &'a Remap>,
) -> String {
    let full = expand_name(name, namespace);
    for rule in remaps {
        if expand_name(&rule.from, namespace) == full {
            return expand_name(&rule.to, namespace);
        }
    }
    full
}

/// The ROS environment: domain, discovery range and DDS Security.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RosEnv {
    pub domain_id: u16,
    /// Keep DDS on the loopback interface.
    pub localhost_only: bool,
    /// The `ROS_SECURITY_*` variables.
    pub security: SecurityEnv,
}

impl RosEnv {
    /// From `ROS_DOMAIN_ID` (0..=232, default 0), `ROS_LOCALHOST_ONLY` (`1` = loopback) and
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` (`LOCALHOST` = loopback; `OFF` is treated as `LOCALHOST`,
    /// the nearest RustDDS can do; `SUBNET`/unset = all interfaces). Either variable asking for
    /// loopback is enough: the cautious reading of the deprecated and the new variable together.
    pub fn from_vars(get: impl Fn(&str) -> Option<String>) -> Result<Self, ArgsError> {
        let domain_id = match get("ROS_DOMAIN_ID").filter(|v| !v.trim().is_empty()) {
            None => 0,
            Some(text) => text
                .trim()
                .parse::<u16>()
                .ok()
                .filter(|d| *d <= 232)
                .ok_or_else(|| {
                    ArgsError(format!(
                        "ROS_DOMAIN_ID=`{text}` is not an integer in 0..=232"
                    ))
                })?,
        };
        let localhost_only_var = get("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1");
        let range = get("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .map(|v| v.trim().to_ascii_uppercase())
            .unwrap_or_default();
        let localhost_range = match range.as_str() {
            "LOCALHOST" | "OFF" => true,
            "" | "SUBNET" | "SYSTEM_DEFAULT" => false,
            other => {
                return Err(ArgsError(format!(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE=`{other}` is not one of LOCALHOST, SUBNET, OFF, SYSTEM_DEFAULT"
                )))
            }
        };
        Ok(Self {
            domain_id,
            localhost_only: localhost_only_var || localhost_range,
            security: SecurityEnv::from_vars(&get)?,
        })
    }

    pub fn from_env() -> Result<Self, ArgsError> {
        Self::from_vars(|name| std::env::var(name).ok())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> RosArgs {
        RosArgs::parse(args.iter().copied()).unwrap()
    }

    #[test]
    fn parameters_and_files_keep_command_line_order() {
        let a = parse(&[
            "--ros-args",
            "-p",
            "vehicle.mass_kg:=1500",
            "--params-file",
            "x.yaml",
            "--param",
            "input_mode:=reference",
            "-p",
            "motor.torque_curve_nm:=[1.0, 2.5]",
        ]);
        assert_eq!(
            a.params,
            vec![
                ParamSource::Override("vehicle.mass_kg".into(), Value::from(1500)),
                ParamSource::File("x.yaml".into()),
                ParamSource::Override("input_mode".into(), Value::from("reference")),
                ParamSource::Override(
                    "motor.torque_curve_nm".into(),
                    Value::Sequence(vec![Value::from(1.0), Value::from(2.5)])
                ),
            ]
        );
    }

    #[test]
    fn remaps_namespace_and_node_name() {
        let a = parse(&[
            "--ros-args",
            "-r",
            "__ns:=car1/",
            "-r",
            "__node:=plant_a",
            "-r",
            "cmd/driver:=/joystick/cmd",
            "--remap",
            "other_node:odom:=odom_other",
        ]);
        assert_eq!(a.namespace.as_deref(), Some("/car1"));
        assert_eq!(a.node_name.as_deref(), Some("plant_a"));
        assert_eq!(a.remaps.len(), 2);
        assert_eq!(a.remaps[1].node.as_deref(), Some("other_node"));
        assert_eq!(a.remaps_for("plant_a").count(), 1);
        for (topic, namespace, node, resolved) in [
            ("cmd/driver", "/car1", "plant_a", "/joystick/cmd"),
            ("odom", "/car1", "plant_a", "/car1/odom"),
            ("odom", "/car1", "other_node", "/car1/odom_other"),
            ("/clock", "/car1", "x", "/clock"),
            ("odom", "/", "x", "/odom"),
        ] {
            assert_eq!(
                resolve_topic(topic, namespace, a.remaps_for(node)),
                resolved,
                "{topic} in {namespace} for {node}"
            );
        }
    }

    #[test]
    fn sections_and_other_arguments() {
        let a = parse(&[
            "extra",
            "--ros-args",
            "--log-level",
            "DEBUG",
            "--disable-rosout-logs",
            "--",
            "tail",
            "--ros-args",
            "-p",
            "rate_hz:=50",
        ]);
        assert_eq!(a.other, vec!["extra", "tail"]);
        assert_eq!(a.log_level.as_deref(), Some("debug"));
        assert_eq!(a.rosout, Some(false));
        assert_eq!(a.params.len(), 1);
        let a = parse(&["--ros-args", "--enclave", "/ev/vehicle_plant"]);
        assert_eq!(a.enclave.as_deref(), Some("/ev/vehicle_plant"));
        assert_eq!(
            parse(&["--ros-args", "-e", "/x"]).enclave.as_deref(),
            Some("/x")
        );
    }

    #[test]
    fn bad_arguments_are_refused_with_the_reason() {
        for (args, needle) in [
            (&["--ros-args", "-p"][..], "needs a value"),
            (&["--ros-args", "-p", "rate_hz=5"][..], "NAME:=VALUE"),
            (&["--ros-args", "-p", ":=5"][..], "NAME:=VALUE"),
            (&["--ros-args", "--bogus"][..], "unknown ROS argument"),
            (
                &["--ros-args", "-r", "__ns:=/1bad"][..],
                "not a valid namespace",
            ),
            (&["--ros-args", "-p", "x:=[1, 2"][..], "not a value"),
            (&["--ros-args", "--enclave"][..], "needs a value"),
        ] {
            let err = RosArgs::parse(args.iter().copied()).unwrap_err();
            assert!(err.to_string().contains(needle), "{args:?}: {err}");
        }
    }

    #[test]
    fn environment() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            RosEnv::from_vars(move |k| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            })
        };
        assert_eq!(
            env(&[]).unwrap(),
            RosEnv {
                domain_id: 0,
                localhost_only: false,
                security: SecurityEnv::default(),
            }
        );
        let e = env(&[("ROS_DOMAIN_ID", "42"), ("ROS_LOCALHOST_ONLY", "1")]).unwrap();
        assert_eq!((e.domain_id, e.localhost_only), (42, true));
        assert!(
            env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "localhost")])
                .unwrap()
                .localhost_only
        );
        assert!(
            !env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")])
                .unwrap()
                .localhost_only
        );
        assert!(env(&[("ROS_DOMAIN_ID", "300")]).is_err());
        assert!(env(&[("ROS_DOMAIN_ID", "x")]).is_err());
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "MOON")]).is_err());
        assert_eq!(
            env(&[("ROS_SECURITY_STRATEGY", "enforce")])
                .unwrap_err()
                .to_string(),
            "--ros-args: ROS_SECURITY_STRATEGY=`enforce` is not `Enforce` or `Permissive` \
             (case matters, as in rcl)"
        );
    }
}
