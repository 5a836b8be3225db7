//! One MCAP file of a bag, written for throughput: the caller's thread frames each record
//! straight into the open chunk's buffer; a second thread compresses every full chunk with zstd
//! in one call and writes it, with its message indexes, to the file. `finish` adds the summary
//! (schemas, channels, chunk indexes, statistics, summary offsets) and the footer.
//!
//! Why not `mcap::Writer`: it streams every record field through zstd's streaming encoder
//! (~5 small writes per message), which a profile of `simulate --bag` put at ~45 % of the run,
//! more than the compression itself; and it compresses in the caller's thread. The records are
//! those of the MCAP spec (v0) as `mcap::Writer` and rosbags' writer lay them out: schema and
//! channel records inside the chunk that first uses them and again in the summary, one message
//! index record per channel after each chunk, CRCs of chunk contents, data section and summary.
//! Readers: rosbags (tests), the `mcap` crate (`bag::reader`, `bag recover`).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;

use crate::error::BagError;

pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const STATISTICS: u8 = 0x0B;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// Little-endian MCAP primitives appended to a buffer.
trait Put {
    fn u16(&mut self, v: u16);
    fn u32(&mut self, v: u32);
    fn u64(&mut self, v: u64);
    fn string(&mut self, s: &str);
    /// A record: opcode, then a placeholder length that [`Put::close_record`] fills in.
    fn open_record(&mut self, opcode: u8) -> usize;
    fn close_record(&mut self, start: usize);
}

impl Put for Vec<u8> {
    fn u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.extend_from_slice(s.as_bytes());
    }
    fn open_record(&mut self, opcode: u8) -> usize {
        let start = self.len();
        self.push(opcode);
        self.u64(0);
        start
    }
    fn close_record(&mut self, start: usize) {
        let length = (self.len() - start - 9) as u64;
        self[start + 1..start + 9].copy_from_slice(&length.to_le_bytes());
    }
}

/// The records of the open chunk and their index.
#[derive(Default)]
struct Chunk {
    records: Vec<u8>,
    /// Per channel id: (log time, offset of the message record in `records`).
    index: Vec<Vec<(u64, u64)>>,
    start_ns: u64,
    end_ns: u64,
    messages: u64,
}

impl Chunk {
    fn clear(&mut self) {
        self.records.clear();
        self.index.iter_mut().for_each(Vec::clear);
        self.messages = 0;
    }
}

enum Job {
    Chunk(Chunk),
    /// Push everything written so far to the file (the OS), then answer.
    Sync(SyncSender<()>),
    /// Write the summary and footer, sync, and end.
    Finish(Summary),
}

/// What the caller's thread knows for the summary.
struct Summary {
    schemas: Vec<u8>,
    channels: Vec<u8>,
    statistics: Vec<u8>,
}

pub struct McapFile {
    path: PathBuf,
    chunk_bytes: usize,
    chunk: Chunk,
    jobs: Option<SyncSender<Job>>,
    spare: Receiver<Chunk>,
    worker: Option<JoinHandle<io::Result<()>>>,
    schema_ids: BTreeMap<String, u16>,
    schemas: Vec<u8>,
    channels: Vec<u8>,
    channel_counts: Vec<u64>,
    chunk_count: u32,
    start_ns: u64,
    end_ns: u64,
}

/// The writing thread's side: file, offsets, CRC of the data section, chunk indexes.
struct Sink {
    file: BufWriter<File>,
    position: u64,
    data_crc: crc32fast::Hasher,
    zstd: zstd::bulk::Compressor<'static>,
    compressed: Vec<u8>,
    scratch: Vec<u8>,
    chunk_indexes: Vec<u8>,
}

impl Sink {
    fn put(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.data_crc.update(bytes);
        self.position += bytes.len() as u64;
        self.file.write_all(bytes)
    }

