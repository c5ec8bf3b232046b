//! The `plume` command as users run it, one test binary for every subcommand. Cargo builds
//! the binary these tests run (`CARGO_BIN_EXE_plume`) with the suite's own features, so no
//! test starts a build of its own.

mod bench;
mod convert;
mod info;
mod render;

use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Output};

/// The `plume` binary under test.
pub const PLUME: &str = env!("CARGO_BIN_EXE_plume");

/// Runs `plume` with `args` from the workspace root (shot files name `data/…` relative to it).
pub fn plume(args: &[&str]) -> Output {
    Command::new(PLUME)
        .args(args)
        .current_dir(plume_tests::root())
        .output()
        .expect("run plume")
}

/// A fresh scratch folder for one test, removed when it passes.
pub fn tmp(name: &str) -> plume_tests::Scratch {
    plume_tests::Scratch::new(&format!("cli-{name}"))
}

/// An EXR read back through the `exr` crate: every channel by name, rows top to bottom.
pub struct Exr {
    pub width: usize,
    pub height: usize,
    pub channels: HashMap<String, Vec<f32>>,
}

impl Exr {
    /// The pixel at (`x`, `y`) as R, G, B, A (A is 1 when the file has no alpha).
    pub fn rgba(&self, x: usize, y: usize) -> [f32; 4] {
        let i = y * self.width + x;
        ["R", "G", "B", "A"].map(|c| self.channels.get(c).map_or(1.0, |v| v[i]))
    }
}

/// Reads the first layer of the EXR at `path`.
pub fn read_exr(path: &Path) -> Exr {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    let size = image.layer_data.size;
    Exr {
        width: size.width(),
        height: size.height(),
        channels: image
            .layer_data
            .channel_data
            .list
            .iter()
            .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
            .collect(),
    }
}
