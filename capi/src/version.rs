//! The library's version, at compile time (the header's macros) and at run time.

use std::ffi::c_char;

/// Major version (incompatible ABI changes).
pub const PLUME_VERSION_MAJOR: u32 = 0;
/// Minor version (additions).
pub const PLUME_VERSION_MINOR: u32 = 1;
/// Patch version.
pub const PLUME_VERSION_PATCH: u32 = 0;
/// `major·10000 + minor·100 + patch`, as `plume_version()` returns it.
pub const PLUME_VERSION: u32 =
    PLUME_VERSION_MAJOR * 10000 + PLUME_VERSION_MINOR * 100 + PLUME_VERSION_PATCH;

/// A decimal number at compile time.
const fn parse(s: &str) -> u32 {
    let b = s.as_bytes();
    let mut i = 0;
    let mut n = 0;
    while i < b.len() {
        n = n * 10 + (b[i] - b'0') as u32;
        i += 1;
    }
    n
}

// The header's macros are literals (cbindgen copies them): keep them in step with the
// workspace version.
const _: () = assert!(
    PLUME_VERSION_MAJOR == parse(env!("CARGO_PKG_VERSION_MAJOR"))
        && PLUME_VERSION_MINOR == parse(env!("CARGO_PKG_VERSION_MINOR"))
        && PLUME_VERSION_PATCH == parse(env!("CARGO_PKG_VERSION_PATCH")),
    "update PLUME_VERSION_* to Cargo.toml's version"
);

/// The version of the library linked at run time (compare with `PLUME_VERSION` from the
/// header the host was compiled against).
#[no_mangle]
pub extern "C" fn plume_version() -> u32 {
    PLUME_VERSION
}

/// The version as text, e.g. "0.1.0"; static, never NULL.
#[no_mangle]
pub extern "C" fn plume_version_string() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}
