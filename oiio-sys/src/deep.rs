//! Deep OpenEXR images through the shim: written by OpenImageIO's OpenEXR writer (the exr
//! crate has no deep data), read back with OpenImageIO's flattening of them
//! (`ImageBufAlgo::flatten`, an implementation of the compositing that OpenEXR's
//! "Interpreting OpenEXR Deep Pixels" defines, independent of the writer's).

use std::ffi::{c_char, CString};
use std::path::Path;

use crate::{c_path, cstr, ffi, shim_for, ErrorKind, ImageError};

/// A deep image: a data window of `width × height` pixels at `origin` in a display window
/// of `full` pixels; pixel `p` (rows from the top) has `counts[p]` samples, whose channels
/// lie interleaved in `values`, pixel after pixel, each pixel's samples in their order.
/// `half[c]`: channel `c` is stored as 16-bit half in the file (the values are f32 here,
/// rounded to half when written).
#[derive(Debug, Clone, PartialEq)]
pub struct DeepImage {
    pub width: u32,
    pub height: u32,
    pub origin: [u32; 2],
    pub full: [u32; 2],
    pub channels: Vec<String>,
    pub half: Vec<bool>,
    pub counts: Vec<u32>,
    pub values: Vec<f32>,
}

impl DeepImage {
    /// The index of the channel named `name`, if there is one.
    pub fn channel(&self, name: &str) -> Option<usize> {
        self.channels.iter().position(|c| c == name)
    }

    /// The index here of each of `names`, in their order (OpenImageIO may give a file's
    /// channels in another order than they were written in); the first name it lacks
    /// otherwise.
    pub fn channels_as<'n>(&self, names: &'n [String]) -> Result<Vec<usize>, &'n str> {
        names
            .iter()
            .map(|c| self.channel(c).ok_or(c.as_str()))
            .collect()
    }
}

/// Writes `image` to `path` as a deep scanline OpenEXR (ZIPS), whatever its extension, its
/// channels in the types `image.half` says, with string attributes `strings` and 4×4 matrix
/// attributes `matrices` (row-major).
pub fn write_deep(
    path: &Path,
    image: &DeepImage,
    strings: &[(&str, &str)],
    matrices: &[(&str, [f32; 16])],
) -> Result<(), ImageError> {
    let invalid = |m: &str| ImageError::of(path, ErrorKind::InvalidArgument, m);
    let c = |s: &str| CString::new(s).map_err(|_| invalid("a name with a NUL byte"));
    let c_path = c_path(path)?;
    let names = image
        .channels
        .iter()
        .map(|n| c(n))
        .collect::<Result<Vec<_>, _>>()?;
    let name_ptrs: Vec<*const c_char> = names.iter().map(|n| n.as_ptr()).collect();
    let (string_names, string_values) = (
        strings
            .iter()
            .map(|(k, _)| c(k))
            .collect::<Result<Vec<_>, _>>()?,
        strings
            .iter()
            .map(|(_, v)| c(v))
            .collect::<Result<Vec<_>, _>>()?,
    );
    let sn: Vec<*const c_char> = string_names.iter().map(|n| n.as_ptr()).collect();
    let sv: Vec<*const c_char> = string_values.iter().map(|n| n.as_ptr()).collect();
    let matrix_names = matrices
        .iter()
        .map(|(k, _)| c(k))
        .collect::<Result<Vec<_>, _>>()?;
    let mn: Vec<*const c_char> = matrix_names.iter().map(|n| n.as_ptr()).collect();
    let mv: Vec<f32> = matrices.iter().flat_map(|(_, m)| *m).collect();
    let pixels = image.width as usize * image.height as usize;
    if image.counts.len() != pixels {
        return Err(invalid("sample counts for another number of pixels"));
    }
    let dims = [image.width, image.height, image.origin[0], image.origin[1]]
        .into_iter()
        .chain(image.full)
        .map(i32::try_from)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|_| invalid("a window too large"))?;
    if image.half.len() != names.len() {
        return Err(invalid("a half flag for another number of channels"));
    }
    let half: Vec<u8> = image.half.iter().map(|&h| u8::from(h)).collect();
    let raw = ffi::PoDeepImage {
        window: ffi::PoDeepWindow {
            width: dims[0],
            height: dims[1],
            x: dims[2],
            y: dims[3],
            full_width: dims[4],
            full_height: dims[5],
        },
        channels: i32::try_from(names.len()).map_err(|_| invalid("too many channels"))?,
        names: name_ptrs.as_ptr(),
        half: half.as_ptr(),
        counts: image.counts.as_ptr(),
        values: image.values.as_ptr(),
        value_count: image.values.len(),
    };
    let shim = shim_for(path)?;
    // SAFETY: every pointer points into a live buffer of the length given beside it (the
    // shim checks the values against the counts), every string is NUL-terminated.
    let status = unsafe {
        shim.po_deep_write(
            c_path.as_ptr(),
            &raw,
            sn.as_ptr(),
            sv.as_ptr(),
            sn.len() as i32,
            mn.as_ptr(),
            mv.as_ptr(),
            mn.len() as i32,
        )
    };
    ImageError::check(shim, path, status)
}

