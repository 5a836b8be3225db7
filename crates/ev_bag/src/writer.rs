//! The rosbag2 writer: a bag directory of MCAP files (`<stem>_<n>.mcap`, zstd chunks, profile
//! `ros2`) and its `metadata.yaml`.
//!
//! Durability: with a split period the writer starts a new file when a message's time passes
//! the period, and rewrites metadata.yaml (atomically) to list only the files already finished,
//! so a crash leaves a bag that opens with every finished split. [`BagWriter::flush`] closes the
//! current chunk, bounding what a crash can take from the unfinished file to what came since
//! (`bag recover` returns the rest). Dropping the writer finishes the bag.
//!
//! Speed: messages are encoded by hand ([`cdr::CdrEncode`]) straight into the open chunk of an
//! [`McapFile`], which compresses and writes in a second thread (BENCHMARKS.md, bags).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::BagError;

use crate::cdr::{self, CdrEncode};
use crate::mcap_file::McapFile;
use crate::metadata::{BagInfo, FileSummary, TopicEntry, DEFAULT_QOS_YAML};
use crate::schema;
use ev_msgs::RosType;

/// Index of a topic in the bag (its order in metadata.yaml).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicId(usize);

#[derive(Debug, Clone, PartialEq)]
pub struct WriterOptions {
    /// Start a new file once a message is this far past the current file's first one.
    pub split_ns: Option<u64>,
    /// zstd chunk target size before compression [bytes].
    pub chunk_bytes: u64,
    /// zstd level of the chunks: negative levels are zstd's fast modes.
    pub zstd_level: i32,
}

/// The default zstd level, a fast mode (`zstd --fast=3`): on a WLTC bag it compresses ~1.5× as
/// fast as level 1 for a ~7 % larger bag (BENCHMARKS.md, bags; benches/bag_overhead.py).
pub const DEFAULT_ZSTD_LEVEL: i32 = -3;

impl Default for WriterOptions {
    fn default() -> Self {
        Self {
            split_ns: None,
            chunk_bytes: 1 << 20,
            zstd_level: DEFAULT_ZSTD_LEVEL,
        }
    }
}

struct Topic {
    entry: TopicEntry,
    schema: String,
}

struct OpenFile {
    writer: McapFile,
    /// Channel of each topic in this file, created on the topic's first message here.
    channels: Vec<Option<u16>>,
    summary: FileSummary,
}

pub struct BagWriter {
    dir: PathBuf,
    stem: String,
    options: WriterOptions,
    topics: Vec<Topic>,
    current: Option<OpenFile>,
    finished: Vec<FileSummary>,
    done: bool,
    /// A write failed (full disk): the open file is left as it is, unlisted.
    failed: bool,
    /// Files listed by the metadata.yaml on disk.
    listed: usize,
}

/// The file name stem rosbag2 uses: the directory's name.
fn stem_of(dir: &Path) -> String {
    dir.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| "bag".into())
}

/// The library string in every MCAP header the project writes.
pub(super) fn library() -> String {
    format!("ev_plant {}", env!("CARGO_PKG_VERSION"))
}

pub fn file_name(stem: &str, index: usize) -> String {
    format!("{stem}_{index}.mcap")
}

