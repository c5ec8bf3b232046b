//! The asset file `.plume`: a volume, its majorant structures and metadata in one binary file.
//!
//! Layout (little-endian; version 1):
//! ```text
//! 0   header, 64 bytes: magic "PLUMEVOL", version u32, section count u32,
//!     table offset u64, file length u64, table CRC-32 u32, header CRC-32 u32 (of bytes 0..40)
//! 64  section table: per section 32 bytes: tag [u8; 4], index u32, offset u64,
//!     length u64, CRC-32 u32, reserved u32
//! …   sections, each starting on a 64-byte boundary (so the file can be memory-mapped and
//!     its arrays read in place; arrays inside start on 16-byte boundaries)
//! ```
//! Sections: `META` (lookup, voxel convention, key/value metadata: sources, settings, build
//! times), `CHAN` (one per channel: kind, precision, transform, slot index, bricks, values),
//! `GLOB`, `SVOX`, `KDTR` (the structures), `TDEN` (one per time-resolved channel).
//!
//! Loading checks, in order, before it builds anything: the magic, the version, the file
//! length, the header and table checksums, that every section lies inside the file, each
//! section's checksum, and then every count and index inside each section (slot → brick,
//! brick → values, kd-tree children and leaves, tree depth). Each failure is its own
//! [`AssetErrorKind`] naming the file and section.

mod sections;
mod wire;

use std::path::{Path, PathBuf};

use crate::volume::Volume;
use crate::walk::Structure;

/// The file's first eight bytes.
pub const MAGIC: [u8; 8] = *b"PLUMEVOL";
/// The format version this build writes. Version 2 added the time-resolved density
/// section (`TDEN`); version 3 allows one `TDEN` per time-resolved channel (density, flame,
/// temperature). This build reads versions 1 to 3.
pub const VERSION: u32 = 3;
/// The oldest version this build reads.
pub const OLDEST_VERSION: u32 = 1;
const HEADER_BYTES: usize = 64;
const ENTRY_BYTES: usize = 32;
const ALIGN: usize = 64;

/// A volume with its structures and metadata, as stored in a `.plume` file.
#[derive(Debug, Clone, PartialEq)]
pub struct Asset {
    pub volume: Volume,
    pub structures: Vec<Structure>,
    /// Time-resolved channels over the asset's shutter (`plume convert --shutter`): the
    /// structures then bound them at every time of the shutter.
    pub temporal: Option<crate::temporal::TemporalSet>,
    /// Free-form key/value metadata (sources, build settings, build seconds, ...).
    pub metadata: Vec<(String, String)>,
}

/// What is wrong with an asset file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AssetErrorKind {
    #[error("cannot read: {0}")]
    Io(String),
    #[error("cannot write: {0}")]
    Write(String),
    #[error("not a plume asset (wrong magic number)")]
    BadMagic,
    #[error(
        "asset format version {found}; this build reads versions {OLDEST_VERSION} to {VERSION}"
    )]
    Version { found: u32 },
    #[error("truncated: {actual} bytes, the header says {expected}")]
    Truncated { expected: u64, actual: u64 },
    #[error("header checksum mismatch")]
    HeaderChecksum,
    #[error("section table checksum mismatch")]
    TableChecksum,
    #[error("section {tag}[{index}] at {offset}+{length} lies outside the file ({file} bytes) or is misaligned")]
    OutOfRange {
        tag: String,
        index: u32,
        offset: u64,
        length: u64,
        file: u64,
    },
    #[error("section {tag}[{index}]: checksum mismatch (the data is damaged)")]
    Checksum { tag: String, index: u32 },
    #[error("unknown section tag {0:?}")]
    UnknownSection(String),
    #[error("{0}")]
    Malformed(String),
}

/// An asset error with the file it concerns.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {kind}", path.display())]
pub struct AssetError {
    pub path: PathBuf,
    pub kind: AssetErrorKind,
}

/// A decoded section table entry.
struct Entry {
    tag: [u8; 4],
    index: u32,
    offset: u64,
    length: u64,
    crc: u32,
}

fn tag_str(t: &[u8; 4]) -> String {
    String::from_utf8_lossy(t).into_owned()
}