/// Reads the deep image at `path`: its samples.
pub fn read_deep(path: &Path) -> Result<DeepImage, ImageError> {
    read(path, false).map(|(image, _)| image)
}

/// [`read_deep`], and OpenImageIO's flattening of the image, every channel of every pixel
/// interleaved (the tests' compositor, independent of plume's).
pub fn read_deep_flattened(path: &Path) -> Result<(DeepImage, Vec<f32>), ImageError> {
    read(path, true)
}

/// The deep image at `path`, and its flattening when `flatten` (else empty).
fn read(path: &Path, flatten: bool) -> Result<(DeepImage, Vec<f32>), ImageError> {
    let c_path = c_path(path)?;
    let shim = shim_for(path)?;
    let check = |status| ImageError::check(shim, path, status);
    let mut handle: *mut ffi::PoDeep = std::ptr::null_mut();
    let mut info = ffi::PoDeepInfo::default();
    // SAFETY: c_path is NUL-terminated; handle and info are valid for writes.
    let status = unsafe { shim.po_deep_open(c_path.as_ptr(), &mut handle, &mut info) };
    check(status)?;
    let open = DeepHandle(shim, handle);
    let win = info.window;
    let (w, h, ch) = (
        win.width.max(0) as usize,
        win.height.max(0) as usize,
        info.channels.max(0) as usize,
    );
    // SAFETY: the handle is open; the names are copied.
    let channels = (0..info.channels)
        .map(|c| unsafe { cstr(shim.po_deep_channel_name(open.1, c)) })
        .collect::<Vec<_>>();
    let mut counts = vec![0u32; w * h];
    let mut values = vec![0.0f32; info.samples as usize * ch];
    // SAFETY: both buffers have the lengths given, which the shim checks.
    let status = unsafe {
        shim.po_deep_read(
            open.1,
            counts.as_mut_ptr(),
            counts.len(),
            values.as_mut_ptr(),
            values.len(),
        )
    };
    check(status)?;
    let mut flat = Vec::new();
    if flatten {
        flat = vec![0.0f32; w * h * ch];
        // SAFETY: the buffer has the length given, which the shim checks.
        let status = unsafe { shim.po_deep_flatten(open.1, flat.as_mut_ptr(), flat.len()) };
        check(status)?;
    }
    let origin = [win.x.max(0) as u32, win.y.max(0) as u32];
    let image = DeepImage {
        width: w as u32,
        height: h as u32,
        origin,
        full: [win.full_width.max(0) as u32, win.full_height.max(0) as u32],
        channels,
        half: (0..ch)
            .map(|c| c < 64 && info.half_channels >> c & 1 == 1)
            .collect(),
        counts,
        values,
    };
    Ok((image, flat))
}

/// Closes a deep handle however [`read`] returns.
struct DeepHandle(&'static ffi::Shim, *mut ffi::PoDeep);

impl Drop for DeepHandle {
    fn drop(&mut self) {
        // SAFETY: the pointer came from po_deep_open and is closed exactly once.
        unsafe { self.0.po_deep_close(self.1) }
    }
}