impl BagWriter {
    /// Create the bag directory `dir`; refuses a directory that exists and is not empty (as
    /// `ros2 bag record -o` does), so a bag is never mixed into another.
    pub fn create(dir: &Path, options: WriterOptions) -> Result<Self, BagError> {
        if dir.exists() && !dir.is_dir() {
            return Err(BagError::IsFile {
                dir: dir.to_path_buf(),
            });
        }
        if dir.exists()
            && std::fs::read_dir(dir)
                .map_err(BagError::io(dir, "cannot read"))?
                .next()
                .is_some()
        {
            return Err(BagError::NotEmpty {
                dir: dir.to_path_buf(),
            });
        }
        std::fs::create_dir_all(dir).map_err(BagError::io(dir, "cannot create"))?;
        if options.split_ns == Some(0) {
            return Err(BagError::ZeroSplit);
        }
        let mut writer = Self {
            dir: dir.to_path_buf(),
            stem: stem_of(dir),
            options,
            topics: Vec::new(),
            current: None,
            finished: Vec::new(),
            done: false,
            failed: false,
            listed: 0,
        };
        // An empty but valid bag from the start, so even a writer killed before its first
        // split leaves a directory that readers open.
        writer.write_metadata()?;
        Ok(writer)
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Register a topic of type `type_name` (`pkg/msg/Type`) offered with the default QoS.
    pub fn add_topic_named(&mut self, name: &str, type_name: &str) -> Result<TopicId, BagError> {
        if let Some(i) = self.topics.iter().position(|t| t.entry.name == name) {
            if self.topics[i].entry.type_name != type_name {
                return Err(BagError::TopicType {
                    name: name.to_string(),
                    existing: self.topics[i].entry.type_name.clone(),
                    requested: type_name.to_string(),
                });
            }
            return Ok(TopicId(i));
        }
        let schema = schema::ros2msg(type_name)?;
        self.topics.push(Topic {
            entry: TopicEntry {
                name: name.to_string(),
                type_name: type_name.to_string(),
                qos_yaml: DEFAULT_QOS_YAML.to_string(),
            },
            schema,
        });
        if let Some(file) = &mut self.current {
            file.channels.push(None);
            file.summary.counts.push(0);
        }
        Ok(TopicId(self.topics.len() - 1))
    }

    pub fn add_topic<M: RosType>(&mut self, name: &str) -> Result<TopicId, BagError> {
        self.add_topic_named(name, &M::full_type())
    }

    /// Messages written so far, all files.
    pub fn message_count(&self) -> u64 {
        self.finished
            .iter()
            .map(FileSummary::message_count)
            .sum::<u64>()
            + self
                .current
                .as_ref()
                .map_or(0, |f| f.summary.message_count())
    }

    /// Encode `message` as CDR and write it at `time_ns` (log and publish time).
    pub fn write<M: CdrEncode>(
        &mut self,
        topic: TopicId,
        time_ns: u64,
        message: &M,
    ) -> Result<(), BagError> {
        self.write_with(topic, time_ns, |buf| cdr::encode_payload(buf, message))
    }

    /// Write an already encoded CDR payload (encapsulation header included).
    pub fn write_payload(
        &mut self,
        topic: TopicId,
        time_ns: u64,
        payload: &[u8],
    ) -> Result<(), BagError> {
        self.write_with(topic, time_ns, |buf| buf.extend_from_slice(payload))
    }

    fn write_with(
        &mut self,
        topic: TopicId,
        time_ns: u64,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> Result<(), BagError> {
        if self.done || self.failed {
            return Err(BagError::Finished {
                dir: self.dir.clone(),
            });
        }
        let result = self.write_unchecked(topic, time_ns, encode);
        result.map_err(|e| self.fail(e))
    }

    /// After a failed write (typically a full disk) the bag stops: metadata.yaml keeps listing
    /// the finished files, and the error says so.
    fn fail(&mut self, e: BagError) -> BagError {
        self.failed = true;
        let listed = &self.finished[..self.listed];
        BagError::Stopped {
            dir: self.dir.clone(),
            files: listed.len(),
            messages: listed.iter().map(FileSummary::message_count).sum(),
            source: Box::new(e),
        }
    }

    fn write_unchecked(
        &mut self,
        topic: TopicId,
        time_ns: u64,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> Result<(), BagError> {
        let due_split = match (&self.current, self.options.split_ns) {
            (Some(file), Some(split)) if file.summary.message_count() > 0 => {
                time_ns.saturating_sub(file.summary.start_ns) >= split
            }
            _ => false,
        };
        if due_split {
            self.finish_file()?;
            self.write_metadata()?;
        }
        if self.current.is_none() {
            self.open_file()?;
        }
        let file = self.current.as_mut().expect("opened above");
        let channel = match file.channels[topic.0] {
            Some(id) => id,
            None => {
                let t = &self.topics[topic.0];
                let schema_id =
                    file.writer
                        .schema(&t.entry.type_name, "ros2msg", t.schema.as_bytes());
                let metadata = BTreeMap::from([
                    ("offered_qos_profiles".to_string(), t.entry.qos_yaml.clone()),
                    ("topic_type_hash".to_string(), String::new()),
                ]);
                let id = file
                    .writer
                    .channel(schema_id, &t.entry.name, "cdr", &metadata);
                file.channels[topic.0] = Some(id);
                id
            }
        };
        file.writer.message(channel, time_ns, encode)?;
        let s = &mut file.summary;
        if s.message_count() == 0 {
            s.start_ns = time_ns;
            s.end_ns = time_ns;
        } else {
            s.start_ns = s.start_ns.min(time_ns);
            s.end_ns = s.end_ns.max(time_ns);
        }
        s.counts[topic.0] += 1;
        Ok(())
    }

    fn open_file(&mut self) -> Result<(), BagError> {
        let name = file_name(&self.stem, self.finished.len());
        let writer = McapFile::create(
            &self.dir.join(&name),
            &library(),
            self.options.chunk_bytes,
            self.options.zstd_level,
        )?;
        self.current = Some(OpenFile {
            writer,
            channels: vec![None; self.topics.len()],
            summary: FileSummary {
                path: name,
                counts: vec![0; self.topics.len()],
                ..FileSummary::default()
            },
        });
        Ok(())
    }

    fn finish_file(&mut self) -> Result<(), BagError> {
        if let Some(file) = self.current.take() {
            file.writer.finish()?;
            self.finished.push(file.summary);
        }
        Ok(())
    }

    /// Rewrite metadata.yaml (atomically) listing the finished files.
    fn write_metadata(&mut self) -> Result<(), BagError> {
        let entries: Vec<TopicEntry> = self.topics.iter().map(|t| t.entry.clone()).collect();
        BagInfo::new(&entries, &self.finished)
            .write(&self.dir)
            .map_err(BagError::io(&self.dir, "cannot write metadata.yaml"))?;
        self.listed = self.finished.len();
        Ok(())
    }

    /// Close the current chunk and push it to the file: what a crash can lose from now on is
    /// only what is written after this call.
    pub fn flush(&mut self) -> Result<(), BagError> {
        if self.failed {
            return Err(BagError::Failed {
                dir: self.dir.clone(),
            });
        }
        if let Some(file) = &mut self.current {
            if let Err(e) = file.writer.flush() {
                return Err(self.fail(e));
            }
        }
        Ok(())
    }

    /// Finish the last file and write the complete metadata.yaml.
    pub fn finish(mut self) -> Result<BagInfo, BagError> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<BagInfo, BagError> {
        if self.failed {
            return Err(BagError::Failed {
                dir: self.dir.clone(),
            });
        }
        self.done = true;
        if let Err(e) = self.finish_file() {
            return Err(self.fail(e));
        }
        self.write_metadata()?;
        BagInfo::read(&self.dir)
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        // After a failure the error has been reported; the bag stays as metadata.yaml lists it.
        if !self.done && !self.failed {
            if let Err(e) = self.finish_inner() {
                eprintln!("error: {}: finishing the bag: {e:#}", self.dir.display());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reader::Bag;
    use crate::recover::recover;
    use ev_msgs::{Float64, Header, Time, VehicleState};

    fn state(step: u64) -> VehicleState {
        VehicleState {
            header: Header {
                stamp: Time::from_ns(step * 10_000_000),
                frame_id: "odom".into(),
            },
            step,
            speed_mps: step as f64 * 0.5,
            limit_motor_rpm: step % 3 == 0,
            ..VehicleState::default()
        }
    }

    /// Write `n` steps of two topics at 100 Hz.
    fn fill(writer: &mut BagWriter, n: u64) -> (TopicId, TopicId) {
        let speed = writer.add_topic::<Float64>("/vehicle/speed").unwrap();
        let states = writer.add_topic::<VehicleState>("/vehicle/state").unwrap();
        for k in 0..n {
            let t = k * 10_000_000;
            writer.write(speed, t, &Float64 { data: k as f64 }).unwrap();
            writer.write(states, t, &state(k)).unwrap();
        }
        (speed, states)
    }

    fn read_back(dir: &Path) -> (Vec<f64>, Vec<VehicleState>) {
        let bag = Bag::open(dir).unwrap();
        let (mut speeds, mut states) = (Vec::new(), Vec::new());
        bag.visit(&mut |m| {
            match m.topic {
                "/vehicle/speed" => speeds.push(m.decode::<Float64>()?.data),
                "/vehicle/state" => states.push(m.decode::<VehicleState>()?),
                other => panic!("unexpected topic {other}"),
            }
            Ok(())
        })
        .unwrap();
        (speeds, states)
    }

    #[test]
    fn a_chunk_declaring_exabytes_uncompressed_is_refused_before_any_allocation() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        let mut writer = BagWriter::create(&dir, WriterOptions::default()).unwrap();
        fill(&mut writer, 50);
        writer.finish().unwrap();
        let path = dir.join("run_0.mcap");
        let mut bytes = std::fs::read(&path).unwrap();
        // Walk the records (after the 8-byte magic: opcode, u64 length, body) to the first
        // chunk (opcode 0x06); its body starts with two u64 times, then uncompressed_size.
        let mut at = 8;
        while bytes[at] != 0x06 {
            at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        }
        let size_at = at + 9 + 16;
        let declared = u64::from_le_bytes(bytes[size_at..size_at + 8].try_into().unwrap());
        assert!(declared > 0 && declared <= crate::reader::MAX_CHUNK_BYTES);
        // The size a fuzzed bag declared: reading it allocated 9.1 EB and aborted.
        bytes[size_at..size_at + 8].copy_from_slice(&9_114_511_980_289_483_056u64.to_le_bytes());
        std::fs::write(&path, bytes).unwrap();
        let err = Bag::open(&dir).unwrap().visit(&mut |_| Ok(())).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "{}: a chunk declares 9114511980289483056 bytes uncompressed, more than the \
                 1073741824 a chunk may hold",
                path.display()
            )
        );
    }

    #[test]
    fn splits_list_every_file_and_read_back_every_message() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        let mut writer = BagWriter::create(
            &dir,
            WriterOptions {
                split_ns: Some(1_000_000_000),
                ..WriterOptions::default()
            },
        )
        .unwrap();
        fill(&mut writer, 250);
        // Mid-run, metadata.yaml lists only the two finished one-second files.
        let partial = BagInfo::read(&dir).unwrap();
        assert_eq!(partial.relative_file_paths, ["run_0.mcap", "run_1.mcap"]);
        assert_eq!(partial.message_count, 400);
        let info = writer.finish().unwrap();
        assert_eq!(info.relative_file_paths.len(), 3);
        assert_eq!(info.message_count, 500);
        assert_eq!(info.topics_with_message_count[1].message_count, 250);
        assert_eq!(info.duration.nanoseconds, 2_490_000_000);
        let (speeds, states) = read_back(&dir);
        assert_eq!(speeds, (0..250).map(|k| k as f64).collect::<Vec<_>>());
        assert_eq!(states, (0..250).map(state).collect::<Vec<_>>());
    }

    #[test]
    fn a_killed_writer_is_recovered_up_to_its_last_flush() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("crash");
        let mut writer = BagWriter::create(&dir, WriterOptions::default()).unwrap();
        let (speed, _) = fill(&mut writer, 100);
        writer.flush().unwrap();
        // Written after the last flush: in the open chunk, lost with the process.
        writer
            .write(speed, 5_000_000_000, &Float64 { data: -1.0 })
            .unwrap();
        std::mem::forget(writer); // no Drop: as SIGKILL leaves it
        assert!(
            Bag::open(&dir).unwrap().visit(&mut |_| Ok(())).is_ok(),
            "metadata.yaml lists no unfinished file"
        );
        let (outcomes, info) = recover(&dir).unwrap();
        assert_eq!(outcomes[0].salvaged_messages, Some(200));
        assert_eq!(info.message_count, 200);
        let (speeds, states) = read_back(&dir);
        assert_eq!(speeds.len(), 100);
        assert_eq!(states.last().unwrap(), &state(99));
        // A second pass finds nothing to do.
        assert_eq!(recover(&dir).unwrap().0[0].salvaged_messages, None);
    }

    #[test]
    fn refuses_a_non_empty_directory_and_a_retyped_topic() {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::write(tmp.path().join("x"), "").unwrap();
        assert!(BagWriter::create(tmp.path(), WriterOptions::default()).is_err());
        let mut writer =
            BagWriter::create(&tmp.path().join("bag"), WriterOptions::default()).unwrap();
        writer.add_topic::<Float64>("/a").unwrap();
        assert!(writer.add_topic::<VehicleState>("/a").is_err());
    }
}
