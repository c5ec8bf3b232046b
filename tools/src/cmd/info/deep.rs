//! `plume info DEEP.exr`: what a deep image plume wrote (`output.deep`) holds — its frame,
//! its samples and the camera depths they span, read through OpenImageIO
//! (`oiio_sys::read_deep`), and the shot it was rendered with.

use std::path::PathBuf;

use serde::Serialize;

/// One deep image, as `--json` prints it.
#[derive(Serialize)]
pub(super) struct DeepJson {
    path: String,
    bytes: u64,
    width: u32,
    height: u32,
    /// The data window `[x0, y0, x1, y1)`, from the top left.
    window: [u32; 4],
    /// Samples over all pixels, and the most in one pixel.
    samples: u64,
    samples_max: u32,
    /// The camera depths the samples span (`Z` of the first, `ZBack` of the last); null
    /// when there are none.
    z_min: Option<f32>,
    z_max: Option<f32>,
    /// The channels, and those stored as 16-bit half floats (`output.half`).
    channels: Vec<String>,
    half: Vec<String>,
    /// The `plume/shot` text the file holds.
    shot: String,
}

/// The deep image at `path`, read whole; the error names the file.
pub(super) fn read(path: &PathBuf) -> Result<DeepJson, String> {
    let name = path.display().to_string();
    let shot = plume_cli::rendered::shot_text(path)?;
    let bytes = std::fs::metadata(path).map_or(0, |m| m.len());
    let image = oiio_sys::read_deep(path).map_err(|e| e.to_string())?;
    let (z, zb) = match (image.channel("Z"), image.channel("ZBack")) {
        (Some(z), Some(zb)) => (z, zb),
        _ => return Err(format!("{name}: a deep image without Z and ZBack channels")),
    };
    let ch = image.channels.len();
    let (mut z_min, mut z_max) = (None::<f32>, None::<f32>);
    for s in image.values.chunks_exact(ch) {
        z_min = Some(z_min.map_or(s[z], |m| m.min(s[z])));
        z_max = Some(z_max.map_or(s[zb], |m| m.max(s[zb])));
    }
    let [x0, y0] = image.origin;
    let [x1, y1] = [x0 + image.width, y0 + image.height];
    let [width, height] = image.full;
    Ok(DeepJson {
        path: name,
        bytes,
        width,
        height,
        window: [x0, y0, x1, y1],
        samples: image.counts.iter().map(|&n| u64::from(n)).sum(),
        samples_max: image.counts.iter().copied().max().unwrap_or(0),
        z_min,
        z_max,
        half: image
            .channels
            .iter()
            .zip(&image.half)
            .filter(|(_, &h)| h)
            .map(|(c, _)| c.clone())
            .collect(),
        channels: image.channels,
        shot,
    })
}

/// The deep image's lines.
pub(super) fn print(d: &DeepJson, metadata: bool) {
    println!(
        "{}  (a plume deep image, {} bytes)",
        d.path,
        super::thousands(d.bytes)
    );
    let [x0, y0, x1, y1] = d.window;
    let pixels = u64::from(x1 - x0) * u64::from(y1 - y0);
    let window = if d.window == [0, 0, d.width, d.height] {
        String::new()
    } else {
        format!(", pixels [{x0}, {y0}, {x1}, {y1}) of it")
    };
    let depths = match (d.z_min, d.z_max) {
        (Some(a), Some(b)) => format!(", camera depth {a:.4}–{b:.4}"),
        _ => String::new(),
    };
    println!(
        "  {}x{}{window}: {} samples ({:.1} a pixel, at most {}){depths}",
        d.width,
        d.height,
        super::thousands(d.samples),
        d.samples as f64 / pixels.max(1) as f64,
        d.samples_max
    );
    println!(
        "  channels {}{}",
        d.channels.join(" "),
        if d.half.is_empty() {
            String::new()
        } else {
            format!(" (half floats: {})", d.half.join(" "))
        }
    );
    if metadata {
        println!("  its settings:");
        for line in d.shot.lines() {
            println!("    {line}");
        }
    }
}
