//! Reference-counted opaque handles that detect misuse.
//!
//! A handle is a small heap block: a magic number naming its kind, a reference count and
//! the shared value. Every call checks the magic first, so a handle of the wrong kind, or
//! one already released, is an error rather than undefined behaviour. After the final
//! release the value is freed but the 16-byte block stays behind as a tombstone (its magic
//! cleared), so a later use is still caught; tombstones are kept on a list, so leak
//! checkers see them as reachable. Pointers plume never returned are undefined, as with
//! `free`.

use std::sync::atomic::{AtomicPtr, AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

use crate::status::{Error, PlumeStatus, Result};

/// The tag of a released handle.
const DEAD: u32 = 0xDEAD_0000;

/// Handle blocks whose value was released (address only).
static TOMBSTONES: Mutex<Vec<usize>> = Mutex::new(Vec::new());

/// A kind of handle: its magic number and the name errors use.
pub(crate) trait Kind: Sized + Send + Sync + 'static {
    const MAGIC: u32;
    const NAME: &'static str;
}

#[repr(C)]
pub(crate) struct Handle<T: Kind> {
    magic: AtomicU32,
    refs: AtomicU32,
    value: AtomicPtr<T>,
}

impl<T: Kind> Handle<T> {
    /// A new handle holding one reference to `value`.
    pub fn create(value: Arc<T>) -> *mut Handle<T> {
        Box::into_raw(Box::new(Handle {
            magic: AtomicU32::new(T::MAGIC),
            refs: AtomicU32::new(1),
            value: AtomicPtr::new(Arc::into_raw(value).cast_mut()),
        }))
    }

    /// Checks `p` and borrows its handle.
    ///
    /// # Safety
    /// `p` is NULL or a pointer plume returned (live or released).
    unsafe fn check<'a>(p: *const Handle<T>, argument: &str) -> Result<&'a Handle<T>> {
        if p.is_null() {
            return Err(Error::null(argument));
        }
        if (p as usize) % std::mem::align_of::<Handle<T>>() != 0 {
            return Err(Error::new(
                PlumeStatus::InvalidHandle,
                format!("{argument} is not a plume {} handle", T::NAME),
            ));
        }
        let h = &*p;
        match h.magic.load(Ordering::Acquire) {
            m if m == T::MAGIC => Ok(h),
            DEAD => Err(Error::new(
                PlumeStatus::InvalidHandle,
                format!("{argument}: this {} handle was already released", T::NAME),
            )),
            _ => Err(Error::new(
                PlumeStatus::InvalidHandle,
                format!("{argument} is not a plume {} handle", T::NAME),
            )),
        }
    }

    /// The value behind `p`, valid while the caller holds a reference.
    ///
    /// # Safety
    /// As [`Handle::check`]; the caller's reference keeps the value alive during the call.
    pub unsafe fn get<'a>(p: *const Handle<T>, argument: &str) -> Result<&'a T> {
        let h = Self::check(p, argument)?;
        let v = h.value.load(Ordering::Acquire);
        v.as_ref().ok_or_else(|| {
            Error::new(
                PlumeStatus::InvalidHandle,
                format!("{argument}: this {} handle was already released", T::NAME),
            )
        })
    }

    /// A new `Arc` to the value behind `p` (for a handle that holds on to another).
    ///
    /// # Safety
    /// As [`Handle::get`].
    pub unsafe fn share(p: *const Handle<T>, argument: &str) -> Result<Arc<T>> {
        let h = Self::check(p, argument)?;
        let v = h.value.load(Ordering::Acquire);
        if v.is_null() {
            return Err(Error::new(
                PlumeStatus::InvalidHandle,
                format!("{argument}: this {} handle was already released", T::NAME),
            ));
        }
        Arc::increment_strong_count(v);
        Ok(Arc::from_raw(v))
    }

    /// One more reference.
    ///
    /// # Safety
    /// As [`Handle::check`].
    pub unsafe fn retain(p: *const Handle<T>, argument: &str) -> Result<()> {
        let h = Self::check(p, argument)?;
        h.refs.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    /// One reference fewer; the last frees the value and leaves the tombstone.
    ///
    /// # Safety
    /// As [`Handle::check`]; no other thread uses the handle through the reference released.
    pub unsafe fn release(p: *const Handle<T>, argument: &str) -> Result<()> {
        let h = Self::check(p, argument)?;
        if h.refs.fetch_sub(1, Ordering::AcqRel) != 1 {
            return Ok(());
        }
        h.magic.store(DEAD, Ordering::Release);
        let v = h.value.swap(std::ptr::null_mut(), Ordering::AcqRel);
        if !v.is_null() {
            drop(Arc::from_raw(v));
        }
        if let Ok(mut t) = TOMBSTONES.lock() {
            t.push(p as usize);
        }
        Ok(())
    }
}
