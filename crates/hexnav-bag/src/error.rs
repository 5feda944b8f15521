//! What can go wrong with a bag: it cannot be opened or a recording cannot
//! be written ([`BagError`], the crate's one error type), or it is damaged
//! part-way ([`Damage`], reported after the messages before it: not an
//! error).

use std::path::PathBuf;

/// A bag that cannot be opened at all, or a recording that cannot be
/// written. Damage found while reading the messages is not an error of this
/// kind: see [`Damage`].
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The path given does not exist.
    #[error("{}: no such file or folder", path.display())]
    NotFound {
        /// The path given.
        path: PathBuf,
    },
    /// `metadata.yaml` lists a file that is not there.
    #[error("{}: listed in metadata.yaml but missing", path.display())]
    MissingFile {
        /// The missing file.
        path: PathBuf,
    },
    /// The operating system refused a read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file being read.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// A rosbag2 SQLite bag (`.db3`).
    #[error(
        "{}: sqlite3 bags are not supported; convert with `ros2 bag convert` (storage_id: mcap) \
         or `rosbags-convert --src BAG --dst OUT --dst-storage mcap`",
        path.display()
    )]
    Sqlite3 {
        /// The bag folder or `.db3` file.
        path: PathBuf,
    },
    /// A storage plugin other than `mcap` or `sqlite3`.
    #[error("{}: storage `{storage}` is not supported (only mcap)", path.display())]
    UnsupportedStorage {
        /// The bag folder.
        path: PathBuf,
        /// `storage_identifier` from `metadata.yaml`.
        storage: String,
    },
    /// rosbag2's own file or message compression (not MCAP chunk compression).
    #[error(
        "{}: rosbag2 {mode} compression ({format}) is not supported; \
         decompress with `ros2 bag convert`",
        path.display()
    )]
    CompressedBag {
        /// The bag folder.
        path: PathBuf,
        /// `compression_mode`: `file` or `message`.
        mode: String,
        /// `compression_format`, e.g. `zstd`.
        format: String,
    },
    /// `metadata.yaml` is not valid YAML or lacks a required field.
    #[error("{}: {message}", path.display())]
    Metadata {
        /// The `metadata.yaml` file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A `metadata.yaml` version this reader does not know.
    #[error(
        "{}: rosbag2 metadata version {version} is not supported (versions 4 to 9 are)",
        path.display()
    )]
    MetadataVersion {
        /// The `metadata.yaml` file.
        path: PathBuf,
        /// The `version` field.
        version: i64,
    },
    /// The file does not start with the MCAP magic bytes.
    #[error("{}: not an MCAP file", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// A folder with neither `metadata.yaml` nor `.mcap` files.
    #[error("{}: no metadata.yaml and no .mcap files in the folder", path.display())]
    NoMcapFiles {
        /// The folder.
        path: PathBuf,
    },

    // Writing.
    /// The output already exists: a file, or a folder that is not empty.
    #[error("{}: already exists{}", path.display(), if *is_folder { " and is not empty" } else { "" })]
    AlreadyExists {
        /// The output path.
        path: PathBuf,
        /// Whether it is a folder.
        is_folder: bool,
    },
    /// The output path has no usable file or folder name.
    #[error("{}: not a usable bag path", path.display())]
    BadPath {
        /// The output path.
        path: PathBuf,
    },
    /// The operating system refused a write.
    #[error("{}: {source}", path.display())]
    WriteIo {
        /// The file being written.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("{}: {source}", path.display())]
    WriteMcap {
        /// The file being written.
        path: PathBuf,
        /// The `mcap` crate's error.
        #[source]
        source: mcap::McapError,
    },
    /// The same topic name was added twice with a different type.
    #[error("topic {name} already added with type {existing}, not {requested}")]
    TopicConflict {
        /// The topic name.
        name: String,
        /// The type it was added with first.
        existing: String,
        /// The type asked for now.
        requested: String,
    },
    /// A [`TopicId`](super::TopicId) that this writer did not hand out.
    #[error("unknown topic id {0}")]
    UnknownTopic(usize),
}

/// Damage found in one file of a bag. The messages before it have been
/// delivered; nothing from that file after it is.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: {kind} (in the record at byte {offset} of {file_len})", path.display())]
pub struct Damage {
    /// The damaged file.
    pub path: PathBuf,
    /// Where the record holding the damage starts, in bytes from the start of
    /// the file.
    pub offset: u64,
    /// The file's length in bytes.
    pub file_len: u64,
    /// What is wrong.
    pub kind: DamageKind,
}

/// What is wrong in a damaged file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DamageKind {
    /// The file ends inside a record (a recording cut short, a partial copy).
    #[error("truncated")]
    Truncated,
    /// A chunk's records do not match the CRC the writer stored.
    #[error("bad chunk CRC (stored {stored:08x}, computed {computed:08x})")]
    BadChunkCrc {
        /// The CRC in the chunk header.
        stored: u32,
        /// The CRC of the chunk's records as read.
        computed: u32,
    },
    /// The data section does not match the CRC in its end record.
    #[error("bad data section CRC (stored {stored:08x}, computed {computed:08x})")]
    BadDataSectionCrc {
        /// The CRC in the data end record.
        stored: u32,
        /// The CRC of the data section as read.
        computed: u32,
    },
    /// The summary section does not match the CRC in the footer.
    #[error("bad summary section CRC (stored {stored:08x}, computed {computed:08x})")]
    BadSummaryCrc {
        /// The CRC in the footer.
        stored: u32,
        /// The CRC of the summary section as read.
        computed: u32,
    },
    /// The file does not end with the MCAP magic bytes.
    #[error("bad end magic")]
    BadEndMagic,
    /// Bytes after the end magic: something was appended to a complete file.
    #[error("bytes after the end of the file's last record")]
    TrailingBytes,
    /// A chunk holds messages older than the start time in its header, so the
    /// file cannot be replayed in log-time order past it.
    #[error("chunk holds messages older than its header's start time")]
    ChunkTimeRange,
    /// A chunk compressed with something other than zstd or lz4.
    #[error("unsupported chunk compression `{0}`")]
    UnsupportedCompression(String),
    /// A record that cannot be parsed: garbage, a length that points past the
    /// end of the file, a message on an unknown channel, ...
    #[error("malformed record: {0}")]
    Malformed(String),
    /// The operating system failed a read part-way.
    #[error("read error: {0}")]
    Io(String),
}

impl DamageKind {
    /// Classifies an error of the `mcap` crate.
    pub(crate) fn from_mcap(error: &mcap::McapError) -> Self {
        use mcap::McapError as E;
        match error {
            E::UnexpectedEof => Self::Truncated,
            E::BadChunkCrc { saved, calculated } => Self::BadChunkCrc {
                stored: *saved,
                computed: *calculated,
            },
            E::BadDataCrc { saved, calculated } => Self::BadDataSectionCrc {
                stored: *saved,
                computed: *calculated,
            },
            E::BadSummaryCrc { saved, calculated } => Self::BadSummaryCrc {
                stored: *saved,
                computed: *calculated,
            },
            E::BadMagic => Self::BadEndMagic,
            E::BytesAfterEndMagic => Self::TrailingBytes,
            E::UnsupportedCompression(name) => Self::UnsupportedCompression(name.clone()),
            E::Io(io) => Self::Io(io.to_string()),
            other => Self::Malformed(other.to_string()),
        }
    }
}
