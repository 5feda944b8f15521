//! rosbag2 recordings in MCAP: reading them in log-time order and writing
//! them.
//!
//! This layer knows MCAP records and rosbag2's folder layout, not message
//! layouts: payloads go in and out as the serialised bytes (CDR for rosbag2),
//! so copying a bag never re-encodes anything.
//!
//! # Reading
//!
//! [`BagReader::open`] takes a bag folder (with `metadata.yaml`, versions 4 to
//! 9, or just `.mcap` files, read in natural name order), its
//! `metadata.yaml`, or one bare `.mcap` file. It lists the topics (name,
//! type, encoding, schema text, QoS text, message count) and the time range
//! from the summary sections. [`BagReader::messages`] then yields every
//! message in log-time order across all files; equal times keep file order,
//! then the order of the files.
//!
//! **Ordering with bounded memory.** Each file is streamed front to back.
//! At open a scan of its record headers (seeking over chunk bodies, no
//! decompression) notes the earliest log time of every chunk and loose
//! message. While reading, a message is released once no later unit of the
//! file can hold an older one; files are merged by a k-way merge. A recording
//! written in time order therefore buffers about one chunk per file;
//! overlapping chunks buffer in proportion to the overlap; a file whose units
//! cannot be bounded (say, every chunk header claims start time 0) is
//! buffered whole and sorted. This needs no summary section, so it works the
//! same for a recording cut short. The scan costs a few reads per chunk; an
//! unchunked file (rosbag2's `fastwrite` preset) is read twice, once for its
//! record headers. (The `mcap` crate's streaming readers yield file order,
//! and bags written by `rosbags`, among others, are not in log-time order
//! inside a chunk.)
//!
//! **Damage.** A chunk is decoded whole and its CRC checked before any of its
//! messages is used. A truncated file, a bad CRC or garbage ends that file's
//! messages: everything before the damaged record has been yielded, nothing
//! after it is (a chunk cut short is dropped whole). The damage is recorded
//! once per file as a [`Damage`] (which file, the damaged record's offset,
//! and what) and read from [`Messages::damage`] after iterating; other files
//! go on. Damage in the summary section (after all messages) is reported the
//! same way with every message delivered. When the summary is intact (its CRC
//! holds), every chunk record is checked against its chunk index, so a
//! corrupted record header cannot make a chunk vanish unnoticed. Nothing on
//! this path panics, and a lying length field costs at most
//! [`MAX_CHUNK_BYTES`] of memory.
//!
//! **Encodings.** Messages of every encoding are yielded; a topic whose
//! encoding is not CDR shows as [`MessageEncoding::Other`] on the topic (and
//! in [`BagReader::topics_not_cdr`]) for the caller to count and skip.
//!
//! # Writing
//!
//! [`BagWriter`] writes what `ros2 bag record -s mcap` writes: profile
//! `ros2`, `ros2msg` schemas with the caller's text, `cdr` payloads, the
//! offered QoS text ([`OfferedQos`]) in each channel's metadata, chunked,
//! indexed, with CRCs. A path ending in `.mcap` is one bare file; any other
//! path is a bag folder with `<name>_0.mcap` and a version-5 `metadata.yaml`.
//!
//! Default compression is zstd level 1 in 1 MiB chunks. Measured here with
//! a release build: 300 PointCloud2-shaped messages of 1.05 MB (65,536 real
//! map points each, x y z intensity f32, seen from a moving pose), 315 MB in
//! all, read with [`BagReader`] from the page cache, best of 3; the 2 cores
//! were shared with other builds (load 2-3), so take the figures as +-20 %.
//!
//! | compression      | file size | write MB/s | read MB/s | read msg/s |
//! |------------------|-----------|------------|-----------|------------|
//! | none             | 100 %     | 2400-3100  | 2200-3200 | 2100-3000  |
//! | lz4              | 49 %      | 300-370    | 760-870   | 730-830    |
//! | zstd 1 (default) | 32.1 %    | 250-280    | 450-625   | 430-600    |
//! | zstd 3           | 31.9 %    | 115-127    | 435-440   | 415-420    |
//!
//! zstd 1 gives level 3's size at twice the write speed and replays a 10 Hz
//! 1 MB lidar at about 50x real time; lz4 reads faster but its files are
//! half again as large. 4 MiB chunks measured the same as 1 MiB; two zstd
//! threads wrote no faster on 2 busy cores. Copying the uncompressed bag
//! into a default one (read, then write) ran at 170 MB/s. For scale, the
//! `mcap` crate's own `MessageReader` (file order, CRCs unchecked) reads the
//! same files at 3800-5300 / 870-1050 / 450-590 / 430-480 MB/s.
//!
//! Chunk CRCs are what makes damage visible before use. rosbag2's own MCAP
//! writer leaves them out by default (`noChunkCRC`); in such a file a flipped
//! payload byte in an uncompressed chunk cannot be seen until the data
//! section CRC at the end, if the writer wrote one. [`BagWriter`] writes
//! both.

mod error;
mod metadata_yaml;
mod qos;
mod reader;
mod record_stream;
mod time_order;
mod writer;

pub use error::{BagError, Damage, DamageKind};
pub use metadata_yaml::{BagMetadata, MetadataTopic};
pub use qos::{OfferedQos, QosDurability, QosHistory, QosProfile, QosReliability};
pub use reader::{BagMessage, BagReader, MessageEncoding, Messages, TopicInfo, QOS_METADATA_KEY};
pub use record_stream::MAX_CHUNK_BYTES;
pub use writer::{BagWriter, Compression, FinishedBag, TopicId, WriteOptions};
