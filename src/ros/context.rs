//! The DDS participant behind every node, on the domain and interfaces the ROS environment asks
//! for, secured when it asks for DDS Security. RustDDS reads neither `ROS_DOMAIN_ID`, the
//! localhost variables nor the `ROS_SECURITY_*` ones, so they are applied here: with
//! localhost-only, discovery and data stay on 127.0.0.1.

use std::net::Ipv4Addr;

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::Context;

use super::args::RosEnv;
use super::security::{self, Plan};

/// A ROS context for `env`; `enclave` is the `--enclave` argument. The plan says whether it is
/// secured (the caller logs it: a Permissive fallback deserves a warning).
pub fn create(env: &RosEnv, enclave: Option<&str>) -> anyhow::Result<(Context, Plan)> {
    let plan = security::plan(&env.security, enclave, security::BUILT_WITH_SECURITY)
        .map_err(|reason| anyhow::anyhow!("DDS Security: {reason}"))?;
    let mut builder = DomainParticipantBuilder::new(env.domain_id);
    if env.localhost_only {
        builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    let what = match &plan {
        Plan::Secured { enclave, dir } => {
            builder = secure(builder, dir);
            format!(
                "the secured DDS participant (enclave {enclave}, {})",
                dir.display()
            )
        }
        Plan::Off | Plan::Fallback { .. } => "the DDS participant".to_string(),
    };
    // RustDDS checks the certificates, signatures and permissions here; its error says which.
    let participant = builder
        .build()
        .map_err(|e| anyhow::anyhow!("cannot create {what}: {e:?}"))?;
    let context = Context::from_domain_participant(participant)
        .map_err(|e| anyhow::anyhow!("cannot create the ROS context: {e:?}"))?;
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
