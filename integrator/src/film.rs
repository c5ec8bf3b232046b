//! The film: per-pixel sums of XYZ, samples and transmittance, written as an OpenEXR
//! image (linear Rec.709 RGB plus alpha = 1 − transmittance) through the `exr` crate, and a
//! PNG preview (sRGB transfer, exposure) through the `png` crate.

use std::path::Path;

use crate::spectrum::{xyz_to_acescg, xyz_to_linear_srgb};

/// The colour space of the EXR's RGB.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorSpace {
    /// Linear Rec.709 primaries, D65 (the PNG preview is always this, with the sRGB curve).
    #[default]
    LinearSrgb,
    /// Linear ACEScg (AP1 primaries, ACES white).
    AcesCg,
}

impl ColorSpace {
    /// The names a shot's `output.colorspace` gives: `srgb`, `acescg`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "srgb" => Some(Self::LinearSrgb),
            "acescg" => Some(Self::AcesCg),
            _ => None,
        }
    }

    /// CIE XYZ in this space.
    pub fn from_xyz(self, xyz: [f32; 3]) -> [f32; 3] {
        match self {
            Self::LinearSrgb => xyz_to_linear_srgb(xyz),
            Self::AcesCg => xyz_to_acescg(xyz),
        }
    }

    /// The matrix that takes this space's RGB to CIE XYZ: the inverse of [`Self::from_xyz`]'s,
    /// so that a colour read back from a render's EXR goes back to what the film held.
    pub fn to_xyz_matrix(self) -> glam::DMat3 {
        let column = |i: usize| {
            let mut e = [0.0f32; 3];
            e[i] = 1.0;
            glam::DVec3::from(self.from_xyz(e).map(f64::from))
        };
        glam::DMat3::from_cols(column(0), column(1), column(2)).inverse()
    }
}

/// The EXR's lossless compression, applied to each 64 × 64 tile: ZIP (zlib, OpenEXR's
/// `ZIP_COMPRESSION`), PIZ (wavelet and Huffman, which wins on half-float photographs but
/// not on these renders' noisy float channels), RLE (fast, small only on flat areas) or
/// none. BENCHMARKS.md ("EXR compression") measures their sizes and costs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExrCompression {
    #[default]
    Zip,
    Piz,
    Rle,
    None,
}

impl ExrCompression {
    /// The names a shot gives: `zip`, `piz`, `rle`, `none`.
    pub const NAMES: [&'static str; 4] = ["zip", "piz", "rle", "none"];

    /// The compression named `name` (one of [`Self::NAMES`]).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "zip" => Some(Self::Zip),
            "piz" => Some(Self::Piz),
            "rle" => Some(Self::Rle),
            "none" => Some(Self::None),
            _ => None,
        }
    }

    fn exr(self) -> exr::prelude::Compression {
        use exr::prelude::Compression;
        match self {
            Self::Zip => Compression::ZIP16,
            Self::Piz => Compression::PIZ,
            Self::Rle => Compression::RLE,
            Self::None => Compression::Uncompressed,
        }
    }
}

