//! A render plume wrote, read back from its EXR: its windows, channels, camera and the
//! `plume/shot` settings it was rendered with. `plume merge` merges such renders, `plume
//! info` describes them, and `plume render` (and every command that takes a shot) renders
//! the shot one carries again ([`shot_text`]).

use std::path::{Path, PathBuf};

use exr::meta::attribute::{AttributeValue, Text};
use exr::meta::header::LayerAttributes;
use integrator::film::{ExrChannel, SHOT_ATTRIBUTE};

use crate::shot::Shot;

/// Whether `bytes` start as an OpenEXR file does: the magic number 20000630
/// (`76 2f 31 01`).
pub fn is_openexr(bytes: &[u8]) -> bool {
    bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01])
}

/// [`is_openexr`] of the file at `path` (`false` when it cannot be read).
pub fn is_openexr_file(path: &Path) -> bool {
    crate::shot::first_bytes(path).is_some_and(|head| is_openexr(&head))
}

/// Every layer and channel of the OpenEXR file at `path`, at its full resolution, with
/// every attribute (plume's renders, a plate's passes).
pub fn read_flat(path: &Path) -> exr::error::Result<exr::image::FlatImage> {
    use exr::prelude::*;
    read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
}

/// The `plume/shot` text of a layer's attributes.
fn shot_attribute(attributes: &LayerAttributes) -> Option<String> {
    match attributes.other.get(&Text::from(SHOT_ATTRIBUTE)) {
        Some(AttributeValue::Text(t)) => Some(String::from_utf8_lossy(t.bytes()).into_owned()),
        _ => None,
    }
}

/// Why an EXR is not a plume render, as the errors say it.
fn not_plume(name: &str, why: &str) -> String {
    format!(
        "{name}: not a plume render ({why}): plume reads back the EXRs plume render and \
         plume merge write, which carry the plume/shot settings and a samples AOV"
    )
}

/// Whether the EXR at `path` is deep (its header says so; `false` when it does not read).
pub fn is_deep(path: &Path) -> bool {
    exr::meta::MetaData::read_from_file(path, false).is_ok_and(|m| m.headers.iter().any(|h| h.deep))
}

/// The `plume/shot` settings text of the EXR at `path`, from its header alone (the pixels
/// are not read). The error names the file and says what is wrong: not a readable EXR
/// (missing, truncated, foreign), or an EXR that is not plume's.
pub fn shot_text(path: &Path) -> Result<String, String> {
    let name = path.display().to_string();
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| format!("{name}: not a readable OpenEXR file: {e}"))?;
    meta.headers
        .iter()
        .find_map(|h| shot_attribute(&h.own_attributes))
        .ok_or_else(|| not_plume(&name, "no plume/shot attribute"))
}

/// A channel of a render: its name, and whether the file holds it in half floats.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct ChannelName {
    pub name: String,
    pub half: bool,
}

/// One render, from its EXR's header: what it is, without its pixels
/// ([`Render::pixels`] reads them), so that what many renders are can be known, and their
/// merge planned, before any of them is read whole.
#[derive(Debug, Clone)]
pub struct Render {
    pub path: PathBuf,
    /// The display window's size (the full frame).
    pub full: [u32; 2],
    /// The data window's top-left pixel and size.
    pub origin: [u32; 2],
    pub size: [u32; 2],
    /// Its channels, in the file's order (the order [`Render::pixels`] gives them in).
    pub channels: Vec<ChannelName>,
    /// The `plume/shot` settings it was rendered with, in today's form
    /// ([`Shot::settings_in_todays_form`]: a key added since it was rendered has its
    /// default), or as written when this version cannot read them as a shot.
    pub shot: toml::Table,
    /// The `plume/shot` text as the file holds it.
    pub shot_text: String,
    pub camera: Option<([f32; 16], [f32; 16])>,
    /// The file's size in bytes.
    pub bytes: u64,
}

