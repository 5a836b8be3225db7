//! What every ev_plant node does the same way: read the command line and environment, resolve
//! and declare parameters, create the node on a loopback-capable participant, resolve topic
//! names (namespace and remaps), log to rosout and stderr, run until Ctrl-C or SIGTERM.

use std::future::Future;
use std::process::ExitCode;

use anyhow::{anyhow, Context as _};
use ros2_client::log::LogLevel;
use ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};
use ros2_client::{
    Message, Name, Node, NodeName, NodeOptions, Publisher, RosoutRaw, Spinner, Subscription,
};

use super::args::{resolve_topic, Remap, RosArgs, RosEnv};
use super::context;
use super::msgs::RosType;
use super::params::{checks, NodeParam, ParamHandle};
use super::security::Plan;
use ros2_client::ParameterValue;

/// Node parameter: keep-last depth of every publisher and subscription.
pub const QOS_DEPTH: &str = "qos_depth";

/// The parameter every node has besides its own.
pub fn common_params() -> Vec<NodeParam> {
    vec![NodeParam::new(QOS_DEPTH, ParameterValue::Integer(10)).check(checks::positive)]
}

/// Reliable, volatile, keep-last `depth`: rclpy's default profile (ros2-client's default
/// publisher profile keeps only 1).
pub fn qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// A running node and what it was configured with.
pub struct RosNode {
    pub node: Node,
    pub params: ParamHandle,
    /// Base name after `__node` remapping.
    pub name: String,
    /// Namespace after `__ns` remapping (`/` at the root).
    pub namespace: String,
    remaps: Vec<Remap>,
    qos: QosProfile,
    min_level: LogLevel,
}

fn parse_level(text: &str) -> Option<LogLevel> {
    Some(match text {
        "debug" => LogLevel::Debug,
        "info" => LogLevel::Info,
        "warn" | "warning" => LogLevel::Warn,
        "error" => LogLevel::Error,
        "fatal" => LogLevel::Fatal,
        _ => return None,
    })
}

impl RosNode {
    /// Create the node `default_name` (unless `__node` renames it) with its parameters
    /// `specs` (plus the model's when `with_model`).
    pub fn create(
        default_name: &str,
        mut specs: Vec<NodeParam>,
        with_model: bool,
    ) -> anyhow::Result<(Self, Spinner)> {
        let args = RosArgs::from_env()?;
        if let Some(extra) = args.other.first() {
            return Err(anyhow!(
                "unexpected argument `{extra}`: this node takes only --ros-args (see --ros-args -p, --params-file, -r)"
            ));
        }
        let env = RosEnv::from_env()?;
        let name = args
            .node_name
            .clone()
            .unwrap_or_else(|| default_name.to_string());
        let namespace = args.namespace.clone().unwrap_or_else(|| "/".to_string());
        let node_name = NodeName::new(&namespace, &name)
            .map_err(|e| anyhow!("node name `{namespace}` / `{name}`: {e:?}"))?;
        let fully_qualified = node_name.fully_qualified_name();
        specs.extend(common_params());
        let foreign = super::node_parameter_names();
        let params =
            ParamHandle::resolve(specs, with_model, &foreign, &args.params, &fully_qualified)?;
        let min_level = match &args.log_level {
            Some(text) => parse_level(text).ok_or_else(|| {
                anyhow!("--log-level `{text}`: use debug, info, warn, error or fatal")
            })?,
            None => LogLevel::Info,
        };

        let (context, security) = context::create(&env, args.enclave.as_deref())?;
        // Its ports follow from it (RTPS 9.6.1.1): the first thing to compare when a peer does
        // not discover this node.
        let participant_id = context.domain_participant().participant_id();
        let options = params.node_options(
            NodeOptions::new()
                .enable_rosout(args.rosout.unwrap_or(true))
                .start_parameter_services(true),
        );
        let mut node = context
            .new_node(node_name, options)
            .map_err(|e| anyhow!("cannot create node {fully_qualified}: {e:?}"))?;
        let spinner = node
            .spinner()
            .map_err(|e| anyhow!("cannot create the spinner: {e:?}"))?;
        let depth = params.i64(QOS_DEPTH) as usize;
        let remaps = args.remaps_for(&name).cloned().collect();
        let this = Self {
            node,
            params,
            name,
            namespace,
            remaps,
            qos: qos(depth),
            min_level,
        };
        this.log(
            LogLevel::Info,
            &format!(
                "{fully_qualified} on ROS_DOMAIN_ID {}, DDS participant {participant_id}{}",
                env.domain_id,
                if env.localhost_only {
                    ", loopback only"
                } else {
                    ""
                }
            ),
        );
        let level = match security {
            Plan::Fallback { .. } => LogLevel::Warn,
            Plan::Off | Plan::Secured { .. } => LogLevel::Info,
        };
        this.log(level, &security.to_string());
        Ok((this, spinner))
    }

