//! Reading bags back: every message of the files metadata.yaml lists, in file order, with its
//! topic and type. Used by `bag info`, by `simulate --reference-bag` and by the tests; files are
//! read whole (the bags this project makes are small; a long recording is split).

use std::path::Path;

use anyhow::Context as _;
use serde::de::DeserializeOwned;

use crate::cdr;
use crate::metadata::BagInfo;

/// One stored message.
#[derive(Debug, Clone, Copy)]
pub struct StoredMessage<'a> {
    pub topic: &'a str,
    /// `pkg/msg/Type`, from the channel's schema.
    pub type_name: &'a str,
    pub log_time_ns: u64,
    /// CDR with its encapsulation header.
    pub payload: &'a [u8],
}

impl StoredMessage<'_> {
    pub fn decode<M: DeserializeOwned>(&self) -> anyhow::Result<M> {
        cdr::decode(self.payload).with_context(|| format!("{} ({})", self.topic, self.type_name))
    }
}

/// Call `visit` with every message of one MCAP file; the file must be complete (footer and end
/// magic), as rosbags and ros2 bag require.
pub fn visit_file(
    path: &Path,
    visit: &mut dyn FnMut(StoredMessage) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    for message in
        mcap::MessageStream::new(&bytes).with_context(|| format!("{}", path.display()))?
    {
        let message = message.with_context(|| format!("{}", path.display()))?;
        let type_name = message
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.as_str())
            .unwrap_or("");
        visit(StoredMessage {
            topic: &message.channel.topic,
            type_name,
            log_time_ns: message.log_time,
            payload: &message.data,
        })?;
    }
    Ok(())
}

/// A bag directory opened through its metadata.yaml.
pub struct Bag {
    pub dir: std::path::PathBuf,
    pub info: BagInfo,
}

impl Bag {
    pub fn open(dir: &Path) -> anyhow::Result<Self> {
        let info = BagInfo::read(dir)?;
        if info.storage_identifier != "mcap" {
            anyhow::bail!(
                "{}: storage `{}` is not supported (only mcap)",
                dir.display(),
                info.storage_identifier
            );
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            info,
        })
    }

    /// Every message of every listed file, in file order.
    pub fn visit(
        &self,
        visit: &mut dyn FnMut(StoredMessage) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        for file in &self.info.relative_file_paths {
            // rosbag2 lists paths relative to the bag; older bags include the directory name.
            let name = Path::new(file).file_name().unwrap_or_default();
            visit_file(&self.dir.join(name), visit)?;
        }
        Ok(())
    }

    /// The type of `topic` as metadata.yaml gives it.
    pub fn topic_type(&self, topic: &str) -> Option<&str> {
        self.info
            .topics_with_message_count
            .iter()
            .find(|t| t.topic_metadata.name == topic)
            .map(|t| t.topic_metadata.type_name.as_str())
    }

    pub fn topics(&self) -> impl Iterator<Item = &str> {
        self.info
            .topics_with_message_count
            .iter()
            .map(|t| t.topic_metadata.name.as_str())
    }
}