impl Render {
    /// Reads what a render plume wrote is from its header: its `plume` layer with a
    /// `samples` channel and the `plume/shot` attribute. The error names the file and what
    /// is wrong. A file cut after its header reads here; [`Render::pixels`] finds the cut.
    pub fn read_header(path: &Path) -> Result<Render, String> {
        Self::header_of(path, false)
    }

    /// [`Render::read_header`] of a deep image a render wrote (`output.deep`): its windows,
    /// channels, camera and `plume/shot`, with no `samples` channel (its samples are read
    /// through OpenImageIO, `oiio_sys::read_deep`). A flat EXR is refused by name.
    pub fn read_deep_header(path: &Path) -> Result<Render, String> {
        Self::header_of(path, true)
    }

    /// The header of a flat render, or of a deep image when `deep`.
    fn header_of(path: &Path, deep: bool) -> Result<Render, String> {
        use exr::math::Vec2;
        use exr::meta::attribute::SampleType;
        let name = path.display().to_string();
        let meta = std::fs::metadata(path).map_err(|e| format!("{name}: cannot read: {e}"))?;
        if meta.is_dir() {
            return Err(format!("{name}: a directory, not an EXR"));
        }
        let headers = exr::meta::MetaData::read_from_file(path, false)
            .map_err(|e| format!("{name}: not a readable OpenEXR file: {e}"))?
            .headers;
        let Some((header, text)) = headers
            .iter()
            .find_map(|h| shot_attribute(&h.own_attributes).map(|t| (h, t)))
        else {
            return Err(not_plume(&name, "no plume/shot attribute"));
        };
        if header.deep && !deep {
            return Err(format!(
                "{name}: a deep image (a render's output.deep): --skip-rendered reads the flat \
                 EXR rendered with it, plume merge merges it with deep images only, and plume \
                 info describes it"
            ));
        }
        if deep && !header.deep {
            return Err(format!(
                "{name}: a flat EXR, not a deep image: plume merge merges deep images with \
                 deep images only"
            ));
        }
        if !deep && !header.channels.list.iter().any(|c| c.name.eq("samples")) {
            return Err(not_plume(&name, "no samples channel"));
        }
        let written: toml::Table = text
            .parse()
            .map_err(|e| format!("{name}: its plume/shot attribute is not a shot: {e}"))?;
        let display = header.shared_attributes.display_window;
        let position = header.own_attributes.layer_position;
        if display.position != Vec2(0, 0) || position.0 < 0 || position.1 < 0 {
            return Err(format!(
                "{name}: a display window at ({}, {}) or a data window at ({}, {}): plume's \
                 renders start both at (0, 0)",
                display.position.0, display.position.1, position.0, position.1
            ));
        }
        let to_u32 = |v: usize| u32::try_from(v).unwrap_or(u32::MAX);
        Ok(Render {
            path: path.to_path_buf(),
            full: [to_u32(display.size.0), to_u32(display.size.1)],
            origin: [position.0 as u32, position.1 as u32],
            size: [to_u32(header.layer_size.0), to_u32(header.layer_size.1)],
            channels: header
                .channels
                .list
                .iter()
                .map(|c| ChannelName {
                    name: c.name.to_string(),
                    half: c.sample_type == SampleType::F16,
                })
                .collect(),
            shot: Shot::settings_in_todays_form(&written).unwrap_or(written),
            shot_text: text,
            camera: header
                .own_attributes
                .world_to_camera
                .zip(header.own_attributes.world_to_normalized_device),
            bytes: meta.len(),
        })
    }

    /// [`Render::read_header`] and [`Render::pixels`]: a render read whole.
    pub fn read(path: &Path) -> Result<(Render, Vec<ExrChannel>), String> {
        let r = Render::read_header(path)?;
        let pixels = r.pixels()?;
        Ok((r, pixels))
    }

