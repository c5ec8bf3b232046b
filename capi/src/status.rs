//! Status codes, the thread-local last error, and the guard every exported function runs
//! its body in: errors become a status and a message, a Rust panic becomes
//! `PLUME_STATUS_INTERNAL` and never unwinds into the host.

use std::cell::RefCell;
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// What a call did. Every function of the API returns one; on anything but
/// `PLUME_STATUS_OK`, `plume_last_error()` on the same thread says what went wrong.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlumeStatus {
    /// Success.
    Ok = 0,
    /// A required pointer argument was NULL.
    NullArgument = 1,
    /// A handle that plume did not create, of the wrong kind, or already released.
    InvalidHandle = 2,
    /// An argument out of its domain: a NaN or infinite ray, an unknown enum value, a
    /// negative coefficient, a missing channel.
    InvalidArgument = 3,
    /// A caller-provided buffer or struct is smaller than the call needs.
    WrongSize = 4,
    /// A file could not be read: missing, unreadable, truncated, foreign or damaged.
    Io = 5,
    /// This build lacks the feature (e.g. `.vdb` support).
    Unsupported = 6,
    /// A bug in plume (a caught panic): please report the message.
    Internal = 7,
}

/// An error on its way to the host.
#[derive(Debug)]
pub(crate) struct Error {
    pub status: PlumeStatus,
    pub message: String,
}

impl Error {
    pub fn new(status: PlumeStatus, message: impl Into<String>) -> Error {
        Error {
            status,
            message: message.into(),
        }
    }
    pub fn invalid(message: impl Into<String>) -> Error {
        Error::new(PlumeStatus::InvalidArgument, message)
    }
    pub fn null(argument: &str) -> Error {
        Error::new(PlumeStatus::NullArgument, format!("{argument} is NULL"))
    }
}

pub(crate) type Result<T> = std::result::Result<T, Error>;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(function: &str, message: &str) {
    let text = format!("{function}: {message}").replace('\0', " ");
    let c = CString::new(text).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// Runs `body` as the exported function `function`: `Ok` → `PLUME_STATUS_OK`; an error or a
/// panic → its status, with the message stored for `plume_last_error`.
pub(crate) fn guard(function: &str, body: impl FnOnce() -> Result<()>) -> PlumeStatus {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => PlumeStatus::Ok,
        Ok(Err(e)) => {
            set_last_error(function, &e.message);
            e.status
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            set_last_error(function, &format!("internal error (please report): {what}"));
            PlumeStatus::Internal
        }
    }
}

/// The message of the last failed call on this thread ("" if none failed yet). The string
/// belongs to plume and stays valid until the next failing call on the same thread; copy it
/// to keep it. Never NULL.
#[no_mangle]
pub extern "C" fn plume_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// `*p` for a caller's pointer argument, or the NULL-argument error naming it.
///
/// # Safety
/// `p` is NULL or points to a live `T` for `'a`.
pub(crate) unsafe fn arg<'a, T>(p: *const T, name: &str) -> Result<&'a T> {
    p.as_ref().ok_or_else(|| Error::null(name))
}

/// `&mut *p` for a caller's out argument, or the NULL-argument error naming it.
///
/// # Safety
/// `p` is NULL or points to writable storage for a `T` for `'a`.
pub(crate) unsafe fn out<'a, T>(p: *mut T, name: &str) -> Result<&'a mut T> {
    p.as_mut().ok_or_else(|| Error::null(name))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message() -> String {
        // SAFETY: plume_last_error returns a valid NUL-terminated string.
        unsafe { std::ffi::CStr::from_ptr(plume_last_error()) }
            .to_string_lossy()
            .into_owned()
    }

    #[test]
    fn a_panic_becomes_an_internal_status_and_a_message_not_an_unwind() {
        let s = guard("plume_test", || -> Result<()> { panic!("boom {}", 7) });
        assert_eq!(s, PlumeStatus::Internal);
        assert!(message().contains("plume_test: internal error") && message().contains("boom 7"));
        let s = guard("plume_test", || Err(Error::invalid("bad x")));
        assert_eq!(s, PlumeStatus::InvalidArgument);
        assert_eq!(message(), "plume_test: bad x");
        assert_eq!(guard("plume_test", || Ok(())), PlumeStatus::Ok);
        // A success leaves the last error as it was.
        assert_eq!(message(), "plume_test: bad x");
    }
}