    fn chunk(&mut self, chunk: &Chunk) -> io::Result<()> {
        let records = &chunk.records;
        self.compressed.clear();
        self.compressed
            .reserve(zstd::zstd_safe::compress_bound(records.len()));
        self.zstd
            .compress_to_buffer(records, &mut self.compressed)?;
        let chunk_start = self.position;
        let h = &mut self.scratch;
        h.clear();
        h.push(op::CHUNK);
        h.u64(8 + 8 + 8 + 4 + 4 + 4 + 8 + self.compressed.len() as u64);
        h.u64(chunk.start_ns);
        h.u64(chunk.end_ns);
        h.u64(records.len() as u64);
        h.u32(crc32fast::hash(records));
        h.string("zstd");
        h.u64(self.compressed.len() as u64);
        let header = std::mem::take(&mut self.scratch);
        self.put(&header)?;
        let compressed = std::mem::take(&mut self.compressed);
        let written = self.put(&compressed);
        self.compressed = compressed;
        written?;
        let chunk_end = self.position;
        // One message index record per channel with messages in this chunk.
        let mut indexes = header;
        indexes.clear();
        let mut offsets = Vec::new();
        for (channel, entries) in chunk.index.iter().enumerate() {
            if entries.is_empty() {
                continue;
            }
            offsets.push((channel as u16, chunk_end + indexes.len() as u64));
            let start = indexes.open_record(op::MESSAGE_INDEX);
            indexes.u16(channel as u16);
            indexes.u32(entries.len() as u32 * 16);
            for &(log_time, offset) in entries {
                indexes.u64(log_time);
                indexes.u64(offset);
            }
            indexes.close_record(start);
        }
        self.put(&indexes)?;
        let c = &mut self.chunk_indexes;
        let start = c.open_record(op::CHUNK_INDEX);
        c.u64(chunk.start_ns);
        c.u64(chunk.end_ns);
        c.u64(chunk_start);
        c.u64(chunk_end - chunk_start);
        c.u32(offsets.len() as u32 * 10);
        for (channel, offset) in offsets {
            c.u16(channel);
            c.u64(offset);
        }
        c.u64(indexes.len() as u64);
        c.string("zstd");
        c.u64(self.compressed.len() as u64);
        c.u64(records.len() as u64);
        c.close_record(start);
        self.scratch = indexes;
        Ok(())
    }

    /// Data end, then the summary section (groups and their offsets), footer, magic.
    fn finish(mut self, summary: Summary) -> io::Result<()> {
        let mut end = Vec::new();
        let start = end.open_record(op::DATA_END);
        end.u32(self.data_crc.clone().finalize());
        end.close_record(start);
        self.put(&end)?;
        let summary_start = self.position;
        let mut s = Vec::new();
        let mut groups = Vec::new();
        let chunk_indexes = std::mem::take(&mut self.chunk_indexes);
        for (opcode, group) in [
            (op::SCHEMA, &summary.schemas),
            (op::CHANNEL, &summary.channels),
            (op::CHUNK_INDEX, &chunk_indexes),
            (op::STATISTICS, &summary.statistics),
        ] {
            if !group.is_empty() {
                groups.push((opcode, summary_start + s.len() as u64, group.len() as u64));
                s.extend_from_slice(group);
            }
        }
        let offsets_start = summary_start + s.len() as u64;
        for (opcode, start_offset, length) in groups {
            let start = s.open_record(op::SUMMARY_OFFSET);
            s.push(opcode);
            s.u64(start_offset);
            s.u64(length);
            s.close_record(start);
        }
        s.push(op::FOOTER);
        s.u64(8 + 8 + 4);
        s.u64(summary_start);
        s.u64(offsets_start);
        let crc = crc32fast::hash(&s);
        s.u32(crc);
        s.extend_from_slice(MAGIC);
        self.file.write_all(&s)?;
        let file = self.file.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()
    }
}