    /// The values of every channel of [`Render::channels`], in their order (halves widened
    /// to `f32`). The error names the file: cut, or no longer the render its header said
    /// (rewritten since).
    pub fn pixels(&self) -> Result<Vec<ExrChannel>, String> {
        use exr::prelude::*;
        let name = self.path.display().to_string();
        let image = read_flat(&self.path)
            .map_err(|e| format!("{name}: not a readable OpenEXR file: {e}"))?;
        let layer = image
            .layer_data
            .into_iter()
            .find(|l| shot_attribute(&l.attributes).is_some())
            .ok_or_else(|| not_plume(&name, "no plume/shot attribute"))?;
        let size = [layer.size.0, layer.size.1].map(|v| u32::try_from(v).unwrap_or(u32::MAX));
        let position = layer.attributes.layer_position;
        let channels: Vec<ExrChannel> = layer
            .channel_data
            .list
            .into_iter()
            .map(|c| {
                // Moved, not copied: a render's pixels are the most a merge holds at once.
                let (values, half) = match c.sample_data {
                    FlatSamples::F16(v) => (v.iter().map(|h| h.to_f32()).collect(), true),
                    FlatSamples::F32(v) => (v, false),
                    FlatSamples::U32(v) => (v.iter().map(|&u| u as f32).collect(), false),
                };
                ExrChannel::new(&c.name.to_string(), values, half)
            })
            .collect();
        let same = size == self.size
            && [position.0, position.1] == self.origin.map(|v| v as i32)
            && channels.len() == self.channels.len()
            && channels
                .iter()
                .zip(&self.channels)
                .all(|(c, h)| c.name == h.name && c.half == h.half);
        if !same {
            return Err(format!(
                "{name}: changed while it was read (its pixels are not the render its header \
                 was): read it again"
            ));
        }
        Ok(channels)
    }

    /// The data window `[x0, y0, x1, y1)` in the full frame.
    pub fn window(&self) -> [u32; 4] {
        let [x, y] = self.origin;
        [x, y, x + self.size[0], y + self.size[1]]
    }

    /// The render's seed (`render.seed`), as its shot gives it.
    pub fn seed(&self) -> Option<&toml::Value> {
        value_at(&self.shot, "render.seed")
    }
}

/// The values of the channel `name` among a render's `pixels` ([`Render::pixels`]).
pub fn channel<'p>(pixels: &'p [ExrChannel], name: &str) -> Option<&'p [f32]> {
    pixels
        .iter()
        .find(|c| c.name == name)
        .map(|c| c.values.as_slice())
}

/// What a render's samples channel says of its pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SampleCounts {
    /// The fewest and the most samples of a pixel.
    pub fewest: u32,
    pub most: u32,
    /// The pixels without any: those an interrupt left out ([`crate::resume`]).
    pub without: usize,
}

/// The [`SampleCounts`] of a render's `pixels` (`None` without a samples channel).
pub fn sample_counts(pixels: &[ExrChannel]) -> Option<SampleCounts> {
    let samples = channel(pixels, "samples")?;
    let (fewest, most) = spp_range(samples.iter().map(|&n| n as u32));
    Some(SampleCounts {
        fewest,
        most,
        without: samples.iter().filter(|&&n| n == 0.0).count(),
    })
}

/// The fewest and the most of pixels' sample counts (`(u32::MAX, 0)` for none).
pub fn spp_range(samples: impl IntoIterator<Item = u32>) -> (u32, u32) {
    samples
        .into_iter()
        .fold((u32::MAX, 0), |(lo, hi), n| (lo.min(n), hi.max(n)))
}

/// One render whose samples a render holds: a merged render's inputs, as the comment lines
/// of its `plume/shot` list them, or the render itself.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Part {
    pub path: String,
    /// `render.seed` as the shot writes it (`none` without one).
    pub seed: String,
    /// The pixels `[x0, y0, x1, y1)` it rendered.
    pub window: [u32; 4],
}