/// Accumulated samples of a `width × height` image: the whole frame, or a window of it
/// (a crop) at `origin` in a frame of `full` pixels.
#[derive(Debug, Clone)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    /// The window's top-left pixel in the full frame ([0, 0] for the whole frame).
    pub origin: [u32; 2],
    /// The full frame's width and height (the EXR's display window).
    pub full: [u32; 2],
    /// XYZ sums per pixel, row-major from the top.
    pub xyz: Vec<[f64; 3]>,
    /// Sums of primary-ray transmittance per pixel (for alpha).
    pub transmittance: Vec<f64>,
    pub samples: Vec<u32>,
    /// XYZ sums of the emitted part of the radiance (the emission AOV).
    pub emission: Vec<[f64; 3]>,
    /// Sums of each sample's squared luminance (Y): with `xyz`'s Y, the pixel's sample
    /// variance (adaptive sampling's error estimate, the `variance` AOV).
    pub y_squared: Vec<f64>,
    /// Density lookups per pixel, summed over its samples (the `lookups` AOV: where the
    /// render's time goes).
    pub lookups: Vec<f64>,
    /// XYZ sums of the named parts of the radiance, pixel by pixel, each pixel's parts in
    /// the order of [`Film::part_names`]: each light group's part (the light-group AOVs),
    /// then the light that scattered once and more often (the scattering AOVs,
    /// [`crate::render::SCATTERING_AOVS`]), those the render keeps; empty when it keeps
    /// none.
    pub parts: Vec<[f64; 3]>,
    /// The parts' names, the prefixes of their AOVs' channels (the light groups' `sky`,
    /// `sun`, `lights` by kind, or the shot's names; `direct`, `indirect`).
    pub part_names: Vec<String>,
    /// Each pixel's light and opacity by slab of camera depth, for a deep image
    /// ([`crate::deep`]; `None`: the render kept none).
    pub deep: Option<crate::deep::DeepFilm>,
    /// The EXR's colour space.
    pub colorspace: ColorSpace,
    /// The EXR's compression.
    pub compression: ExrCompression,
    /// The EXR's colour, alpha and emission channels in half floats (16 bits) instead of
    /// full (32); the statistics AOVs stay full.
    pub half: bool,
    /// What the film was rendered with (a shot file's text), written as the EXR's string
    /// attribute `plume/shot` (UTF-8) so that a frame says how it was made.
    pub settings: Option<String>,
    /// The camera that rendered it: the EXR carries its `worldToCamera` and `worldToNDC`.
    pub camera: Option<crate::camera::Camera>,
    /// Rendered over a transparent background (the camera did not see the environment):
    /// its colour is the volume's alone, premultiplied by its alpha, and the PNG preview
    /// carries the alpha too.
    pub transparent: bool,
}

/// A film write that failed.
#[derive(Debug, thiserror::Error)]
pub enum FilmError {
    #[error("{path}: {message}")]
    Write { path: String, message: String },
}

impl Film {
    /// An empty film.
    pub fn new(width: u32, height: u32) -> Film {
        let n = (width as usize) * (height as usize);
        Film {
            width,
            height,
            origin: [0, 0],
            full: [width, height],
            xyz: vec![[0.0; 3]; n],
            transmittance: vec![0.0; n],
            samples: vec![0; n],
            emission: vec![[0.0; 3]; n],
            y_squared: vec![0.0; n],
            lookups: vec![0.0; n],
            parts: Vec::new(),
            part_names: Vec::new(),
            deep: None,
            colorspace: ColorSpace::LinearSrgb,
            compression: ExrCompression::default(),
            half: false,
            settings: None,
            camera: None,
            transparent: false,
        }
    }

    /// An empty film of the window `[x0, y0, x1, y1)` of a `full` frame.
    pub fn window(full: [u32; 2], [x0, y0, x1, y1]: [u32; 4]) -> Film {
        Film {
            origin: [x0, y0],
            full,
            ..Film::new(x1 - x0, y1 - y0)
        }
    }

    /// About the most memory, in bytes, that rendering `pixels` pixels holds at once with
    /// `parts` named parts kept (light groups, scattering AOVs): a film's sums (76 bytes a pixel, and 24 a
    /// group) three times over (the rows of a pass, the pass's film and the film it is added
    /// to), and the EXR's channels (10 floats a pixel, and 3 a group). At 2048 × 2048 on the
    /// smoke shot the peak resident size was 163 bytes a pixel at a fixed sample count and
    /// 233 progressively, against the 268 this gives without groups.
    pub fn bytes_to_render(pixels: u64, parts: usize) -> u64 {
        let g = parts as u64;
        3 * Film::bytes(pixels, parts) + pixels * 4 * (10 + 3 * g)
    }

    /// The bytes a film of `pixels` pixels with `parts` named parts holds: 76 a
    /// pixel (its colour, emission, transmittance, variance and lookup sums and its sample
    /// count) and 24 a group.
    pub fn bytes(pixels: u64, parts: usize) -> u64 {
        pixels * (76 + 24 * parts as u64)
    }