    /// The absolute name of topic `name` (relative to the namespace, after remapping).
    pub fn topic_name(&self, name: &str) -> String {
        resolve_topic(name, &self.namespace, &self.remaps)
    }

    fn topic<M: RosType>(
        &self,
        name: &str,
        qos: &QosProfile,
    ) -> anyhow::Result<ros2_client::dds::rustdds::Topic> {
        let full = self.topic_name(name);
        let parsed = Name::parse(&full).map_err(|e| anyhow!("topic name `{full}`: {e:?}"))?;
        self.node
            .create_topic(&parsed, M::type_name(), qos)
            .map_err(|e| anyhow!("cannot create topic {full}: {e:?}"))
    }

    /// What `publish` does, for publishers created from now on, when the reliable send window is
    /// full (see `ros2_client::WhenFull`).
    pub fn set_publish_when_full(&mut self, when_full: WhenFull) {
        self.qos = self
            .qos
            .clone()
            .reliability(Reliability::Reliable { when_full });
    }

    pub fn publisher<M: Message + RosType>(&mut self, name: &str) -> anyhow::Result<Publisher<M>> {
        let qos = self.qos.clone();
        self.publisher_with::<M>(name, qos)
    }

    pub fn publisher_with<M: Message + RosType>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> anyhow::Result<Publisher<M>> {
        let topic = self.topic::<M>(name, &qos)?;
        self.node
            .create_publisher(&topic, Some(qos))
            .map_err(|e| anyhow!("cannot publish {name}: {e:?}"))
    }

    pub fn subscription<M: Message + RosType + 'static>(
        &mut self,
        name: &str,
    ) -> anyhow::Result<Subscription<M>> {
        let qos = self.qos.clone();
        self.subscription_with::<M>(name, qos)
    }

    pub fn subscription_with<M: Message + RosType + 'static>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> anyhow::Result<Subscription<M>> {
        let topic = self.topic::<M>(name, &qos)?;
        self.node
            .create_subscription(&topic, Some(qos))
            .map_err(|e| anyhow!("cannot subscribe {name}: {e:?}"))
    }

    /// Log to stderr and rosout, as rclpy formats it.
    pub fn log(&self, level: LogLevel, message: &str) {
        if level < self.min_level {
            return;
        }
        let tag = match level {
            LogLevel::Debug => "DEBUG",
            LogLevel::Info => "INFO",
            LogLevel::Warn => "WARN",
            LogLevel::Error => "ERROR",
            LogLevel::Fatal => "FATAL",
        };
        eprintln!("[{tag}] [{}]: {message}", self.name);
        self.node.rosout_raw(
            ros2_client::builtin_interfaces::Time::now(),
            level,
            &self.name,
            message,
            file!(),
            "",
            line!(),
        );
    }

    pub fn info(&self, message: &str) {
        self.log(LogLevel::Info, message);
    }

    pub fn warn(&self, message: &str) {
        self.log(LogLevel::Warn, message);
    }
}

/// Resolves on Ctrl-C (SIGINT) or SIGTERM, with the signal's name.
pub async fn shutdown_signal() -> &'static str {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => tokio::select! {
                _ = tokio::signal::ctrl_c() => "SIGINT",
                _ = term.recv() => "SIGTERM",
            },
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
                "SIGINT"
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
        "SIGINT"
    }
}

/// The `main` of every node executable: create the node, spin it, run `body` until it returns
/// (normally on a signal), then stop the spinner and drop the node so that peers hear it leave.
pub fn main<F, Fut>(
    default_name: &str,
    specs: Vec<NodeParam>,
    with_model: bool,
    body: F,
) -> ExitCode
where
    F: FnOnce(RosNode) -> Fut,
    Fut: Future<Output = anyhow::Result<()>>,
{
    let runtime = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("[FATAL] [{default_name}]: {e:#}");
            return ExitCode::FAILURE;
        }
    };
    let result = runtime.block_on(async {
        let (node, spinner) = RosNode::create(default_name, specs, with_model)?;
        let spin = tokio::spawn(spinner.spin());
        let name = node.name.clone();
        let result = body(node).await;
        spin.abort();
        let _ = spin.await;
        result.map_err(|e| e.context(name))
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("[FATAL] [{default_name}]: {e:#}");
            ExitCode::FAILURE
        }
    }
}