fn worker(mut sink: Sink, jobs: Receiver<Job>, spare: mpsc::Sender<Chunk>) -> io::Result<()> {
    while let Ok(job) = jobs.recv() {
        match job {
            Job::Chunk(mut chunk) => {
                sink.chunk(&chunk)?;
                chunk.clear();
                let _ = spare.send(chunk); // the caller may be gone: nothing to recycle then
            }
            Job::Sync(done) => {
                sink.file.flush()?;
                let _ = done.send(());
            }
            Job::Finish(summary) => return sink.finish(summary),
        }
    }
    // The caller went away without finishing (an error or a crash on its side): what was
    // written stays, as an unfinished file that `bag recover` completes.
    sink.file.flush()
}

impl McapFile {
    /// Create `path` (profile `ros2`) with zstd chunks of about `chunk_bytes` uncompressed.
    pub fn create(
        path: &Path,
        library: &str,
        chunk_bytes: u64,
        zstd_level: i32,
    ) -> Result<Self, BagError> {
        let file = File::create(path).map_err(BagError::io(path, "cannot create"))?;
        let mut head = MAGIC.to_vec();
        let start = head.open_record(op::HEADER);
        head.string("ros2");
        head.string(library);
        head.close_record(start);
        let zstd = zstd::bulk::Compressor::new(zstd_level).map_err(|source| BagError::Zstd {
            level: zstd_level,
            source,
        })?;
        let mut sink = Sink {
            file: BufWriter::with_capacity(1 << 20, file),
            position: 0,
            data_crc: crc32fast::Hasher::new(),
            zstd,
            compressed: Vec::new(),
            scratch: Vec::new(),
            chunk_indexes: Vec::new(),
        };
        sink.put(&head)
            .map_err(BagError::io(path, "cannot write"))?;
        // Two chunks in flight at most: the caller fills the third while the worker compresses.
        let (jobs, inbox) = mpsc::sync_channel(2);
        let (recycle, spare) = mpsc::channel();
        let worker = std::thread::Builder::new()
            .name("bag-writer".into())
            .spawn(move || worker(sink, inbox, recycle))
            .map_err(BagError::Thread)?;
        Ok(Self {
            path: path.to_path_buf(),
            chunk_bytes: chunk_bytes.max(1) as usize,
            chunk: Chunk {
                records: Vec::with_capacity(chunk_bytes as usize + (64 << 10)),
                ..Chunk::default()
            },
            jobs: Some(jobs),
            spare,
            worker: Some(worker),
            schema_ids: BTreeMap::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            channel_counts: Vec::new(),
            chunk_count: 0,
            start_ns: u64::MAX,
            end_ns: 0,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The schema of type `name` (`ros2msg` text `data`), added once per name.
    pub fn schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> u16 {
        if let Some(&id) = self.schema_ids.get(name) {
            return id;
        }
        let id = self.schema_ids.len() as u16 + 1; // 0 means "no schema"
        let start = self.schemas.len();
        let s = &mut self.schemas;
        let record = s.open_record(op::SCHEMA);
        s.u16(id);
        s.string(name);
        s.string(encoding);
        s.u32(data.len() as u32);
        s.extend_from_slice(data);
        s.close_record(record);
        let bytes = self.schemas[start..].to_vec();
        self.chunk.records.extend_from_slice(&bytes);
        self.schema_ids.insert(name.to_string(), id);
        id
    }

    /// A new channel on `topic` (ids 0, 1, …), recorded in the open chunk and the summary.
    pub fn channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> u16 {
        let id = self.channel_counts.len() as u16;
        let start = self.channels.len();
        let c = &mut self.channels;
        let record = c.open_record(op::CHANNEL);
        c.u16(id);
        c.u16(schema_id);
        c.string(topic);
        c.string(message_encoding);
        let mut map = Vec::new();
        for (k, v) in metadata {
            map.string(k);
            map.string(v);
        }
        c.u32(map.len() as u32);
        c.extend_from_slice(&map);
        c.close_record(record);
        self.chunk
            .records
            .extend_from_slice(&self.channels[start..]);
        self.channel_counts.push(0);
        id
    }

    /// A message record whose data `encode` appends to the buffer it is given.
    pub fn message(
        &mut self,
        channel: u16,
        time_ns: u64,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> Result<(), BagError> {
        let sequence = self.channel_counts[channel as usize] as u32;
        let c = &mut self.chunk;
        let offset = c.records.len();
        let r = &mut c.records;
        let record = r.open_record(op::MESSAGE);
        r.u16(channel);
        r.u32(sequence);
        r.u64(time_ns);
        r.u64(time_ns);
        encode(r);
        r.close_record(record);
        if c.index.len() <= channel as usize {
            c.index.resize_with(channel as usize + 1, Vec::new);
        }
        c.index[channel as usize].push((time_ns, offset as u64));
        if c.messages == 0 {
            c.start_ns = time_ns;
            c.end_ns = time_ns;
        } else {
            c.start_ns = c.start_ns.min(time_ns);
            c.end_ns = c.end_ns.max(time_ns);
        }
        c.messages += 1;
        self.start_ns = self.start_ns.min(time_ns);
        self.end_ns = self.end_ns.max(time_ns);
        self.channel_counts[channel as usize] += 1;
        if c.records.len() >= self.chunk_bytes {
            self.send_chunk()?;
        }
        Ok(())
    }

    /// The worker's error, once it has stopped.
    fn failure(&mut self) -> BagError {
        self.jobs = None;
        let path = self.path.clone();
        match self.worker.take().map(JoinHandle::join) {
            Some(Ok(Err(source))) => BagError::WriteFailed { path, source },
            Some(Err(_)) => BagError::WriterGone {
                path,
                reason: "the writing thread panicked",
            },
            Some(Ok(Ok(()))) | None => BagError::WriterGone {
                path,
                reason: "the file is already finished",
            },
        }
    }

    fn send(&mut self, job: Job) -> Result<(), BagError> {
        match self.jobs.as_ref().map(|jobs| jobs.send(job)) {
            Some(Ok(())) => Ok(()),
            _ => Err(self.failure()),
        }
    }

    fn send_chunk(&mut self) -> Result<(), BagError> {
        if self.chunk.records.is_empty() {
            return Ok(());
        }
        let mut next = self.spare.try_recv().unwrap_or_default();
        next.records.reserve(self.chunk_bytes + (64 << 10));
        let full = std::mem::replace(&mut self.chunk, next);
        self.chunk_count += 1;
        self.send(Job::Chunk(full))
    }

    /// Close the open chunk and wait until everything is handed to the OS: a killed process
    /// loses only what comes after.
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.send_chunk()?;
        let (done, wait) = mpsc::sync_channel(1);
        self.send(Job::Sync(done))?;
        wait.recv().map_err(|_| self.failure())
    }

    /// Write the last chunk, the summary and the footer; sync the file.
    pub fn finish(mut self) -> Result<(), BagError> {
        self.send_chunk()?;
        let mut statistics = Vec::new();
        let s = &mut statistics;
        let record = s.open_record(op::STATISTICS);
        let messages: u64 = self.channel_counts.iter().sum();
        s.u64(messages);
        s.u16(self.schema_ids.len() as u16);
        s.u32(self.channel_counts.len() as u32);
        s.u32(0); // attachments
        s.u32(0); // metadata records
        s.u32(self.chunk_count);
        s.u64(if messages > 0 { self.start_ns } else { 0 });
        s.u64(self.end_ns);
        s.u32(self.channel_counts.len() as u32 * 10);
        for (id, &count) in self.channel_counts.iter().enumerate() {
            s.u16(id as u16);
            s.u64(count);
        }
        s.close_record(record);
        let summary = Summary {
            schemas: std::mem::take(&mut self.schemas),
            channels: std::mem::take(&mut self.channels),
            statistics,
        };
        self.send(Job::Finish(summary))?;
        self.jobs = None;
        match self.worker.take().map(JoinHandle::join) {
            Some(Ok(Ok(()))) => Ok(()),
            Some(Ok(Err(source))) => Err(BagError::WriteFailed {
                path: self.path.clone(),
                source,
            }),
            _ => Err(BagError::Panicked {
                path: self.path.clone(),
            }),
        }
    }
}

impl Drop for McapFile {
    /// Unfinished (an error elsewhere): hand over what is buffered and let the worker end.
    fn drop(&mut self) {
        if self.worker.is_some() {
            let _ = self.send_chunk();
            self.jobs = None;
            if let Some(worker) = self.worker.take() {
                let _ = worker.join();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three channels over many small chunks: the `mcap` crate finds every message through the
    /// summary's chunk indexes, the message indexes and a linear read that checks every CRC.
    #[test]
    fn indexes_statistics_and_crcs_agree_with_the_mcap_crate() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("t.mcap");
        let mut file = McapFile::create(&path, "test", 500, 1).unwrap();
        let schema = file.schema("std_msgs/msg/Float64", "ros2msg", b"float64 data");
        assert_eq!(file.schema("std_msgs/msg/Float64", "ros2msg", b"x"), schema);
        let meta = BTreeMap::from([("k".to_string(), "v".to_string())]);
        let channels: Vec<u16> = ["/a", "/b", "/c"]
            .iter()
            .map(|t| file.channel(schema, t, "cdr", &meta))
            .collect();
        for k in 0..300u64 {
            let channel = channels[(k % 3) as usize];
            file.message(channel, 1000 + k, |b| b.extend_from_slice(&k.to_le_bytes()))
                .unwrap();
            if k == 150 {
                file.flush().unwrap();
            }
        }
        file.finish().unwrap();

        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
        let stats = summary.stats.clone().unwrap();
        assert_eq!(stats.message_count, 300);
        assert_eq!(
            (stats.message_start_time, stats.message_end_time),
            (1000, 1299)
        );
        assert_eq!(stats.channel_message_counts[&1], 100);
        assert_eq!(stats.chunk_count as usize, summary.chunk_indexes.len());
        assert!(summary.chunk_indexes.len() > 10);
        assert_eq!(summary.channels[&2].topic, "/c");
        assert_eq!(summary.channels[&2].metadata["k"], "v");
        let mut indexed = 0;
        for index in &summary.chunk_indexes {
            indexed += summary
                .read_message_indexes(&bytes, index)
                .unwrap()
                .values()
                .map(Vec::len)
                .sum::<usize>();
        }
        assert_eq!(indexed, 300);
        let values: Vec<u64> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                assert_eq!(m.log_time, m.publish_time);
                u64::from_le_bytes(m.data[..8].try_into().unwrap())
            })
            .collect();
        assert_eq!(values, (0..300).collect::<Vec<_>>());
        let options = mcap::sans_io::LinearReaderOptions {
            validate_data_section_crc: true,
            validate_summary_section_crc: true,
            validate_chunk_crcs: true,
            ..Default::default()
        };
        let mut reader = mcap::sans_io::LinearReader::new_with_options(options);
        let mut remaining: &[u8] = &bytes;
        let mut records = 0;
        while let Some(event) = reader.next_event() {
            match event.unwrap() {
                mcap::sans_io::LinearReadEvent::ReadRequest(n) => {
                    let n = n.min(remaining.len());
                    reader.insert(n).copy_from_slice(&remaining[..n]);
                    reader.notify_read(n);
                    remaining = &remaining[n..];
                }
                mcap::sans_io::LinearReadEvent::Record { .. } => records += 1,
            }
        }
        assert!(records > 300);
    }
}