    /// Adds another film's samples of the same image (a further pass).
    pub fn add(&mut self, o: &Film) {
        debug_assert_eq!(
            (self.width, self.height, self.origin),
            (o.width, o.height, o.origin)
        );
        for (a, b) in self.xyz.iter_mut().zip(&o.xyz) {
            *a = [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
        }
        for (a, b) in self.emission.iter_mut().zip(&o.emission) {
            *a = [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
        }
        for (a, b) in self.transmittance.iter_mut().zip(&o.transmittance) {
            *a += b;
        }
        for (a, b) in self.y_squared.iter_mut().zip(&o.y_squared) {
            *a += b;
        }
        for (a, b) in self.lookups.iter_mut().zip(&o.lookups) {
            *a += b;
        }
        for (a, b) in self.samples.iter_mut().zip(&o.samples) {
            *a += b;
        }
        for (a, b) in self.parts.iter_mut().zip(&o.parts) {
            *a = [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
        }
        if let (Some(a), Some(b)) = (&mut self.deep, &o.deep) {
            a.add(b);
        }
    }

    /// Mean linear sRGB of pixel `i`.
    pub fn rgb(&self, i: usize) -> [f32; 3] {
        xyz_to_linear_srgb(self.mean_xyz(i))
    }

    /// Mean XYZ of pixel `i`.
    pub fn mean_xyz(&self, i: usize) -> [f32; 3] {
        let n = f64::from(self.samples[i].max(1));
        self.xyz[i].map(|c| (c / n) as f32)
    }

    /// Pixel `i` in the film's colour space.
    pub fn output_rgb(&self, i: usize) -> [f32; 3] {
        self.colorspace.from_xyz(self.mean_xyz(i))
    }

    /// The variance of pixel `i`'s mean luminance (Y), estimated from its samples: the
    /// sample variance over the sample count (0 with fewer than two samples).
    pub fn mean_y_variance(&self, i: usize) -> f64 {
        let n = f64::from(self.samples[i]);
        if n < 2.0 {
            return 0.0;
        }
        let sum = self.xyz[i][1];
        let var = (self.y_squared[i] - sum * sum / n).max(0.0) / (n - 1.0);
        var / n
    }

    /// Mean alpha (1 − transmittance of the primary ray) of pixel `i`; 0 for a pixel
    /// without samples (one a render cut short left out), which shows as a hole.
    pub fn alpha(&self, i: usize) -> f32 {
        match self.samples[i] {
            0 => 0.0,
            n => (1.0 - self.transmittance[i] / f64::from(n)) as f32,
        }
    }

    /// The mean of the XYZ sums `sum` of pixel `i`, in the film's colour space.
    fn output_mean(&self, i: usize, sum: [f64; 3]) -> [f32; 3] {
        let n = f64::from(self.samples[i].max(1));
        self.colorspace.from_xyz(sum.map(|c| (c / n) as f32))
    }

    /// The emission AOV of pixel `i` in the film's colour space.
    pub fn output_emission(&self, i: usize) -> [f32; 3] {
        self.output_mean(i, self.emission[i])
    }

    /// Part `g`'s AOV of pixel `i` (in the order of [`Film::part_names`]) in the film's colour space
    /// ([`Film::parts`], which must be kept).
    pub fn output_part(&self, i: usize, g: usize) -> [f32; 3] {
        let parts = self.part_names.len();
        self.output_mean(i, self.parts[i * parts + g])
    }

    /// Writes an OpenEXR file: R, G, B (the film's colour space) and A (1 − transmittance of
    /// the camera ray), plus the AOVs `emission.R`, `emission.G`, `emission.B` (the emitted
    /// part of the radiance), with [`Film::parts`] kept `NAME.R/G/B` for each part
    /// of [`Film::part_names`] (each light group's part: they and the emission sum to the
    /// colour), `samples`
    /// (samples per pixel), `variance` (the estimated variance of the pixel's mean
    /// luminance, Y of XYZ) and `lookups` (density lookups per sample: the pixel's cost).
    /// The display window is the
    /// full frame and the data window the film's, so a crop sits where it belongs; with a
    /// camera, the header has OpenEXR's `worldToCamera` and `worldToNDC`.
    pub fn write_exr(&self, path: &Path) -> Result<(), FilmError> {
        self.exr_layer().write(path)
    }

    /// The EXR layer [`Film::write_exr`] writes.
    pub fn exr_layer(&self) -> ExrLayer {
        let n = (self.width as usize) * (self.height as usize);
        let rgb: Vec<[f32; 3]> = (0..n).map(|i| self.output_rgb(i)).collect();
        let em: Vec<[f32; 3]> = (0..n).map(|i| self.output_emission(i)).collect();
        let pick = |src: &[[f32; 3]], c: usize| src.iter().map(|p| p[c]).collect::<Vec<f32>>();
        // The picture's channels (colour, alpha, emission) in half floats when asked; the
        // statistics AOVs always in full floats (a half's integers stop at 2048 samples).
        let picture = |name: &str, values| ExrChannel::new(name, values, self.half);
        let stat = |name: &str, values| ExrChannel::new(name, values, false);
        let mut channels = vec![
            picture("R", pick(&rgb, 0)),
            picture("G", pick(&rgb, 1)),
            picture("B", pick(&rgb, 2)),
            picture("A", (0..n).map(|i| self.alpha(i)).collect()),
        ];
        let mut colour = |prefix: &str, values: &[[f32; 3]]| {
            for (c, name) in ["R", "G", "B"].iter().enumerate() {
                channels.push(picture(&format!("{prefix}.{name}"), pick(values, c)));
            }
        };
        colour("emission", &em);
        if !self.parts.is_empty() {
            for (g, prefix) in self.part_names.iter().enumerate() {
                let values: Vec<[f32; 3]> = (0..n).map(|i| self.output_part(i, g)).collect();
                colour(prefix, &values);
            }
        }
        channels.extend([
            stat("samples", self.samples.iter().map(|&s| s as f32).collect()),
            stat(
                "variance",
                (0..n).map(|i| self.mean_y_variance(i) as f32).collect(),
            ),
            stat(
                "lookups",
                (0..n)
                    .map(|i| (self.lookups[i] / f64::from(self.samples[i].max(1))) as f32)
                    .collect(),
            ),
        ]);
        ExrLayer {
            size: [self.width, self.height],
            origin: self.origin,
            full: self.full,
            channels,
            settings: self.settings.clone(),
            camera: self.camera.as_ref().map(|c| {
                (
                    c.world_to_camera().map(|x| x as f32),
                    c.world_to_ndc().map(|x| x as f32),
                )
            }),
            compression: self.compression,
        }
    }

    /// Writes an 8-bit sRGB PNG preview, scaled by 2^`exposure` ([`Preview::write_png`]).
    pub fn write_png(&self, path: &Path, exposure: f32) -> Result<(), FilmError> {
        self.preview().write_png(path, exposure)
    }

    /// What the PNG preview shows: each pixel's mean linear sRGB and alpha.
    pub fn preview(&self) -> Preview {
        Preview {
            width: self.width,
            height: self.height,
            transparent: self.transparent,
            rgb: (0..self.xyz.len()).map(|i| self.rgb(i)).collect(),
            alpha: (0..self.xyz.len()).map(|i| self.alpha(i)).collect(),
        }
    }
}

/// A PNG preview's pixels before encoding: linear sRGB and alpha per pixel, rows from the
/// top; [`Preview::transparent`] when the render was over a transparent background.
#[derive(Debug, Clone)]
pub struct Preview {
    pub width: u32,
    pub height: u32,
    pub transparent: bool,
    pub rgb: Vec<[f32; 3]>,
    pub alpha: Vec<f32>,
}

impl Preview {
    /// The preview of pixels as an EXR holds them: `rgb`'s R, G and B planes in
    /// `colorspace` (taken back to linear sRGB through CIE XYZ; as they are when already
    /// linear sRGB) and `alpha` (1 where there is none), e.g. a render read back.
    pub fn of_exr(
        [width, height]: [u32; 2],
        transparent: bool,
        colorspace: ColorSpace,
        [r, g, b]: [&[f32]; 3],
        alpha: Option<&[f32]>,
    ) -> Preview {
        let to_xyz = colorspace.to_xyz_matrix();
        let rgb = (0..r.len())
            .map(|i| {
                let c = [r[i], g[i], b[i]];
                if colorspace == ColorSpace::LinearSrgb {
                    return c;
                }
                let xyz = to_xyz * glam::DVec3::from(c.map(f64::from));
                xyz_to_linear_srgb(xyz.to_array().map(|v| v as f32))
            })
            .collect();
        Preview {
            width,
            height,
            transparent,
            rgb,
            alpha: alpha.map_or_else(|| vec![1.0; r.len()], <[f32]>::to_vec),
        }
    }

    /// Writes an 8-bit sRGB PNG, scaled by 2^`exposure`. A transparent preview's is RGBA:
    /// PNG's alpha is straight, so its colour is the film's over its alpha (black where the
    /// alpha is 0).
    pub fn write_png(&self, path: &Path, exposure: f32) -> Result<(), FilmError> {
        let scale = 2f32.powf(exposure);
        let channels = if self.transparent { 4 } else { 3 };
        let code = |v: f32| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
        let mut data = Vec::with_capacity(self.rgb.len() * channels);
        for (rgb, &alpha) in self.rgb.iter().zip(&self.alpha) {
            let alpha = alpha.clamp(0.0, 1.0);
            let over = if !self.transparent {
                1.0
            } else if alpha > 0.0 {
                1.0 / alpha
            } else {
                0.0
            };
            for &c in rgb {
                data.push(code(srgb_transfer(c * scale * over)));
            }
            if self.transparent {
                data.push(code(alpha));
            }
        }
        write_replacing(path, |file| {
            let mut buffered = std::io::BufWriter::new(file);
            let mut enc = png::Encoder::new(&mut buffered, self.width, self.height);
            enc.set_color(if self.transparent {
                png::ColorType::Rgba
            } else {
                png::ColorType::Rgb
            });
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(|e| e.to_string())?;
            writer.write_image_data(&data).map_err(|e| e.to_string())?;
            writer.finish().map_err(|e| e.to_string())?;
            std::io::Write::flush(&mut buffered).map_err(|e| e.to_string())
        })
    }
}

/// One channel of an [`ExrLayer`]: its name and values (row-major from the top), stored in
/// half floats or full ones.
#[derive(Debug, Clone)]
pub struct ExrChannel {
    pub name: String,
    pub values: Vec<f32>,
    pub half: bool,
}

impl ExrChannel {
    pub fn new(name: &str, values: Vec<f32>, half: bool) -> ExrChannel {
        ExrChannel {
            name: name.to_string(),
            values,
            half,
        }
    }
}

/// A render as plume writes it to OpenEXR: one layer named `plume` of `size` pixels at
/// `origin` (the data window) in a display window of `full` pixels, its channels, the
/// `plume/shot` settings text, and the camera's `worldToCamera` and `worldToNDC`. A
/// [`Film`] writes itself as one; `plume merge` writes the renders it combines as one.
#[derive(Debug, Clone)]
pub struct ExrLayer {
    pub size: [u32; 2],
    pub origin: [u32; 2],
    pub full: [u32; 2],
    pub channels: Vec<ExrChannel>,
    pub settings: Option<String>,
    /// `worldToCamera` and `worldToNDC` (M44f, row vectors).
    pub camera: Option<([f32; 16], [f32; 16])>,
    pub compression: ExrCompression,
}

impl ExrLayer {
    /// Writes the layer to `path` (by rename, so an existing file is whole before and
    /// after). Every channel is marked linear (OpenEXR's pLinear off, which the exr crate
    /// would guess on for names other than R, G and B), and the blocks go in file order, so
    /// the same layer always writes the same bytes. The layer's values move into the
    /// writer rather than being copied for it.
    pub fn write(self, path: &Path) -> Result<(), FilmError> {
        use exr::prelude::*;
        let (w, h) = (self.size[0] as usize, self.size[1] as usize);
        let channels = self
            .channels
            .into_iter()
            .map(|c| {
                let samples = if c.half {
                    FlatSamples::F16(c.values.into_iter().map(f16::from_f32).collect())
                } else {
                    FlatSamples::F32(c.values)
                };
                AnyChannel {
                    quantize_linearly: false,
                    ..AnyChannel::new(c.name.as_str(), samples)
                }
            })
            .collect();
        let channels = AnyChannels::sort(channels);
        let mut attributes = LayerAttributes::named("plume");
        attributes.software_name = Some(Text::from(SOFTWARE));
        if let Some(settings) = &self.settings {
            // One attribute only: the crate keeps these in a hash map, whose order would
            // change the file's bytes from one run to the next.
            attributes.other.insert(
                Text::from(SHOT_ATTRIBUTE),
                AttributeValue::Text(Text::from_slice_unchecked(settings.as_bytes())),
            );
        }
        attributes.layer_position = Vec2(self.origin[0] as i32, self.origin[1] as i32);
        if let Some((to_camera, to_ndc)) = self.camera {
            // OpenEXR's standard camera attributes, which compositors read to line 3D work
            // up with the render.
            attributes.world_to_camera = Some(to_camera);
            attributes.world_to_normalized_device = Some(to_ndc);
        }
        // Increasing line order makes the parallel writer put the blocks in file order (with
        // `Unspecified` they land in the order the threads finish them).
        let encoding = Encoding {
            compression: self.compression.exr(),
            line_order: LineOrder::Increasing,
            ..Encoding::FAST_LOSSLESS
        };
        let display =
            IntegerBounds::from_dimensions((self.full[0] as usize, self.full[1] as usize));
        let image = Image::new(
            ImageAttributes::new(display),
            Layer::new((w, h), attributes, encoding, channels),
        );
        write_replacing(path, |file| {
            image.write().to_unbuffered(file).map_err(|e| e.to_string())
        })
    }
}

/// The EXR string attribute that holds the settings a render was made with.
pub const SHOT_ATTRIBUTE: &str = "plume/shot";

/// What the EXR header's `software` attribute names.
pub const SOFTWARE: &str = concat!("plume ", env!("CARGO_PKG_VERSION"));

/// [`volume_core::replace::write_replacing`], its error naming `path`.
fn write_replacing(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> Result<(), String>,
) -> Result<(), FilmError> {
    volume_core::replace::write_replacing(path, write).map_err(|message| FilmError::Write {
        path: path.display().to_string(),
        message,
    })
}

/// The RGB pixels of an OpenEXR file's first RGB(A) layer (rows from the top): its width,
/// height and pixels, or the reader's message.
pub fn read_rgb(path: &Path) -> Result<(usize, usize, Vec<[f32; 3]>), String> {
    use exr::prelude::*;
    let img = read_first_rgba_layer_from_file(
        path,
        |res, _| {
            (
                res.width(),
                res.height(),
                vec![[0.0f32; 3]; res.width() * res.height()],
            )
        },
        |px: &mut (usize, usize, Vec<[f32; 3]>), p, (r, g, b, _a): (f32, f32, f32, f32)| {
            let w = px.0;
            px.2[p.y() * w + p.x()] = [r, g, b];
        },
    )
    .map_err(|e| e.to_string())?;
    Ok(img.layer_data.channel_data.pixels)
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear value.
pub fn srgb_transfer(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x.max(0.0)
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse of [`srgb_transfer`]: the linear value of an sRGB-encoded one in [0, 1].
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> plume_tests::Scratch {
        plume_tests::Scratch::new(&format!("film-{name}"))
    }

    /// A film of several EXR tiles (64 × 64 each) with a different value in every pixel.
    fn gradient_film() -> Film {
        let mut f = Film::new(200, 150);
        for i in 0..f.xyz.len() {
            let v = i as f64 * 1e-4;
            f.xyz[i] = [v, 0.5 * v, 0.25 + v];
            f.emission[i] = [0.1 * v, 0.0, v];
            f.transmittance[i] = (i % 7) as f64 / 7.0;
            f.samples[i] = 1 + (i % 3) as u32;
        }
        f
    }

    #[test]
    fn the_same_film_writes_the_same_exr_bytes_and_names_its_software() {
        let d = scratch("bytes");
        let f = gradient_film();
        let (a, b) = (d.join("a.exr"), d.join("b.exr"));
        // Several writes, so that with unordered parallel blocks a different order shows.
        f.write_exr(&a).expect("write a");
        let first = std::fs::read(&a).expect("read a");
        for _ in 0..4 {
            f.write_exr(&b).expect("write b");
            assert!(
                std::fs::read(&b).expect("read b") == first,
                "EXR bytes differ"
            );
        }
        let (w, h, px) = read_rgb(&a).expect("read back");
        assert_eq!((w, h), (200, 150));
        assert_eq!(px[1234], f.rgb(1234));
        let meta = exr::meta::MetaData::read_from_file(&a, false).expect("meta");
        let software = meta.headers[0].own_attributes.software_name.as_ref();
        assert_eq!(software.map(|t| t.to_string()), Some(SOFTWARE.to_string()));
        // Nothing but the two images is left in the directory.
        assert_eq!(std::fs::read_dir(&d).expect("dir").count(), 2);
    }

    /// Every compression is lossless: the pixels read back are the film's, bit for bit, and
    /// the header names the compression; ZIP (the default) writes fewer bytes than RLE.
    #[test]
    fn every_compression_reads_back_the_same_pixels() {
        let d = scratch("compression");
        let mut f = gradient_film();
        let mut sizes = Vec::new();
        for name in ExrCompression::NAMES {
            f.compression = ExrCompression::from_name(name).expect("a name");
            let p = d.join(format!("{name}.exr"));
            f.write_exr(&p).expect("write");
            let (_, _, px) = read_rgb(&p).expect("read back");
            assert!((0..px.len()).all(|i| px[i] == f.rgb(i)), "{name}");
            let meta = exr::meta::MetaData::read_from_file(&p, false).expect("meta");
            assert_eq!(meta.headers[0].compression, f.compression.exr(), "{name}");
            sizes.push(std::fs::metadata(&p).expect("size").len());
        }
        assert!(sizes[0] < sizes[2] && sizes[2] < sizes[3], "{sizes:?}");
        assert_eq!(ExrCompression::default(), ExrCompression::Zip);
        assert_eq!(ExrCompression::from_name("dwaa"), None);
    }

    /// Half floats: the picture's channels are 16-bit, within a half's rounding (2⁻¹¹
    /// relative) of the film, and the statistics AOVs stay 32-bit and exact.
    #[test]
    fn half_floats_hold_the_picture_and_leave_the_statistics_full() {
        let d = scratch("half");
        let mut f = gradient_film();
        f.half = true;
        let p = d.join("half.exr");
        f.write_exr(&p).expect("write");
        let (_, _, px) = read_rgb(&p).expect("read back");
        for (i, got) in px.iter().enumerate() {
            for (g, want) in got.iter().zip(f.rgb(i)) {
                assert!(
                    (g - want).abs() <= want.abs() * 4.9e-4 + 1e-7,
                    "{i}: {g} against {want}"
                );
            }
        }
        let meta = exr::meta::MetaData::read_from_file(&p, false).expect("meta");
        for c in &meta.headers[0].channels.list {
            let half = !["samples", "variance", "lookups"].contains(&c.name.to_string().as_str());
            let want = if half {
                exr::meta::attribute::SampleType::F16
            } else {
                exr::meta::attribute::SampleType::F32
            };
            assert_eq!(c.sample_type, want, "{}", c.name);
        }
        let full = d.join("full.exr");
        f.half = false;
        f.write_exr(&full).expect("write");
        let size = |p: &Path| std::fs::metadata(p).expect("size").len();
        assert!(
            size(&p) < size(&full),
            "{} against {}",
            size(&p),
            size(&full)
        );
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let d = scratch("fail");
        let p = d.join("out.exr");
        std::fs::write(&p, b"the previous render").expect("seed");
        let e = write_replacing(&p, |file| {
            std::io::Write::write_all(file, b"half an ima").map_err(|e| e.to_string())?;
            Err("disk full".into())
        })
        .expect_err("the write fails");
        assert_eq!(e.to_string(), format!("{}: disk full", p.display()));
        assert_eq!(std::fs::read(&p).expect("old"), b"the previous render");
        assert_eq!(std::fs::read_dir(&d).expect("dir").count(), 1);
        // A directory that does not exist: the error names the output path.
        let missing = d.join("no such dir").join("x.png");
        let e = gradient_film()
            .write_png(&missing, 0.0)
            .expect_err("no directory");
        assert!(
            e.to_string().starts_with(&missing.display().to_string()),
            "{e}"
        );
        // And a successful write replaces the old file whole.
        gradient_film().write_png(&p, 0.0).expect("png");
        assert_eq!(&std::fs::read(&p).expect("new")[1..4], b"PNG");
        assert_eq!(std::fs::read_dir(&d).expect("dir").count(), 1);
    }
}
