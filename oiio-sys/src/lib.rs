//! # oiio-sys
//!
//! OpenImageIO 2.4 (Debian's `libopenimageio-dev`) through a small C++17 shim
//! (`shim/plume_oiio.cpp`, built by `cc`; bindings generated from `shim/plume_oiio.h` by
//! `bindgen`), with one safe call: [`read`] opens an image in any format OpenImageIO has a
//! reader for (Radiance HDR, TIFF, PNG, JPEG, OpenEXR, …) and returns its first subimage
//! as float pixels, with its channel names and the colour space OpenImageIO gives it;
//! [`write_deep`] writes a deep OpenEXR (the exr crate writes no deep data), and
//! [`read_deep`] reads one back, [`read_deep_flattened`] with OpenImageIO's own flattening of it.
//!
//! plume reads and writes its own EXRs with the `exr` crate; OpenImageIO reads the other
//! formats a pipeline hands it (environment maps from HDRI libraries come as `.hdr`), and
//! its OpenEXR reader, on the OpenEXR C++ library, is the tests' independent reader of the
//! EXRs plume writes.
//!
//! Every failure is an [`ImageError`] naming the file and the cause; no C++ exception
//! crosses the shim.
//!
//! The shim is a shared library of its own, `libplume_oiio.so`, loaded on the first
//! [`read`]: OpenImageIO brings about 250 shared libraries with it, which linked into
//! `plume` cost every command 0.45 s of start-up (build.rs). It is looked for beside the
//! running executable, in `../lib/plume/` from it (an installed tree), then where the
//! build wrote it, unless `PLUME_OIIO_SHIM` names the one file to load; a machine without it (or without
//! OpenImageIO) gets [`ErrorKind::Unavailable`] for such files and nothing else changes.

mod deep;
mod ffi;

pub use deep::{read_deep, read_deep_flattened, write_deep, DeepImage};

use std::ffi::{c_char, CStr, CString};
use std::fmt;
use std::path::{Path, PathBuf};

/// What went wrong, one variant per shim status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The path does not exist, is a directory, or cannot be read.
    NotFound,
    /// The file has zero bytes.
    Empty,
    /// No OpenImageIO reader recognises the file.
    NotImage,
    /// A reader recognised the file and failed on it: truncated or damaged.
    Corrupt,
    /// A deep or volume image, or one without pixels.
    Unsupported,
    /// A bad argument (a path with a NUL byte, ...).
    InvalidArgument,
    /// Anything else (out of memory, an unexpected C++ exception).
    Internal,
    /// The shim or OpenImageIO could not be loaded.
    Unavailable,
}

impl ErrorKind {
    fn from_status(status: ffi::PoStatus) -> ErrorKind {
        match status {
            ffi::PoStatus::PO_ERR_NOT_FOUND => ErrorKind::NotFound,
            ffi::PoStatus::PO_ERR_EMPTY => ErrorKind::Empty,
            ffi::PoStatus::PO_ERR_NOT_IMAGE => ErrorKind::NotImage,
            ffi::PoStatus::PO_ERR_CORRUPT => ErrorKind::Corrupt,
            ffi::PoStatus::PO_ERR_UNSUPPORTED => ErrorKind::Unsupported,
            ffi::PoStatus::PO_ERR_INVALID_ARGUMENT => ErrorKind::InvalidArgument,
            _ => ErrorKind::Internal,
        }
    }

    fn label(self) -> &'static str {
        match self {
            ErrorKind::NotFound => "cannot read",
            ErrorKind::Empty => "empty file",
            ErrorKind::NotImage => "not an image",
            ErrorKind::Corrupt => "corrupt or truncated",
            ErrorKind::Unsupported => "unsupported image",
            ErrorKind::InvalidArgument => "invalid argument",
            ErrorKind::Internal => "internal error",
            ErrorKind::Unavailable => "OpenImageIO is not available",
        }
    }
}

/// A failed read: the file, what kind of failure, and OpenImageIO's or the shim's words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImageError {
    pub kind: ErrorKind,
    pub path: PathBuf,
    pub message: String,
}

impl ImageError {
    /// What kind of failure, in words ("corrupt or truncated", "not an image", …).
    pub fn kind_label(&self) -> &'static str {
        self.kind.label()
    }
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {}: {}",
            self.path.display(),
            self.kind.label(),
            self.message
        )
    }
}

impl std::error::Error for ImageError {}

/// An image's first subimage at full resolution, every channel as f32.
#[derive(Debug, Clone)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    /// Channel names as the file gives them ("R", "G", "B", "A", "Y", …).
    pub channels: Vec<String>,
    /// `width × height × channels` values, interleaved, rows from the top.
    pub pixels: Vec<f32>,
    /// OpenImageIO's reader ("hdr", "png", "openexr", "tiff", …).
    pub format: String,
    /// The colour space OpenImageIO assigns (`oiio:ColorSpace`: "sRGB", "linear", …; "" if
    /// it gives none).
    pub colorspace: String,
    /// The file stores floating-point values (half, float or double).
    pub is_float: bool,
    /// Bits per channel as stored.
    pub bits: u32,
}

impl Image {
    /// The index of the channel named `name`, if there is one.
    pub fn channel(&self, name: &str) -> Option<usize> {
        self.channels.iter().position(|c| c == name)
    }
}

/// The shim's file name, beside the executable or in the build's `OUT_DIR`.
const SHIM: &str = "libplume_oiio.so";

