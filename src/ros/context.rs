//! The DDS participant behind every node, on the domain and interfaces the ROS environment asks
//! for, secured when it asks for DDS Security. RustDDS reads neither `ROS_DOMAIN_ID`, the
//! localhost variables nor the `ROS_SECURITY_*` ones, so they are applied here: with
//! localhost-only, discovery and data stay on 127.0.0.1.
//!
//! No endpoint is created until the participant has announced itself: see
//! [`FIRST_ANNOUNCEMENT_WAIT`].
//!
//! RustDDS reports through the `log` crate; `RUST_LOG` selects what of it reaches stderr (off when
//! unset), e.g. `RUST_LOG=rustdds::discovery=info` names the participant id taken and every remote
//! participant found — what to look at when a node is not discovered.

use std::net::Ipv4Addr;
use std::time::Duration;

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::Context;

use super::args::RosEnv;
use super::node_error::NodeError;
use super::security::{self, Plan};

/// How long a new participant waits before its first endpoint exists. RustDDS sends the first
/// participant announcement (SPDP) 100 ms after its discovery thread starts, but pushes the
/// announcement of each new endpoint (SEDP) at once to every participant it has already heard
/// from. A Fast DDS participant (rclpy) that receives SEDP from a participant it has not heard of
/// yet drops it while marking it delivered, and then acknowledges the repair without ever
/// processing it: the node, or some of its services or topics, never appear in rclpy's graph. The
/// window is open whenever Fast DDS announces itself in those 100 ms, e.g. because a node started
/// at the same moment made it re-announce (caught with tcpdump here, RELIABILITY.md "Nodes
/// started together"). Waiting past the first announcement closes it; the margin is for a
/// loaded machine.
pub const FIRST_ANNOUNCEMENT_WAIT: Duration = Duration::from_millis(500);

/// A ROS context for `env`; `enclave` is the `--enclave` argument. The plan says whether it is
/// secured (the caller logs it: a Permissive fallback deserves a warning).
pub fn create(env: &RosEnv, enclave: Option<&str>) -> Result<(Context, Plan), NodeError> {
    // Idempotent: a process that creates several contexts keeps the first logger.
    let _ = env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("off"))
        .try_init();
    let plan = security::plan(&env.security, enclave, security::BUILT_WITH_SECURITY)
        .map_err(|refusal| NodeError::Security { refusal })?;
    let mut builder = DomainParticipantBuilder::new(env.domain_id);
    if env.localhost_only {
        builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    if let Plan::Secured { dir, .. } = &plan {
        builder = secure(builder, dir);
    }
    // RustDDS checks the certificates, signatures and permissions here; its error says which.
    let participant = builder.build().map_err(|source| match &plan {
        Plan::Secured { enclave, dir } => NodeError::SecuredParticipant {
            enclave: enclave.clone(),
            dir: dir.clone(),
            source,
        },
        Plan::Off | Plan::Fallback { .. } => NodeError::Participant { source },
    })?;
    // The context creates the first endpoints (ros_discovery_info and others).
    std::thread::sleep(FIRST_ANNOUNCEMENT_WAIT);
    let context = Context::from_domain_participant(participant).map_err(NodeError::Context)?;
    Ok((context, plan))
}

#[cfg(feature = "security")]
fn secure(builder: DomainParticipantBuilder, dir: &std::path::Path) -> DomainParticipantBuilder {
    use ros2_client::dds::rustdds::DomainParticipantSecurityConfigFiles;
    // SROS2 keys are unencrypted PEM: no password.
    builder.builtin_security(
        DomainParticipantSecurityConfigFiles::with_ros_default_names(dir, String::new()),
    )
}

#[cfg(not(feature = "security"))]
fn secure(_: DomainParticipantBuilder, _: &std::path::Path) -> DomainParticipantBuilder {
    unreachable!("security::plan never plans a secured participant without the feature")
}
