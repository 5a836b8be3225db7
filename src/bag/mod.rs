//! rosbag2 bags (DESIGN.md §5): directories of MCAP files and a `metadata.yaml` that `rosbags`,
//! `ros2 bag` and Foxglove read, written natively. One module per concept:
//!
//! - [`schema`]: `ros2msg` schemas with every dependent definition (texts embedded).
//! - [`cdr`]: payloads with the 4-byte CDR encapsulation header.
//! - [`metadata`]: `metadata.yaml` version 8 and the QoS text.
//! - [`mcap_file`]: one MCAP file, chunks compressed and written in a second thread.
//! - [`writer`]: the bag: MCAP files with zstd chunks, splitting, atomic metadata rewrites.
//! - [`reader`]: messages back out of a bag.
//! - [`recover`]: completing the files of a writer that was killed.
//! - [`plant_topics`]: the live plant's topics and messages, for offline bags and the recorder.
//! - [`reference`]: a bag's speed topic as a drive cycle.

pub mod cdr;
pub mod mcap_file;
pub mod metadata;
pub mod plant_topics;
pub mod reader;
pub mod recover;
pub mod reference;
pub mod schema;
pub mod writer;

pub use reader::Bag;
pub use writer::{BagWriter, TopicId, WriterOptions};
