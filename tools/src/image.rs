//! Images a shot names: an environment map as linear Rec.709 RGB, from OpenEXR through
//! the `exr` crate (as every EXR plume reads and writes), or from any other format
//! OpenImageIO reads (Radiance `.hdr` from HDRI libraries, float TIFF, PNG, …);
//! [`is_openexr`] tells them apart by content.

use std::io::Read;
use std::path::Path;

/// A lat-long image as linear Rec.709 RGB, rows from the top, and what its reading assumed
/// that the user should hear (a low dynamic range, a decoded transfer function).
#[derive(Debug, Clone)]
pub struct LinearImage {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<[f32; 3]>,
    pub notes: Vec<String>,
}

/// Whether the file starts with OpenEXR's magic number (0x762f3101, little-endian); a file
/// that cannot be opened is its own error, whatever reader would have followed.
fn is_openexr(path: &Path) -> Result<bool, String> {
    let mut file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut magic = [0u8; 4];
    Ok(file.read_exact(&mut magic).is_ok() && magic == [0x76, 0x2f, 0x31, 0x01])
}

/// How an image's values relate to linear light.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Transfer {
    Linear,
    Srgb,
}

/// The transfer function OpenImageIO's colour space names, or why plume cannot tell it.
/// Float images that name none are linear (Radiance and float TIFF carry light as it is);
/// integer images must say, since both conventions are common there.
fn transfer_of(image: &oiio_sys::Image) -> Result<Transfer, String> {
    let space = image.colorspace.to_ascii_lowercase();
    match space.as_str() {
        "linear" | "lin_srgb" | "lin_rec709" | "scene_linear" | "srgb_linear" => {
            Ok(Transfer::Linear)
        }
        "srgb" | "srgb_texture" | "srgb_rec709_scene" => Ok(Transfer::Srgb),
        "" if image.is_float => Ok(Transfer::Linear),
        "" => Err(format!(
            "a {}-bit integer {} image that names no colour space (linear or sRGB?); \
             convert it to OpenEXR or Radiance HDR",
            image.bits, image.format
        )),
        _ => Err(format!(
            "its colour space is {:?}; plume reads linear Rec.709 or sRGB maps",
            image.colorspace
        )),
    }
}

/// Reads `path` as linear Rec.709 RGB: an OpenEXR file's RGB with the `exr` crate; any
/// other image through OpenImageIO, channels R, G and B by name, or a grey image's first
/// channel for all three, sRGB-encoded values decoded. The error is the cause alone (the
/// caller names the file and what it is for).
pub fn read_linear_rgb(path: &Path) -> Result<LinearImage, String> {
    if is_openexr(path)? {
        let (width, height, rgb) = integrator::film::read_rgb(path)?;
        return Ok(LinearImage {
            width,
            height,
            rgb,
            notes: Vec::new(),
        });
    }
    let image = oiio_sys::read(path).map_err(|e| match e.kind {
        oiio_sys::ErrorKind::NotFound => e.message,
        _ => format!("{}: {}", e.kind_label(), e.message),
    })?;
    linear_rgb_of(&image)
}

/// [`read_linear_rgb`] of an image already read.
fn linear_rgb_of(image: &oiio_sys::Image) -> Result<LinearImage, String> {
    let n = image.channels.len();
    let (r, g, b) = match (image.channel("R"), image.channel("G"), image.channel("B")) {
        (Some(r), Some(g), Some(b)) => (r, g, b),
        _ if n <= 2 => (0, 0, 0),
        _ => {
            return Err(format!(
                "a {n}-channel image without R, G and B channels (it has {})",
                image.channels.join(", ")
            ))
        }
    };
    let transfer = transfer_of(image)?;
    let decode = |v: f32| match transfer {
        Transfer::Linear => v,
        Transfer::Srgb => integrator::film::srgb_to_linear(v),
    };
    let rgb = image
        .pixels
        .chunks_exact(n)
        .map(|p| [decode(p[r]), decode(p[g]), decode(p[b])])
        .collect();
    let mut notes = Vec::new();
    if !image.is_float {
        notes.push(format!(
            "an integer image ({} bits a channel, {}{}) holds no light brighter than 1: a sun \
             in it is clipped and lights the volume too weakly; an HDR map (OpenEXR, \
             Radiance .hdr) keeps it",
            image.bits,
            image.format,
            if transfer == Transfer::Srgb {
                ", sRGB decoded to linear"
            } else {
                ""
            }
        ));
    }
    if n <= 2 && image.channel("R").is_none() {
        notes.push(format!(
            "a grey image: its channel {:?} lights all of R, G and B",
            image.channels[0]
        ));
    }
    Ok(LinearImage {
        width: image.width,
        height: image.height,
        rgb,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(
        channels: &[&str],
        colorspace: &str,
        is_float: bool,
        pixels: Vec<f32>,
    ) -> oiio_sys::Image {
        oiio_sys::Image {
            width: pixels.len() / channels.len(),
            height: 1,
            channels: channels.iter().map(|c| c.to_string()).collect(),
            pixels,
            format: "test".into(),
            colorspace: colorspace.into(),
            is_float,
            bits: if is_float { 32 } else { 8 },
        }
    }

    #[test]
    fn colour_spaces_are_decoded_taken_or_refused_by_name() {
        let rgb = |space: &str, is_float: bool| {
            linear_rgb_of(&image(
                &["R", "G", "B"],
                space,
                is_float,
                vec![0.5, 0.04045, 1.0],
            ))
        };
        for (space, float) in [("linear", true), ("scene_linear", false), ("", true)] {
            let got = rgb(space, float).expect(space);
            assert_eq!(got.rgb, [[0.5, 0.04045, 1.0]], "{space:?}");
            assert_eq!(
                got.notes.len(),
                usize::from(!float),
                "{space:?}: {:?}",
                got.notes
            );
        }
        let srgb = rgb("sRGB", false).expect("sRGB").rgb[0];
        assert!((srgb[0] - 0.214_041).abs() < 1e-5, "{srgb:?}");
        assert!((srgb[1] - 0.04045 / 12.92).abs() < 1e-7, "{srgb:?}");
        assert_eq!(srgb[2], 1.0);
        let unnamed = rgb("", false).expect_err("an integer image without a space");
        assert!(unnamed.contains("names no colour space"), "{unnamed}");
        let aces = rgb("ACEScg", true).expect_err("ACEScg");
        assert!(aces.contains("\"ACEScg\""), "{aces}");
    }

    #[test]
    fn channels_are_taken_by_name_or_as_grey() {
        // B, G, R order on file, with an alpha: taken by name.
        let bgra = image(
            &["B", "G", "R", "A"],
            "linear",
            true,
            vec![0.3, 0.2, 0.1, 1.0],
        );
        assert_eq!(linear_rgb_of(&bgra).expect("bgra").rgb, [[0.1, 0.2, 0.3]]);
        let grey = linear_rgb_of(&image(
            &["Y", "A"],
            "linear",
            true,
            vec![0.7, 1.0, 0.2, 1.0],
        ))
        .expect("grey");
        assert_eq!(grey.rgb, [[0.7; 3], [0.2; 3]]);
        assert!(
            grey.notes.iter().any(|n| n.contains("grey")),
            "{:?}",
            grey.notes
        );
        let xyz = linear_rgb_of(&image(&["X", "Y", "Z"], "linear", true, vec![0.0; 3]))
            .expect_err("XYZ channels");
        assert!(xyz.contains("X, Y, Z"), "{xyz}");
    }
}