/// The shim, loaded once, or why it could not be.
fn shim() -> Result<&'static ffi::Shim, String> {
    static LOADED: std::sync::OnceLock<Result<ffi::Shim, String>> = std::sync::OnceLock::new();
    LOADED
        .get_or_init(|| {
            // Beside the executable, in an installed tree's lib/plume
            // (scripts/install-plume.sh), then where the build wrote it.
            let dir = std::env::current_exe()
                .ok()
                .and_then(|e| e.parent().map(Path::to_path_buf));
            let installed = dir
                .iter()
                .flat_map(|d| [d.join(SHIM), d.join("../lib/plume").join(SHIM)]);
            let built = Path::new(env!("OUT_DIR")).join(SHIM);
            // PLUME_OIIO_SHIM names the one file to load, for trees laid out otherwise.
            let candidates: Vec<PathBuf> = match std::env::var_os("PLUME_OIIO_SHIM") {
                Some(path) => vec![PathBuf::from(path)],
                None => installed.chain([built]).collect(),
            };
            let mut why = Vec::new();
            for candidate in candidates {
                if !candidate.is_file() {
                    why.push(format!("no {}", candidate.display()));
                    continue;
                }
                // SAFETY: the library is plume's own shim, whose initialisers only set up
                // OpenImageIO; every symbol is checked against the header's signatures.
                match unsafe { ffi::Shim::new(&candidate) } {
                    Ok(shim) => return Ok(shim),
                    Err(e) => why.push(format!("{}: {e}", candidate.display())),
                }
            }
            Err(format!(
                "{SHIM} (plume's shim over OpenImageIO, which scripts/install-plume.sh \
                 installs with plume; OpenImageIO itself is Debian's libopenimageio2.4) \
                 could not be loaded: {}",
                why.join("; ")
            ))
        })
        .as_ref()
        .map_err(Clone::clone)
}

/// `path` as a C string, or the error that it holds a NUL byte.
fn c_path(path: &Path) -> Result<CString, ImageError> {
    use std::os::unix::ffi::OsStrExt;
    CString::new(path.as_os_str().as_bytes())
        .map_err(|_| ImageError::of(path, ErrorKind::InvalidArgument, "path contains a NUL byte"))
}

impl ImageError {
    fn of(path: &Path, kind: ErrorKind, message: impl Into<String>) -> ImageError {
        ImageError {
            kind,
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// `Ok` for the shim's `PO_OK`, else its failure `status` on `path` with the calling
    /// thread's message.
    fn check(shim: &ffi::Shim, path: &Path, status: ffi::PoStatus) -> Result<(), ImageError> {
        if status == ffi::PoStatus::PO_OK {
            return Ok(());
        }
        // SAFETY: po_last_error returns the calling thread's message, NUL-terminated.
        let message = unsafe { cstr(shim.po_last_error()) };
        Err(ImageError::of(
            path,
            ErrorKind::from_status(status),
            message,
        ))
    }
}

/// The shim, or the error on `path` that it cannot be loaded.
fn shim_for(path: &Path) -> Result<&'static ffi::Shim, ImageError> {
    shim().map_err(|why| ImageError::of(path, ErrorKind::Unavailable, why))
}

/// Reads `path` with whichever OpenImageIO reader recognises it.
pub fn read(path: &Path) -> Result<Image, ImageError> {
    let error = |kind, message: String| ImageError::of(path, kind, message);
    let c_path = c_path(path)?;
    let shim = shim_for(path)?;
    let check = |status| ImageError::check(shim, path, status);
    let mut handle: *mut ffi::PoImage = std::ptr::null_mut();
    let mut info = ffi::PoImageInfo::default();
    // SAFETY: c_path is NUL-terminated; handle and info are valid for writes.
    let status = unsafe { shim.po_image_open(c_path.as_ptr(), &mut handle, &mut info) };
    check(status)?;
    let open = Handle(shim, handle);
    let (width, height, count) = (
        info.width as usize,
        info.height as usize,
        info.channels as usize,
    );
    // SAFETY: the handle is open; the strings live as long as it does and are copied here.
    let (format, colorspace, channels) = unsafe {
        (
            cstr(shim.po_image_format(open.1)),
            cstr(shim.po_image_colorspace(open.1)),
            (0..info.channels)
                .map(|c| cstr(shim.po_image_channel_name(open.1, c)))
                .collect::<Vec<_>>(),
        )
    };
    let values = width
        .checked_mul(height)
        .and_then(|n| n.checked_mul(count))
        .ok_or_else(|| {
            error(
                ErrorKind::Unsupported,
                format!("{width}×{height}×{count} values overflow"),
            )
        })?;
    let mut pixels = Vec::new();
    pixels.try_reserve_exact(values).map_err(|_| {
        error(
            ErrorKind::Internal,
            format!("out of memory for {values} floats"),
        )
    })?;
    pixels.resize(values, 0.0f32);
    // SAFETY: pixels holds exactly `values` floats, the count the shim checks against.
    let status = unsafe { shim.po_image_read(open.1, pixels.as_mut_ptr(), values) };
    check(status)?;
    Ok(Image {
        width,
        height,
        channels,
        pixels,
        format,
        colorspace,
        is_float: info.is_float != 0,
        bits: info.bits.max(0) as u32,
    })
}

/// Closes the shim's handle however [`read`] returns.
struct Handle(&'static ffi::Shim, *mut ffi::PoImage);

impl Drop for Handle {
    fn drop(&mut self) {
        // SAFETY: the pointer came from po_image_open and is closed exactly once.
        unsafe { self.0.po_image_close(self.1) }
    }
}

/// Copies a shim string; NULL gives "".
///
/// # Safety
/// `p` must be NULL or point to a NUL-terminated string valid for the call.
unsafe fn cstr(p: *const c_char) -> String {
    if p.is_null() {
        return String::new();
    }
    CStr::from_ptr(p).to_string_lossy().into_owned()
}
