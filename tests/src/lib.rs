//! Helpers of the workspace-level integration tests (here and the CLI's in `tools/tests`):
//! where the workspace and its shipped data are, and scratch folders that clean up after
//! themselves.

use std::ops::Deref;
use std::path::{Path, PathBuf};

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The project's `data/` folder.
pub fn data() -> PathBuf {
    root().join("data")
}

/// Every `.vdb` file in `data/`, sorted.
pub fn shipped_vdb_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for dir in std::fs::read_dir(data()).expect("data/ exists").flatten() {
        if dir.path().is_dir() {
            for f in std::fs::read_dir(dir.path()).expect("readable").flatten() {
                if f.path().extension().is_some_and(|e| e == "vdb") {
                    files.push(f.path());
                }
            }
        }
    }
    files.sort();
    files
}

/// Writes an OpenVDB file of no Mantaflow origin at `path`: one 8³ leaf at the origin, every
/// voxel active at density 1, in a fog grid `density` of voxel size 0.1, without the
/// metadata Mantaflow puts on its grids.
pub fn write_foreign_vdb(path: &Path) {
    let mut block = vdb_sys::LeafBlock::<f32>::empty([0, 0, 0]);
    for n in 0..512 {
        block.values[n] = 1.0;
        block.set_active(n, true);
    }
    let mut w = vdb_sys::Writer::new(path).expect("writer");
    w.add_grid(&vdb_sys::GridSpec::fog("density", 0.1), 0.0, &[block], &[])
        .expect("grid");
    w.write().expect("write");
}

/// Writes a Radiance RGBE (`.hdr`) image of `rgb(x, y)` at `path`, rows from the top, in
/// flat scanlines (no run-length encoding; Ward's format allows both), and returns the
/// values it stores: each pixel's three 8-bit mantissas under the exponent of its largest
/// component, `m · 2^(e − 136)`. An image writer independent of every reader under test.
pub fn write_radiance_hdr(
    path: &Path,
    width: usize,
    height: usize,
    rgb: impl Fn(usize, usize) -> [f32; 3],
) -> Vec<[f32; 3]> {
    let mut bytes =
        format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {height} +X {width}\n").into_bytes();
    let mut stored = Vec::with_capacity(width * height);
    for y in 0..height {
        for x in 0..width {
            let c = rgb(x, y);
            let top = c[0].max(c[1]).max(c[2]);
            if top < 1e-32 {
                bytes.extend_from_slice(&[0, 0, 0, 0]);
                stored.push([0.0; 3]);
                continue;
            }
            // top = f · 2^e with f in [0.5, 1): mantissas c · 256 / 2^e.
            let e = top.log2().floor() as i32 + 1;
            let unit = 2f32.powi(e - 8);
            let m = c.map(|v| (v / unit).floor().clamp(0.0, 255.0) as u8);
            bytes.extend_from_slice(&[m[0], m[1], m[2], (e + 128) as u8]);
            stored.push(m.map(|v| f32::from(v) * unit));
        }
    }
    std::fs::write(path, bytes).expect("write the .hdr");
    stored
}

/// Writes an 8-bit RGB PNG of the codes `rgb(x, y)` at `path`, rows from the top, with the
/// `png` crate (no colour chunk, so readers take it as sRGB).
pub fn write_png_rgb8(
    path: &Path,
    width: usize,
    height: usize,
    rgb: impl Fn(usize, usize) -> [u8; 3],
) {
    let file = std::fs::File::create(path).expect("create the PNG");
    let mut e = png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    let rgb = &rgb;
    let data: Vec<u8> = (0..height)
        .flat_map(|y| (0..width).flat_map(move |x| rgb(x, y)))
        .collect();
    e.write_header()
        .expect("PNG header")
        .write_image_data(&data)
        .expect("PNG pixels");
}

/// A channel's name and its value at pixel `(x, y)`.
pub type ExrChannel<'a> = (&'a str, &'a dyn Fn(usize, usize) -> f32);

/// Writes an OpenEXR file at `path` of `width × height` pixels with float channels
/// `(name, value(x, y))`, rows from the top (a CG plate's passes: `ViewLayer.Depth.Z`, …).
pub fn write_exr_channels(path: &Path, width: usize, height: usize, channels: &[ExrChannel<'_>]) {
    use exr::prelude::*;
    let list: Vec<AnyChannel<FlatSamples>> = channels
        .iter()
        .map(|(name, value)| {
            let v = (0..width * height).map(|i| value(i % width, i / width));
            AnyChannel::new(*name, FlatSamples::F32(v.collect()))
        })
        .collect();
    let layer = Layer::new(
        (width, height),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list.into()),
    );
    Image::from_layer(layer)
        .write()
        .to_file(path)
        .expect("write the EXR");
}

/// A scratch folder for one test, `plume-{name}-{pid}` under the system's temporary folder:
/// emptied when made, removed when the test passes, and kept when it fails (its path on
/// stderr) so that what the test wrote can be read. It derefs to its path.
pub struct Scratch(PathBuf);

impl Scratch {
    /// Makes the empty folder (panics, failing the test, when it cannot).
    pub fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("plume-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("scratch folder");
        Scratch(d)
    }
}

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept the failed test's files in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Scratch;

    /// Removed after a passing test, kept after a failing one.
    #[test]
    fn scratch_is_removed_unless_the_test_fails() {
        let s = Scratch::new("scratch-self-test-failed");
        std::fs::write(s.join("f"), b"x").expect("write");
        let kept = s.to_path_buf();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
            let _s = s;
            panic!("a failing test (expected: the scratch self-test)");
        }));
        assert!(r.is_err());
        assert!(kept.join("f").is_file(), "{}", kept.display());
        std::fs::remove_dir_all(&kept).expect("clean up");
        let s = Scratch::new("scratch-self-test-passed");
        std::fs::write(s.join("f"), b"x").expect("write");
        let p = s.to_path_buf();
        drop(s);
        assert!(!p.exists());
    }
}
