//! What a file handed where a shot belongs is, by its first bytes.

use std::path::Path;

/// [`volume_file_kind`] of an OpenVDB file.
pub const VDB_KIND: &str = "an OpenVDB file";
/// [`volume_file_kind`] of a `.plume` asset.
pub const ASSET_KIND: &str = "a .plume asset";

/// What a volume file handed where a shot belongs is, by its first bytes: an OpenVDB file
/// (the magic number 0x56444220, "VDB " little-endian) or a `.plume` asset.
pub fn volume_file_kind(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(&0x5644_4220_i32.to_le_bytes()) {
        Some(VDB_KIND)
    } else if bytes.starts_with(&volume_core::asset::MAGIC) {
        Some(ASSET_KIND)
    } else {
        None
    }
}

/// [`volume_file_kind`] of the file at `path` (`None` when it cannot be read, too).
pub fn volume_file_kind_of(path: &Path) -> Option<&'static str> {
    volume_file_kind(&first_bytes(path)?)
}

/// The first (up to 8) bytes of the file at `path`, by which its kind is told, without
/// reading the rest (`None` when it cannot be read).
pub fn first_bytes(path: &Path) -> Option<Vec<u8>> {
    use std::io::Read;
    let mut head = [0u8; 8];
    let n = std::fs::File::open(path)
        .and_then(|mut f| f.read(&mut head))
        .ok()?;
    Some(head[..n].to_vec())
}
