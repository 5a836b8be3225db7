//! ev_bag: rosbag2 bags — directories of MCAP files and a `metadata.yaml` that `rosbags`,
//! `ros2 bag` and Foxglove read — written and read natively. It knows the messages it stores
//! (`ev_msgs`), not the nodes that publish them. One module per concept:
//!
//! - [`error`]: what can go wrong, as data ([`BagError`]).
//! - [`schema`]: `ros2msg` schemas with every dependent definition (texts embedded).
//! - [`cdr`]: payloads with the 4-byte CDR encapsulation header.
//! - [`metadata`]: `metadata.yaml` version 8 and the QoS text.
//! - [`mcap_file`]: one MCAP file, chunks compressed and written in a second thread.
//! - [`writer`]: the bag: MCAP files with zstd chunks, splitting, atomic metadata rewrites.
//! - [`reader`]: messages back out of a bag.
//! - [`recover`]: completing the files of a writer that was killed.
//! - [`output`]: files that are either complete or absent (the metadata, and every output of
//!   the crates above this one).

pub mod cdr;
pub mod error;
pub mod mcap_file;
pub mod metadata;
pub mod output;
pub mod reader;
pub mod recover;
pub mod schema;
pub mod writer;

pub use error::{BagError, VisitError};
pub use reader::Bag;
pub use writer::{BagWriter, TopicId, WriterOptions};
