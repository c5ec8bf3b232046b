//! `plume merge`: renders of one shot (crops that tile a frame, renders under other seeds)
//! into one EXR, each pixel weighed by its samples (plume_cli::merge).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use rayon::prelude::*;

use super::CmdError;
use plume_cli::inputs::absolute;
use plume_cli::merge::{plan, Plan, Render};

#[derive(clap::Args)]
pub struct Args {
    /// The EXRs `plume render` wrote: crops of one frame, renders of it under other seeds,
    /// or both. Every pixel of the box around their data windows must be in one of them.
    /// Deep images (`output.deep`) merge with deep images: crops that tile a frame.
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
    // Deep images (a render's output.deep) merge with deep images only.
    let (deep, flat): (Vec<&PathBuf>, Vec<&PathBuf>) = a
        .inputs
        .iter()
        .partition(|p| plume_cli::rendered::is_deep(p));
    if let (Some(d), Some(f)) = (deep.first(), flat.first()) {
        return Err(format!(
            "{} is a deep image and {} is not: merge the deep images apart from the flat \
             EXRs (a pattern such as tile_*.exr takes tile_0_deep.exr too)",
            d.display(),
            f.display()
        )
        .into());
    }
    if !deep.is_empty() {
        return merge_deep(a, t);
    }
    let headers = a
        .inputs
        .par_iter()
        .map(|p| Render::read_header(p))
        .collect::<Result<Vec<_>, String>>()?;
    let plan = plan(&headers)?;
    check_memory(&plan, &headers, a.png.is_some())?;
    let bar = plume_cli::progress::bar(headers.len() as u64, "merge");
    let merged = plan.merge(|r| {
        let pixels = r.pixels();
        bar.inc(1);
        pixels
    })?;
    bar.finish_and_clear();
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
        headers.len(),
        if headers.len() == 1 { "" } else { "s" },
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

/// `plume merge` of deep images: crops that tile a frame, joined sample for sample
/// ([`Plan::merge_deep`]), written as `plume render` writes a deep image.
fn merge_deep(a: &Args, t: Instant) -> Result<ExitCode, CmdError> {
    if let Some(png) = &a.png {
        return Err(format!(
            "--png {}: a deep merge writes no preview (merge the flat EXRs for one)",
            png.display()
        )
        .into());
    }
    let headers = a
        .inputs
        .par_iter()
        .map(|p| Render::read_deep_header(p))
        .collect::<Result<Vec<_>, String>>()?;
    let merged =
        plan(&headers)?.merge_deep(|r| oiio_sys::read_deep(&r.path).map_err(|e| e.to_string()))?;
    plume_cli::deep_image::write_deep_image(
        &a.output,
        &merged.image,
        Some(&merged.settings),
        merged.camera,
    )
    .map_err(|e| format!("{}: cannot write the deep image: {e}", a.output.display()))?;
    let im = &merged.image;
    let samples: u64 = im.counts.iter().map(|&n| u64::from(n)).sum();
    println!(
        "merged {} deep image{} into {}x{} ({} samples) in {:.2} s → {}",
        headers.len(),
        if headers.len() == 1 { "" } else { "s" },
        im.full[0],
        im.full[1],
        samples,
        t.elapsed().as_secs_f64(),
        a.output.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Refuses a merge too large for the memory this process may still take
/// ([`Plan::bytes`]): the error says how much it needs, and how to merge in less (crops
/// apart, whose merges then share no pixels).
fn check_memory(plan: &Plan, inputs: &[Render], png: bool) -> Result<(), CmdError> {
    let need = plan.bytes(png);
    let Some(free) = plume_cli::memory::short_of(need) else {
        return Ok(());
    };
    Err(format!(
        "merging {} renders needs about {} and {} leaves {}: merge on a machine with more \
         memory, or render the frame in crops (--crop), merge each crop's renders apart, \
         then the crops (which share no pixels, so their merge keeps no sums)",
        inputs.len(),
        plume_cli::memory::shown(need),
        free.source,
        plume_cli::memory::shown(free.bytes),
    )
    .into())
}
