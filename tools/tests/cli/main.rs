//! The `plume` command as users run it, one test binary for every subcommand. Cargo builds
//! the binary these tests run (`CARGO_BIN_EXE_plume`) with the suite's own features, so no
//! test starts a build of its own.

mod bench;
mod convert;
mod info;
mod merge;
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

/// [`plume`] under an address-space limit of `kb` KiB (`ulimit -v`, as Grid Engine's
/// `h_vmem` sets it): every allocation past it fails. Two threads, as in CI: each thread's
/// stack and malloc arena count against the limit, so a many-core machine would start
/// closer to it.
pub fn plume_under_ulimit_v(kb: u64, args: &[&str]) -> Output {
    Command::new("sh")
        .env("RAYON_NUM_THREADS", "2")
        .arg("-c")
        .arg(format!("ulimit -v {kb} && exec \"$0\" \"$@\""))
        .arg(PLUME)
        .args(args)
        .current_dir(plume_tests::root())
        .output()
        .expect("run plume under sh")
}

/// `plume convert input -o out extra...`.
pub fn convert_file(input: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "convert",
        input.to_str().expect("utf-8"),
        "-o",
        out.to_str().expect("utf-8"),
    ];
    args.extend_from_slice(extra);
    plume(&args)
}

/// A fresh scratch folder for one test, removed when it passes.
pub fn tmp(name: &str) -> plume_tests::Scratch {
    plume_tests::Scratch::new(&format!("cli-{name}"))
}

/// Waits until process `pid` catches SIGINT and SIGTERM (its `/proc` status's `SigCgt`
/// mask), so that a signal sent next meets plume's handlers, not the default action.
pub fn wait_until_catching(pid: u32) {
    let want = (1u64 << (libc::SIGINT - 1)) | (1u64 << (libc::SIGTERM - 1));
    for _ in 0..6000 {
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
        let caught = status
            .lines()
            .find_map(|l| l.strip_prefix("SigCgt:"))
            .and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
            .unwrap_or(0);
        if caught & want == want {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    panic!("plume {pid} never caught SIGINT and SIGTERM");
}

/// A run's stdout and stderr as text.
pub fn streams(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `plume ARGS` started, interrupted by `signal` once it catches it, and waited for.
pub fn interrupted(args: &[&str], signal: i32) -> std::process::Output {
    interrupted_after(args, signal, std::time::Duration::ZERO)
}

/// `plume ARGS` started, interrupted by `signal` `after` it catches it (for the signal to
/// land after a small frame's load, while it renders), and waited for.
pub fn interrupted_after(
    args: &[&str],
    signal: i32,
    after: std::time::Duration,
) -> std::process::Output {
    let child = std::process::Command::new(PLUME)
        .args(args)
        .current_dir(plume_tests::root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start plume");
    wait_until_catching(child.id());
    std::thread::sleep(after);
    // SAFETY: kill(2) on the child's pid, which it keeps until waited for below.
    let sent = unsafe { libc::kill(child.id() as libc::pid_t, signal) };
    assert_eq!(sent, 0, "kill");
    child.wait_with_output().expect("wait for plume")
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