/// The first line of a merged render's `plume/shot`, before the count.
pub const MERGE_HEADER: &str = "# plume merge of ";

/// The comment line that ends the `plume/shot` of a progressive render an interrupt cut
/// short, before the signal's name (or of a checkpoint of one, [`CHECKPOINT`]): its settings are still the render's (the passes it
/// holds are whole), but it is not the render it was asked for, so `--skip-rendered`
/// renders it again.
pub const CUT_SHORT: &str = "# cut short by ";

/// What cuts short a progressive render's checkpoint ([`CUT_SHORT`]): its passes so far.
pub const CHECKPOINT: &str = "a checkpoint";

/// [`CUT_SHORT`]'s line for `signal` (or [`CHECKPOINT`]).
pub fn cut_short_line(signal: &str) -> String {
    format!("{CUT_SHORT}{signal}: the passes before it only\n")
}

impl Part {
    /// The comment line [`Render::parts`] reads back.
    pub fn line(&self) -> String {
        let [a, b, c, d] = self.window;
        format!(
            "#   {}: seed {}, pixels [{a}, {b}, {c}, {d})\n",
            self.path, self.seed
        )
    }

    /// A [`Part::line`] read back (`None` when it is not one).
    fn parse(line: &str) -> Option<Part> {
        let rest = line.strip_prefix("#   ")?;
        let (path, rest) = rest.rsplit_once(": seed ")?;
        let (seed, pixels) = rest.split_once(", pixels [")?;
        let numbers: Vec<u32> = pixels
            .strip_suffix(')')?
            .split(", ")
            .map(|v| v.parse().ok())
            .collect::<Option<_>>()?;
        let window: [u32; 4] = numbers.try_into().ok()?;
        Some(Part {
            path: path.to_string(),
            seed: seed.to_string(),
            window,
        })
    }
}

impl Render {
    /// The signal that cut this progressive render short ([`CUT_SHORT`]), or
    /// [`CHECKPOINT`], if one did.
    pub fn cut_short(&self) -> Option<&str> {
        self.shot_text
            .lines()
            .find_map(|l| l.strip_prefix(CUT_SHORT))
            .map(|rest| rest.split(':').next().unwrap_or(rest))
    }

    /// The seeds of the renders this one holds the samples of ([`Render::parts`]), each
    /// once, in the order listed: two or more for a merge of seeds, whose shot (the first
    /// input's) renders the first seed's samples alone.
    pub fn seeds(&self) -> Vec<String> {
        let mut seeds: Vec<String> = Vec::new();
        for p in self.parts() {
            if !seeds.contains(&p.seed) {
                seeds.push(p.seed);
            }
        }
        seeds
    }

    /// The renders this one holds the samples of: for a merged render the inputs its
    /// comment lines list (merges of merges list every render at the bottom), else itself.
    pub fn parts(&self) -> Vec<Part> {
        let mut lines = self.shot_text.lines();
        let listed: Option<Vec<Part>> = match lines.next() {
            Some(first) if first.starts_with(MERGE_HEADER) => lines
                .take_while(|l| l.starts_with("#   "))
                .map(Part::parse)
                .collect(),
            _ => None,
        };
        match listed {
            Some(parts) if !parts.is_empty() => parts,
            _ => vec![Part {
                path: self.path.display().to_string(),
                seed: self.seed().map_or("none".into(), |s| s.to_string()),
                window: self.window(),
            }],
        }
    }
}

/// The value at a dotted key of a shot.
pub fn value_at<'t>(table: &'t toml::Table, key: &str) -> Option<&'t toml::Value> {
    let (head, rest) = key.split_once('.').unwrap_or((key, ""));
    let v = table.get(head)?;
    match (rest, v) {
        ("", v) => Some(v),
        (rest, toml::Value::Table(t)) => value_at(t, rest),
        _ => None,
    }
}
