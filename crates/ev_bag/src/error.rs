//! What can go wrong with a bag, as data: the file or directory, what was being done, and the
//! underlying error as the source (printed after the variant's own text, `a: b`, by a caller
//! that shows the chain).

use std::io;
use std::path::PathBuf;

use crate::cdr::CdrError;
use crate::schema::UnknownType;

/// What a message visitor may fail with: any error, handed back to the caller as it is.
pub type VisitError = Box<dyn std::error::Error + Send + Sync>;

/// A bag that cannot be written, read or recovered.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// A file or directory operation failed (`what`: "cannot create", "cannot read", …).
    #[error("{}: {what}", path.display())]
    Io {
        path: PathBuf,
        what: &'static str,
        #[source]
        source: io::Error,
    },
    /// An MCAP file that cannot be parsed.
    #[error("{}", path.display())]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    /// A chunk whose header declares more uncompressed bytes than a reader here allocates.
    #[error("{}: a chunk declares {uncompressed_bytes} bytes uncompressed, more than the {limit_bytes} a chunk may hold", path.display())]
    ChunkTooLarge {
        path: PathBuf,
        uncompressed_bytes: u64,
        limit_bytes: u64,
    },
    /// A record inside a chunk whose declared length runs past the chunk's end.
    #[error("{}: a record in a chunk declares {length_bytes} bytes, the chunk has {room_bytes} left", path.display())]
    ChunkRecord {
        path: PathBuf,
        length_bytes: u64,
        room_bytes: u64,
    },
    /// A `metadata.yaml` that cannot be read or parsed.
    #[error("{}", path.display())]
    Metadata {
        path: PathBuf,
        #[source]
        source: MetadataError,
    },
    /// A stored payload that does not decode as its type.
    #[error("{topic} ({type_name})")]
    Decode {
        topic: String,
        type_name: String,
        #[source]
        source: CdrError,
    },
    #[error(transparent)]
    UnknownType(#[from] UnknownType),
    #[error("{}: is a file; a bag is written into a new directory", dir.display())]
    IsFile { dir: PathBuf },
    #[error("{}: exists and is not empty; a bag needs a new directory", dir.display())]
    NotEmpty { dir: PathBuf },
    #[error("the split period must be positive")]
    ZeroSplit,
    #[error("zstd level {level}")]
    Zstd {
        level: i32,
        #[source]
        source: io::Error,
    },
    #[error("cannot start the bag writing thread")]
    Thread(#[source] io::Error),
    #[error("topic {name} is already in the bag as {existing}, not {requested}")]
    TopicType {
        name: String,
        existing: String,
        requested: String,
    },
    /// The MCAP writing thread stopped: its I/O error, or `reason` when it has none.
    #[error("{}: writing failed", path.display())]
    WriteFailed {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    #[error("{}: writing failed: {reason}", path.display())]
    WriterGone { path: PathBuf, reason: &'static str },
    #[error("{}: the writing thread panicked", path.display())]
    Panicked { path: PathBuf },
    #[error("{}: the bag is already finished", dir.display())]
    Finished { dir: PathBuf },
    #[error("{}: the bag stopped after a failed write", dir.display())]
    Failed { dir: PathBuf },
    /// The write that stopped the bag, with what metadata.yaml still lists.
    #[error(
        "bag {}: stopped; metadata.yaml lists its {files} finished file(s) with {messages} messages \
         (`ev_plant bag recover {}` salvages what the unfinished file holds)",
        dir.display(),
        dir.display()
    )]
    Stopped {
        dir: PathBuf,
        files: usize,
        messages: u64,
        #[source]
        source: Box<BagError>,
    },
    #[error("{}: storage `{storage}` is not supported (only mcap)", dir.display())]
    Storage { dir: PathBuf, storage: String },
    #[error("{}: no .mcap files", dir.display())]
    NoFiles { dir: PathBuf },
    #[error("{}: cannot recover", path.display())]
    Recover {
        path: PathBuf,
        #[source]
        source: Box<BagError>,
    },
    #[error(transparent)]
    Visitor(VisitError),
    #[error(transparent)]
    PlainIo(#[from] io::Error),
    #[error(transparent)]
    PlainMcap(#[from] mcap::McapError),
}

/// Why a `metadata.yaml` was refused.
#[derive(Debug, thiserror::Error)]
pub enum MetadataError {
    #[error(transparent)]
    Read(#[from] io::Error),
    #[error(transparent)]
    Parse(#[from] serde_yaml::Error),
}

impl BagError {
    /// `Io` for `path`, as a `map_err` argument.
    pub(crate) fn io(path: &std::path::Path, what: &'static str) -> impl FnOnce(io::Error) -> Self {
        let path = path.to_path_buf();
        move |source| Self::Io { path, what, source }
    }

    /// `Mcap` for `path`, as a `map_err` argument.
    pub(crate) fn mcap(path: &std::path::Path) -> impl FnOnce(mcap::McapError) -> Self {
        let path = path.to_path_buf();
        move |source| Self::Mcap { path, source }
    }
}
