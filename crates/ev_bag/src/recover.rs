//! `bag recover`: make a bag whose writer died (SIGKILL, power loss) whole again.
//!
//! A killed writer leaves its last file without summary, footer and end magic, and possibly a
//! chunk cut in the middle; readers refuse such a file. Recovery reads it linearly, keeps every
//! record up to the first damaged one, writes those into a complete file under the same name
//! (the damaged original is kept beside it as `<name>.unfinished`), and rebuilds metadata.yaml
//! from the files actually present.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::error::BagError;
use mcap::read::{ChunkFlattener, Options};
use mcap::records::{MessageHeader, Record};

use crate::metadata::{BagInfo, FileSummary, TopicEntry, DEFAULT_QOS_YAML};
use crate::writer::library;

/// What recovery did to one file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileOutcome {
    pub name: String,
    /// `None`: the file was complete and left alone.
    pub salvaged_messages: Option<u64>,
}

/// The MCAP files of a bag directory in split order (`<stem>_<n>.mcap` by n).
fn mcap_files(dir: &Path) -> Result<Vec<PathBuf>, BagError> {
    let mut files: Vec<(u64, String, PathBuf)> = std::fs::read_dir(dir)
        .map_err(BagError::io(dir, "cannot read"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .map(|p| {
            let stem = p
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            let index = stem
                .rsplit('_')
                .next()
                .and_then(|n| n.parse().ok())
                .unwrap_or(u64::MAX);
            (index, stem, p)
        })
        .collect();
    files.sort();
    Ok(files.into_iter().map(|(_, _, p)| p).collect())
}

fn is_complete(bytes: &[u8]) -> bool {
    matches!(mcap::read::Summary::read(bytes), Ok(Some(_)))
}

/// Rewrite the readable part of a damaged file at `path`; returns the messages kept.
fn salvage(path: &Path, bytes: &[u8]) -> Result<u64, BagError> {
    let temp = path.with_extension("mcap.recovering");
    let out = File::create(&temp).map_err(BagError::io(&temp, "cannot create"))?;
    // Recovery is rare and small: the `mcap` crate's writer, zstd level 1, profile `ros2`.
    let mut writer = mcap::WriteOptions::new()
        .profile("ros2")
        .library(library())
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(1)
        .compression_threads(0)
        .create(BufWriter::new(out))?;
    // Old id -> id in the new file.
    let mut schemas: BTreeMap<u16, u16> = BTreeMap::new();
    let mut channels: BTreeMap<u16, u16> = BTreeMap::new();
    let mut kept = 0u64;
    for record in ChunkFlattener::new_with_options(bytes, Options::IgnoreEndMagic.into())? {
        // The first damaged record ends what can be trusted.
        let Ok(record) = record else { break };
        match record {
            Record::Schema { header, data } => {
                let id = writer.add_schema(&header.name, &header.encoding, &data)?;
                schemas.insert(header.id, id);
            }
            Record::Channel(c) => {
                let schema_id = schemas.get(&c.schema_id).copied().unwrap_or(0);
                let id =
                    writer.add_channel(schema_id, &c.topic, &c.message_encoding, &c.metadata)?;
                channels.insert(c.id, id);
            }
            Record::Message { header, data } => {
                if let Some(&channel_id) = channels.get(&header.channel_id) {
                    writer.write_to_known_channel(
                        &MessageHeader {
                            channel_id,
                            ..header
                        },
                        &data,
                    )?;
                    kept += 1;
                }
            }
            _ => {}
        }
    }
    writer.finish()?;
    let file = writer
        .into_inner()
        .into_inner()
        .map_err(|e| e.into_error())?;
    file.sync_all()?;
    drop(file);
    let unfinished = path.with_extension("mcap.unfinished");
    std::fs::rename(path, &unfinished)?;
    std::fs::rename(&temp, path)?;
    Ok(kept)
}

/// Topics, per-file counts and times of complete files, for metadata.yaml.
fn index(files: &[PathBuf]) -> Result<(Vec<TopicEntry>, Vec<FileSummary>), BagError> {
    let mut topics: Vec<TopicEntry> = Vec::new();
    let mut summaries = Vec::new();
    for path in files {
        let bytes = std::fs::read(path)?;
        let mut summary = FileSummary {
            path: path
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
            start_ns: u64::MAX,
            ..FileSummary::default()
        };
        for message in mcap::MessageStream::new(&bytes)? {
            let message = message.map_err(BagError::mcap(path))?;
            let c = &message.channel;
            let type_name = c
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default();
            let i = match topics.iter().position(|t| t.name == c.topic) {
                Some(i) => i,
                None => {
                    topics.push(TopicEntry {
                        name: c.topic.clone(),
                        type_name,
                        qos_yaml: c
                            .metadata
                            .get("offered_qos_profiles")
                            .cloned()
                            .unwrap_or_else(|| DEFAULT_QOS_YAML.to_string()),
                    });
                    topics.len() - 1
                }
            };
            if summary.counts.len() <= i {
                summary.counts.resize(i + 1, 0);
            }
            summary.counts[i] += 1;
            summary.start_ns = summary.start_ns.min(message.log_time);
            summary.end_ns = summary.end_ns.max(message.log_time);
        }
        if summary.start_ns == u64::MAX {
            summary.start_ns = 0;
        }
        summaries.push(summary);
    }
    Ok((topics, summaries))
}

/// Recover the bag in `dir`: salvage damaged files, then rewrite metadata.yaml to list every
/// file with its real counts.
pub fn recover(dir: &Path) -> Result<(Vec<FileOutcome>, BagInfo), BagError> {
    let files = mcap_files(dir)?;
    if files.is_empty() {
        return Err(BagError::NoFiles {
            dir: dir.to_path_buf(),
        });
    }
    let mut outcomes = Vec::new();
    for path in &files {
        let bytes = std::fs::read(path).map_err(BagError::io(path, "cannot read"))?;
        let name = path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let salvaged_messages = if is_complete(&bytes) {
            None
        } else {
            Some(salvage(path, &bytes).map_err(|e| BagError::Recover {
                path: path.clone(),
                source: Box::new(e),
            })?)
        };
        outcomes.push(FileOutcome {
            name,
            salvaged_messages,
        });
    }
    let (topics, summaries) = index(&files)?;
    let info = BagInfo::new(&topics, &summaries);
    info.write(dir)
        .map_err(BagError::io(dir, "cannot write metadata.yaml"))?;
    Ok((outcomes, info))
}
