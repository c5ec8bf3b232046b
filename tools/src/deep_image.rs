//! The deep OpenEXR a render writes beside its flat one (`output.deep`), through
//! OpenImageIO (`oiio_sys::write_deep`; the exr crate writes no deep data): each pixel's
//! slabs of camera depth as samples `R, G, B, A, Z, ZBack` ([`integrator::deep`]), in the
//! EXR's colour space (`R, G, B, A` as half floats with `output.half`, the depths float),
//! with the flat EXR's `software`, `plume/shot`, `worldToCamera` and `worldToNDC`.

use std::path::Path;

use integrator::deep::DEEP_CHANNELS;
use integrator::film::{Film, SHOT_ATTRIBUTE, SOFTWARE};

/// The deep image of `film` (which must have kept its deep slabs), as written.
pub fn deep_image(film: &Film) -> Result<oiio_sys::DeepImage, String> {
    let deep = film.deep.as_ref().ok_or("the render kept no deep slabs")?;
    let mut counts = Vec::with_capacity(film.samples.len());
    let mut values = Vec::new();
    for (i, &n) in film.samples.iter().enumerate() {
        counts.push(deep.samples(i, n, |xyz| film.colorspace.from_xyz(xyz), &mut values));
    }
    Ok(oiio_sys::DeepImage {
        width: film.width,
        height: film.height,
        origin: film.origin,
        full: film.full,
        channels: DEEP_CHANNELS.map(String::from).to_vec(),
        // Colour and alpha as the flat EXR has them (`output.half`); depths always float.
        half: DEEP_CHANNELS
            .map(|c| film.half && !c.starts_with('Z'))
            .to_vec(),
        counts,
        values,
    })
}

/// Writes `image` to `path` as plume's deep images are, with `software`, `plume/shot`
/// (`settings`) and the camera's `worldToCamera` and `worldToNDC` (the flat EXR's), whole
/// or not at all: beside it and renamed over it, as every output. The error is the cause
/// alone.
pub fn write_deep_image(
    path: &Path,
    image: &oiio_sys::DeepImage,
    settings: Option<&str>,
    camera: Option<([f32; 16], [f32; 16])>,
) -> Result<(), String> {
    let mut strings = vec![("software", SOFTWARE)];
    if let Some(s) = settings {
        strings.push((SHOT_ATTRIBUTE, s));
    }
    let matrices: Vec<(&str, [f32; 16])> = camera
        .iter()
        .flat_map(|&(to_camera, to_ndc)| [("worldToCamera", to_camera), ("worldToNDC", to_ndc)])
        .collect();
    volume_core::replace::write_replacing_at(path, |tmp| {
        oiio_sys::write_deep(tmp, image, &strings, &matrices)
            .map_err(|e| format!("{}: {}", e.kind_label(), e.message))
    })
}
