//! Reading bags back: every message of the files metadata.yaml lists, in file order, with its
//! topic and type. Used by `bag info`, by `simulate --reference-bag` and by the tests; files are
//! read whole (the bags this project makes are small; a long recording is split).

use std::path::Path;

use crate::error::{BagError, VisitError};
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
    pub fn decode<M: DeserializeOwned>(&self) -> Result<M, BagError> {
        cdr::decode(self.payload).map_err(|source| BagError::Decode {
            topic: self.topic.to_string(),
            type_name: self.type_name.to_string(),
            source,
        })
    }
}

/// The most uncompressed bytes a chunk may declare: the reader allocates a chunk's declared
/// size before decompressing it, and a damaged header may declare exabytes (writers' chunks are
/// a few MiB: rosbag2's default is 768 KiB).
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// Refuse, before the MCAP reader sees them, the damaged chunks it would answer by allocating
/// what they declare (and aborting): a chunk declaring more than [`MAX_CHUNK_BYTES`]
/// uncompressed, and a record inside a chunk whose length runs past the chunk's end. Chunks
/// that do not decompress are left to the reader, which reports them.
fn check_chunks(path: &Path, bytes: &[u8]) -> Result<(), BagError> {
    for record in mcap::read::LinearReader::new(bytes).map_err(BagError::mcap(path))? {
        let mcap::records::Record::Chunk { header, data } = record.map_err(BagError::mcap(path))?
        else {
            continue;
        };
        if header.uncompressed_size > MAX_CHUNK_BYTES {
            return Err(BagError::ChunkTooLarge {
                path: path.to_path_buf(),
                uncompressed_bytes: header.uncompressed_size,
                limit_bytes: MAX_CHUNK_BYTES,
            });
        }
        let inner = match header.compression.as_str() {
            "" => data.into_owned(),
            "zstd" => match zstd::bulk::decompress(&data, header.uncompressed_size as usize) {
                Ok(inner) => inner,
                Err(_) => continue,
            },
            _ => continue,
        };
        // Records: opcode, u64 length, body.
        let mut at = 0usize;
        while let Some(length) = inner.get(at + 1..at + 9) {
            let length_bytes = u64::from_le_bytes(length.try_into().expect("8 bytes"));
            let room_bytes = (inner.len() - at - 9) as u64;
            if length_bytes > room_bytes {
                return Err(BagError::ChunkRecord {
                    path: path.to_path_buf(),
                    length_bytes,
                    room_bytes,
                });
            }
            at += 9 + length_bytes as usize;
        }
    }
    Ok(())
}

/// Call `visit` with every message of one MCAP file; the file must be complete (footer and end
/// magic), as rosbags and ros2 bag require.
pub fn visit_file(
    path: &Path,
    visit: &mut dyn FnMut(StoredMessage) -> Result<(), VisitError>,
) -> Result<(), BagError> {
    let bytes = std::fs::read(path).map_err(BagError::io(path, "cannot read"))?;
    check_chunks(path, &bytes)?;
    for message in mcap::MessageStream::new(&bytes).map_err(BagError::mcap(path))? {
        let message = message.map_err(BagError::mcap(path))?;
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
        })
        .map_err(BagError::Visitor)?;
    }
    Ok(())
}

/// A bag directory opened through its metadata.yaml.
pub struct Bag {
    pub dir: std::path::PathBuf,
    pub info: BagInfo,
}

impl Bag {
    pub fn open(dir: &Path) -> Result<Self, BagError> {
        let info = BagInfo::read(dir)?;
        if info.storage_identifier != "mcap" {
            return Err(BagError::Storage {
                dir: dir.to_path_buf(),
                storage: info.storage_identifier,
            });
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            info,
        })
    }

    /// Every message of every listed file, in file order.
    pub fn visit(
        &self,
        visit: &mut dyn FnMut(StoredMessage) -> Result<(), VisitError>,
    ) -> Result<(), BagError> {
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
