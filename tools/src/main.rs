//! `plume`: inspect, convert and render OpenVDB volume caches.
//!
//! Subcommands: `info` (what a cache holds), `convert` (frames → `.plume` assets), `stats`
//! (what an asset's structures cost), `render` (a shot file to EXR and PNG), `merge` (renders
//! of one shot into one EXR) and `bench` (measurements).

mod cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "plume",
    version,
    about = "Production volume toolkit: OpenVDB caches → Monte Carlo volume rendering"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the grids of VDB files, directories of frames or frame patterns (`fluid_data_####.vdb`).
    Info(cmd::info::Args),
    /// Convert VDB frames into `.plume` assets: channels, majorant structures, metadata.
    Convert(cmd::convert::Args),
    /// Render a shot file (TOML), or a volume alone, to EXR and a PNG preview.
    Render(cmd::render::Args),
    /// Merge renders of one shot into one EXR: crops that tile a frame, renders under other
    /// seeds (each pixel weighed by its samples).
    Merge(cmd::merge::Args),
    /// What an asset holds and what its majorant structures cost.
    Stats(cmd::stats::Args),
    /// Measure plume's building blocks.
    Bench(cmd::bench::Args),
}

fn main() -> ExitCode {
    // `plume info … | head` must end quietly when the reader goes away, as Unix tools do,
    // not panic on a failed print: restore the default SIGPIPE action Rust's runtime ignores.
    // SAFETY: called first thing in main, before any other thread exists; SIG_DFL is a valid
    // handler for SIGPIPE.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Info(args) => cmd::info::run(&args),
        Command::Convert(args) => cmd::convert::run(&args),
        Command::Stats(args) => cmd::stats::run(&args),
        Command::Render(args) => cmd::render::run(&args),
        Command::Merge(args) => cmd::merge::run(&args),
        Command::Bench(b) => cmd::bench::run(&b),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("plume: error: {e}");
            ExitCode::FAILURE
        }
    }
}
