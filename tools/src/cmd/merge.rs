//! `plume merge`: renders of one shot (crops that tile a frame, renders under other seeds)
//! into one EXR, each pixel weighed by its samples (plume_cli::merge).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use rayon::prelude::*;

use super::CmdError;
use plume_cli::inputs::absolute;
use plume_cli::merge::{merge, Render};

#[derive(clap::Args)]
pub struct Args {
    /// The EXRs `plume render` wrote: crops of one frame, renders of it under other seeds,
    /// or both. Every pixel of the box around their data windows must be in one of them.
    #[arg(required = true, value_name = "IN.exr")]
    pub inputs: Vec<PathBuf>,
    /// The merged EXR (not one of the inputs).
    #[arg(short = 'o', long = "output", value_name = "OUT.exr")]
    pub output: PathBuf,
    /// A PNG preview of the merged render (sRGB, with the shot's exposure).
    #[arg(long, value_name = "OUT.png")]
    pub png: Option<PathBuf>,
}

pub fn run(a: &Args) -> Result<ExitCode, CmdError> {
    let t = Instant::now();
    let outputs =
        std::iter::once((&a.output, "-o", "exr")).chain(a.png.iter().map(|p| (p, "--png", "png")));
    for (path, flag, ext) in outputs {
        if a.inputs.iter().any(|i| absolute(i) == absolute(path)) {
            return Err(format!(
                "{flag} {}: is one of the inputs, which merging into it would lose",
                path.display()
            )
            .into());
        }
        if let Some(named) = super::args::other_image_format(path, ext) {
            return Err(format!(
                "{flag} {}: plume writes {} there, but the name ends in .{named}",
                path.display(),
                if ext == "exr" { "an EXR" } else { "a PNG" },
            )
            .into());
        }
        volume_core::replace::check_writable(path).map_err(|e| {
            format!(
                "{flag} {}: cannot be written ({e}), so nothing was merged",
                path.display()
            )
        })?;
    }
    check_memory(&a.inputs)?;
    let bar = plume_cli::progress::bar(a.inputs.len() as u64, "read");
    let renders = a
        .inputs
        .par_iter()
        .map(|p| {
            let r = Render::read(p);
            bar.inc(1);
            r
        })
        .collect::<Result<Vec<_>, String>>()?;
    bar.finish_and_clear();
    let merged = merge(&renders)?;
    for w in &merged.warnings {
        eprintln!("plume: warning: {w}");
    }
    let preview = a.png.as_ref().map(|_| merged.preview()).transpose()?;
    let (size, origin, full) = (merged.layer.size, merged.layer.origin, merged.layer.full);
    merged.layer.write(&a.output)?;
    if let (Some(png), Some(film)) = (&a.png, preview) {
        film.write_png(png, merged.exposure)?;
    }
    let (lo, hi) = merged.spp;
    let spp = if lo == hi {
        format!("{lo}")
    } else {
        format!("{lo}–{hi}")
    };
    let window = if size == full {
        String::new()
    } else {
        let [x0, y0] = origin;
        format!(
            " (window {x0},{y0}–{},{}: {}x{})",
            x0 + size[0],
            y0 + size[1],
            size[0],
            size[1]
        )
    };
    println!(
        "merged {} render{} under {} seed{} into {}x{}{window} at {spp} spp in {:.2} s → {}{}",
        renders.len(),
        if renders.len() == 1 { "" } else { "s" },
        merged.seeds,
        if merged.seeds == 1 { "" } else { "s" },
        full[0],
        full[1],
        t.elapsed().as_secs_f64(),
        a.output.display(),
        a.png
            .as_ref()
            .map_or(String::new(), |p| format!(", {}", p.display()))
    );
    Ok(ExitCode::SUCCESS)
}

/// Refuses a merge too large for the memory this process may still take, from the inputs'
/// headers (an input whose header does not read is left to its read, which says why): the
/// error says how much it needs and how many inputs a merge could take at a time (a merged
/// render merges again).
fn check_memory(inputs: &[PathBuf]) -> Result<(), CmdError> {
    let sizes: Vec<(u64, u64)> = inputs
        .iter()
        .filter_map(|p| plume_cli::rendered::decoded_bytes(p))
        .collect();
    let (read, frames): (Vec<u64>, Vec<u64>) = sizes.into_iter().unzip();
    let frame = frames.into_iter().max().unwrap_or(0);
    let need = plume_cli::merge::bytes_to_merge(&read, frame);
    let Some(free) = plume_cli::memory::short_of(need) else {
        return Ok(());
    };
    let fit = plume_cli::merge::inputs_that_fit(&read, frame, free.bytes);
    let how = if fit >= 2 {
        format!(
            "merge about {fit} at a time (plume merge A.exr B.exr -o AB.exr), then the merges \
             (a merged render merges again)"
        )
    } else {
        "not even two of its renders fit: merge on a machine with more memory, or render the \
         frame in crops (--crop) and merge each crop's renders apart, then the crops"
            .into()
    };
    Err(format!(
        "merging {} renders needs about {} and {} leaves {}: {how}",
        inputs.len(),
        plume_cli::memory::shown(need),
        free.source,
        plume_cli::memory::shown(free.bytes),
    )
    .into())
}
