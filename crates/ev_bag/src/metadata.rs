//! `metadata.yaml`, version 8: the index rosbag2 and rosbags open a bag directory by. Version 8
//! is the newest that Humble still reads; every key its readers require is written, because a
//! missing one fails the whole bag.
//!
//! The QoS text is the same string in the metadata and in each MCAP channel: rosbags pairs a
//! topic with its channel by comparing them, and reads zero messages when they differ.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{BagError, MetadataError};

pub const FILE_NAME: &str = "metadata.yaml";
pub const VERSION: u32 = 8;

/// What the ev_plant publishers (and rclpy's default profile) offer: reliable, volatile,
/// keep-last 10, no deadline, lifespan or lease (rosbag2's "infinite" values), automatic
/// liveliness.
pub const DEFAULT_QOS_YAML: &str = "- history: 1
  depth: 10
  reliability: 1
  durability: 2
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: 1
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false
";

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Nanoseconds {
    pub nanoseconds: u64,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SinceEpoch {
    pub nanoseconds_since_epoch: u64,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TopicMetadata {
    pub name: String,
    /// `pkg/msg/Type`.
    #[serde(rename = "type")]
    pub type_name: String,
    pub serialization_format: String,
    pub offered_qos_profiles: String,
    #[serde(default)]
    pub type_description_hash: String,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TopicCount {
    pub topic_metadata: TopicMetadata,
    pub message_count: u64,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileEntry {
    pub path: String,
    pub starting_time: SinceEpoch,
    pub duration: Nanoseconds,
    pub message_count: u64,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct BagInfo {
    pub version: u32,
    pub storage_identifier: String,
    pub duration: Nanoseconds,
    pub starting_time: SinceEpoch,
    pub message_count: u64,
    pub topics_with_message_count: Vec<TopicCount>,
    #[serde(default)]
    pub compression_format: String,
    #[serde(default)]
    pub compression_mode: String,
    pub relative_file_paths: Vec<String>,
    #[serde(default)]
    pub files: Vec<FileEntry>,
    #[serde(default, deserialize_with = "null_as_default")]
    pub custom_data: BTreeMap<String, String>,
    #[serde(default, deserialize_with = "null_as_default")]
    pub ros_distro: String,
}

/// Other writers (rosbags) write `custom_data: null`.
fn null_as_default<'de, D, T>(deserializer: D) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Default + Deserialize<'de>,
{
    Ok(Option::<T>::deserialize(deserializer)?.unwrap_or_default())
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
struct Document {
    rosbag2_bagfile_information: BagInfo,
}

/// One file's share of a bag: its time span and messages per topic (by topic index).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FileSummary {
    pub path: String,
    pub start_ns: u64,
    pub end_ns: u64,
    pub counts: Vec<u64>,
}

impl FileSummary {
    pub fn message_count(&self) -> u64 {
        self.counts.iter().sum()
    }
}

/// A topic as metadata.yaml lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicEntry {
    pub name: String,
    pub type_name: String,
    pub qos_yaml: String,
}

impl BagInfo {
    /// The metadata of a bag made of `files`, with `topics` in channel order.
    pub fn new(topics: &[TopicEntry], files: &[FileSummary]) -> Self {
        let nonempty = files.iter().filter(|f| f.message_count() > 0);
        let start_ns = nonempty.clone().map(|f| f.start_ns).min().unwrap_or(0);
        let end_ns = nonempty.map(|f| f.end_ns).max().unwrap_or(start_ns);
        let topics_with_message_count = topics
            .iter()
            .enumerate()
            .map(|(i, t)| TopicCount {
                topic_metadata: TopicMetadata {
                    name: t.name.clone(),
                    type_name: t.type_name.clone(),
                    serialization_format: "cdr".into(),
                    offered_qos_profiles: t.qos_yaml.clone(),
                    type_description_hash: String::new(),
                },
                message_count: files
                    .iter()
                    .map(|f| f.counts.get(i).copied().unwrap_or(0))
                    .sum(),
            })
            .collect();
        Self {
            version: VERSION,
            storage_identifier: "mcap".into(),
            duration: Nanoseconds {
                nanoseconds: end_ns - start_ns,
            },
            starting_time: SinceEpoch {
                nanoseconds_since_epoch: start_ns,
            },
            message_count: files.iter().map(FileSummary::message_count).sum(),
            topics_with_message_count,
            // Chunks are zstd-compressed inside MCAP; rosbag2's own file/message compression
            // is not used.
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: files.iter().map(|f| f.path.clone()).collect(),
            files: files
                .iter()
                .map(|f| FileEntry {
                    path: f.path.clone(),
                    starting_time: SinceEpoch {
                        nanoseconds_since_epoch: f.start_ns,
                    },
                    duration: Nanoseconds {
                        nanoseconds: f.end_ns.saturating_sub(f.start_ns),
                    },
                    message_count: f.message_count(),
                })
                .collect(),
            custom_data: BTreeMap::from([(
                "producer".to_string(),
                format!("ev_plant {}", env!("CARGO_PKG_VERSION")),
            )]),
            ros_distro: "jazzy".into(),
        }
    }

    pub fn to_yaml(&self) -> String {
        serde_yaml::to_string(&Document {
            rosbag2_bagfile_information: self.clone(),
        })
        .expect("metadata serializes")
    }

    pub fn from_yaml(text: &str) -> Result<Self, serde_yaml::Error> {
        serde_yaml::from_str::<Document>(text).map(|d| d.rosbag2_bagfile_information)
    }

    /// Replace `dir/metadata.yaml` atomically (temporary file + rename), so a reader or a crash
    /// sees either the old or the new index, never half of one.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        crate::output::write_file(&dir.join(FILE_NAME), self.to_yaml().as_bytes())
    }

    pub fn read(dir: &Path) -> Result<Self, BagError> {
        let path = dir.join(FILE_NAME);
        let refused = |source: MetadataError| BagError::Metadata {
            path: path.clone(),
            source,
        };
        let text = std::fs::read_to_string(&path).map_err(|e| refused(e.into()))?;
        Self::from_yaml(&text).map_err(|e| refused(e.into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_times_add_up_over_files() {
        let topics = vec![
            TopicEntry {
                name: "/a".into(),
                type_name: "std_msgs/msg/Float64".into(),
                qos_yaml: DEFAULT_QOS_YAML.into(),
            },
            TopicEntry {
                name: "/b".into(),
                type_name: "std_msgs/msg/Float64".into(),
                qos_yaml: DEFAULT_QOS_YAML.into(),
            },
        ];
        let files = vec![
            FileSummary {
                path: "x_0.mcap".into(),
                start_ns: 100,
                end_ns: 200,
                counts: vec![3, 1],
            },
            FileSummary {
                path: "x_1.mcap".into(),
                start_ns: 250,
                end_ns: 400,
                counts: vec![2],
            },
        ];
        let info = BagInfo::new(&topics, &files);
        assert_eq!(info.message_count, 6);
        assert_eq!(info.topics_with_message_count[0].message_count, 5);
        assert_eq!(info.topics_with_message_count[1].message_count, 1);
        assert_eq!(info.starting_time.nanoseconds_since_epoch, 100);
        assert_eq!(info.duration.nanoseconds, 300);
        assert_eq!(info.files[1].duration.nanoseconds, 150);
        let yaml = info.to_yaml();
        assert!(
            yaml.starts_with("rosbag2_bagfile_information:\n  version: 8\n"),
            "{yaml}"
        );
        assert_eq!(BagInfo::from_yaml(&yaml).unwrap(), info);
        let from_rosbags = yaml.replace(
            "custom_data:\n    producer: ev_plant 0.1.0",
            "custom_data: null",
        );
        assert_ne!(from_rosbags, yaml);
        assert!(BagInfo::from_yaml(&from_rosbags)
            .unwrap()
            .custom_data
            .is_empty());
    }
}