impl Asset {
    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let sections = sections::encode(self);
        let table_len = sections.len() * ENTRY_BYTES;
        let mut offset = (HEADER_BYTES + table_len).div_ceil(ALIGN) * ALIGN;
        let mut table = Vec::with_capacity(table_len);
        let mut body = Vec::new();
        for (tag, index, payload) in &sections {
            table.extend_from_slice(tag);
            table.extend_from_slice(&index.to_le_bytes());
            table.extend_from_slice(&(offset as u64).to_le_bytes());
            table.extend_from_slice(&(payload.len() as u64).to_le_bytes());
            table.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
            table.extend_from_slice(&0u32.to_le_bytes());
            body.push((offset, payload));
            offset = (offset + payload.len()).div_ceil(ALIGN) * ALIGN;
        }
        let file_len = body
            .last()
            .map_or(HEADER_BYTES + table_len, |(o, p)| o + p.len());
        let mut out = vec![0u8; file_len];
        out[0..8].copy_from_slice(&MAGIC);
        out[8..12].copy_from_slice(&VERSION.to_le_bytes());
        out[12..16].copy_from_slice(&(sections.len() as u32).to_le_bytes());
        out[16..24].copy_from_slice(&(HEADER_BYTES as u64).to_le_bytes());
        out[24..32].copy_from_slice(&(file_len as u64).to_le_bytes());
        out[32..36].copy_from_slice(&crc32fast::hash(&table).to_le_bytes());
        let header_crc = crc32fast::hash(&out[0..36]);
        out[36..40].copy_from_slice(&header_crc.to_le_bytes());
        out[HEADER_BYTES..HEADER_BYTES + table_len].copy_from_slice(&table);
        for (o, p) in body {
            out[o..o + p.len()].copy_from_slice(p);
        }
        out
    }

    /// Decodes and validates an asset from its bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Asset, AssetErrorKind> {
        if bytes.len() < 8 || bytes[0..8] != MAGIC {
            return Err(AssetErrorKind::BadMagic);
        }
        if bytes.len() < HEADER_BYTES {
            return Err(AssetErrorKind::Truncated {
                expected: HEADER_BYTES as u64,
                actual: bytes.len() as u64,
            });
        }
        let u32_at =
            |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
        let u64_at = |o: usize| {
            let mut a = [0u8; 8];
            a.copy_from_slice(&bytes[o..o + 8]);
            u64::from_le_bytes(a)
        };
        let version = u32_at(8);
        if !(OLDEST_VERSION..=VERSION).contains(&version) {
            return Err(AssetErrorKind::Version { found: version });
        }
        let file_len = u64_at(24);
        if (bytes.len() as u64) < file_len {
            return Err(AssetErrorKind::Truncated {
                expected: file_len,
                actual: bytes.len() as u64,
            });
        }
        if crc32fast::hash(&bytes[0..36]) != u32_at(36) {
            return Err(AssetErrorKind::HeaderChecksum);
        }
        let count = u32_at(12) as usize;
        let table_off = u64_at(16) as usize;
        let table_end = count
            .checked_mul(ENTRY_BYTES)
            .and_then(|n| n.checked_add(table_off));
        let Some(table_end) =
            table_end.filter(|&e| e as u64 <= file_len && table_off >= HEADER_BYTES)
        else {
            return Err(AssetErrorKind::Malformed(format!(
                "section table of {count} entries does not fit"
            )));
        };
        let table = &bytes[table_off..table_end];
        if crc32fast::hash(table) != u32_at(32) {
            return Err(AssetErrorKind::TableChecksum);
        }
        let mut entries = Vec::with_capacity(count);
        for e in table.chunks_exact(ENTRY_BYTES) {
            let mut tag = [0u8; 4];
            tag.copy_from_slice(&e[0..4]);
            let g4 = |o: usize| u32::from_le_bytes([e[o], e[o + 1], e[o + 2], e[o + 3]]);
            let g8 = |o: usize| {
                let mut a = [0u8; 8];
                a.copy_from_slice(&e[o..o + 8]);
                u64::from_le_bytes(a)
            };
            let entry = Entry {
                tag,
                index: g4(4),
                offset: g8(8),
                length: g8(16),
                crc: g4(24),
            };
            let end = entry.offset.checked_add(entry.length);
            if end.is_none_or(|end| end > file_len)
                || entry.offset % ALIGN as u64 != 0
                || entry.offset < table_end as u64
            {
                return Err(AssetErrorKind::OutOfRange {
                    tag: tag_str(&tag),
                    index: entry.index,
                    offset: entry.offset,
                    length: entry.length,
                    file: file_len,
                });
            }
            entries.push(entry);
        }
        let mut payloads = Vec::with_capacity(entries.len());
        for e in &entries {
            let p = &bytes[e.offset as usize..(e.offset + e.length) as usize];
            if crc32fast::hash(p) != e.crc {
                return Err(AssetErrorKind::Checksum {
                    tag: tag_str(&e.tag),
                    index: e.index,
                });
            }
            payloads.push((e.tag, e.index, p));
        }
        sections::decode(&payloads)
    }

    /// Writes the asset to `path` whole or not at all ([`crate::replace::write_replacing`]):
    /// a failed write leaves the asset that was there before.
    pub fn write(&self, path: &Path) -> Result<(), AssetError> {
        crate::replace::write_bytes_replacing(path, &self.to_bytes()).map_err(|e| AssetError {
            path: path.to_path_buf(),
            kind: AssetErrorKind::Write(e),
        })
    }

    /// Reads and validates the asset at `path`.
    pub fn read(path: &Path) -> Result<Asset, AssetError> {
        let bytes = std::fs::read(path).map_err(|e| AssetError {
            path: path.to_path_buf(),
            kind: AssetErrorKind::Io(e.to_string()),
        })?;
        Asset::from_bytes(&bytes).map_err(|kind| AssetError {
            path: path.to_path_buf(),
            kind,
        })
    }

    /// The metadata value of `key`.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}
