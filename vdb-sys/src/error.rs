//! Errors of the safe API: every one names the file, the grid when there is one, and
//! the cause OpenVDB or the shim gave.

use std::fmt;
use std::path::PathBuf;

use crate::ffi;

/// What went wrong, one variant per shim status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The path does not exist, is a directory, or cannot be read.
    NotFound,
    /// The file has zero bytes.
    Empty,
    /// The file is not an OpenVDB file (foreign format).
    NotVdb,
    /// OpenVDB failed while reading: truncated or damaged.
    Corrupt,
    /// No grid of the asked name.
    NoSuchGrid,
    /// The grid's value type differs from the one asked for.
    WrongType,
    /// The index-to-world transform is not affine (frustum or other non-linear map).
    NonAffine,
    /// A bad argument (a path with a NUL byte, an index out of range, ...).
    InvalidArgument,
    /// Writing a file failed.
    Write,
    /// Anything else (out of memory, an unexpected C++ exception).
    Internal,
}

impl ErrorKind {
    fn from_status(status: ffi::PvStatus) -> ErrorKind {
        match status {
            ffi::PvStatus::PV_ERR_NOT_FOUND => ErrorKind::NotFound,
            ffi::PvStatus::PV_ERR_EMPTY => ErrorKind::Empty,
            ffi::PvStatus::PV_ERR_NOT_VDB => ErrorKind::NotVdb,
            ffi::PvStatus::PV_ERR_CORRUPT => ErrorKind::Corrupt,
            ffi::PvStatus::PV_ERR_NO_SUCH_GRID => ErrorKind::NoSuchGrid,
            ffi::PvStatus::PV_ERR_WRONG_TYPE => ErrorKind::WrongType,
            ffi::PvStatus::PV_ERR_NON_AFFINE => ErrorKind::NonAffine,
            ffi::PvStatus::PV_ERR_INVALID_ARGUMENT => ErrorKind::InvalidArgument,
            ffi::PvStatus::PV_ERR_WRITE => ErrorKind::Write,
            _ => ErrorKind::Internal,
        }
    }

    fn label(self) -> &'static str {
        match self {
            ErrorKind::NotFound => "cannot read",
            ErrorKind::Empty => "empty file",
            ErrorKind::NotVdb => "not an OpenVDB file",
            ErrorKind::Corrupt => "corrupt or truncated",
            ErrorKind::NoSuchGrid => "no such grid",
            ErrorKind::WrongType => "wrong grid type",
            ErrorKind::NonAffine => "non-affine transform",
            ErrorKind::InvalidArgument => "invalid argument",
            ErrorKind::Write => "write failed",
            ErrorKind::Internal => "internal error",
        }
    }
}

/// An error from OpenVDB or the shim, with the file and grid it concerns.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VdbError {
    /// What kind of failure.
    pub kind: ErrorKind,
    /// The file read or written.
    pub path: PathBuf,
    /// The grid, when the failure concerns one.
    pub grid: Option<String>,
    /// The cause as the shim or OpenVDB reported it.
    pub message: String,
}

impl fmt::Display for VdbError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(grid) = &self.grid {
            write!(f, ": grid '{grid}'")?;
        }
        write!(f, ": {}: {}", self.kind.label(), self.message)
    }
}

impl std::error::Error for VdbError {}

/// Where an error happened: a file, and perhaps a grid in it.
#[derive(Debug, Clone)]
pub(crate) struct Context<'a> {
    pub path: &'a std::path::Path,
    pub grid: Option<&'a str>,
}

impl Context<'_> {
    /// A Rust-side error in this context.
    pub fn error(&self, kind: ErrorKind, message: impl Into<String>) -> VdbError {
        VdbError {
            kind,
            path: self.path.to_path_buf(),
            grid: self.grid.map(str::to_owned),
            message: message.into(),
        }
    }

    /// Turns a shim status into `Ok` or an error carrying this thread's shim message.
    pub fn check(&self, status: ffi::PvStatus) -> Result<(), VdbError> {
        if status == ffi::PvStatus::PV_OK {
            return Ok(());
        }
        Err(self.error(ErrorKind::from_status(status), last_error()))
    }
}

/// This thread's last shim message.
pub(crate) fn last_error() -> String {
    // SAFETY: pv_last_error returns a NUL-terminated thread-local string that stays
    // valid until this thread's next shim call; it is copied at once.
    unsafe { crate::cstr(ffi::pv_last_error()) }
}
