//! `plume render SHOT.toml`: render a volume to EXR (+ PNG preview) with a summary line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use super::CmdError;
use plume_cli::shot::Shot;

mod motion;
mod quick_look;
mod scene;
mod volumes;

pub use motion::{advect_settings, motion_scale, neighbour_volumes};
use quick_look::quick_look;
pub use scene::{render_film, render_film_rows, render_film_with, Rendered, Rows};
pub use volumes::{frame_settings, resolved_kinds};

#[derive(clap::Args)]
pub struct Args {
    /// The shot file (TOML), or a render plume wrote (an EXR: the shot it carries, which
    /// then needs -o); or a `.vdb` frame or `.plume` asset alone, for a quick look
    /// (an extinction from its peak density, fire if it has flames, a camera framing it;
    /// change camera.width and camera.height together, as the framing keeps their aspect).
    pub shot: PathBuf,
    /// The EXR to write (overrides the shot's output.exr); a shot with a PNG preview then
    /// writes it beside the EXR, with the same name ending in .png.
    #[arg(short = 'o', long = "output", value_name = "OUT.exr")]
    pub output: Option<PathBuf>,
    /// The PNG preview to write (overrides the shot's output.png, and the PNG beside the
    /// EXR that `-o` implies).
    #[arg(long, value_name = "OUT.png")]
    pub png: Option<PathBuf>,
    /// Samples per pixel (overrides the shot's).
    #[arg(long, conflicts_with = "time_limit", value_parser = crate::cmd::args::count::<u32>)]
    pub spp: Option<u32>,
    /// Render progressively for about this many seconds (passes of the shot's spp, at least
    /// one), then write what it has.
    #[arg(long, value_name = "S", value_parser = crate::cmd::args::positive::<f64>)]
    pub time_limit: Option<f64>,
    /// The random seed (overrides the shot's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: one per core).
    #[arg(long, value_parser = crate::cmd::args::count::<usize>)]
    pub threads: Option<usize>,
    /// Writes the render's figures as JSON: seconds, paths, paths_per_second,
    /// density_lookups_per_path, null_collisions_per_path, ….
    #[arg(long, value_name = "FILE")]
    pub stats_json: Option<PathBuf>,
    /// Majorant structure (overrides the shot's): global, supervoxel or kdtree.
    #[arg(long, value_parser = ["global", "supervoxel", "kdtree"])]
    pub structure: Option<String>,
    /// Scale the film by F (0.25: a quarter of the width and height, Blender's resolution
    /// 25%): the same view at another size, crops scaled alike, the shot file unchanged.
    #[arg(long, value_name = "F", value_parser = crate::cmd::args::positive::<f64>)]
    pub resolution_scale: Option<f64>,
    /// Render only the pixels `[X0, Y0, X1, Y1)` from the top left (as `--set
    /// camera.crop=[X0,Y0,X1,Y1]`): the EXR's data window inside the full display window.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = crop_override)]
    pub crop: Option<plume_cli::overrides::Override>,
    /// Render a frame range `A-B` (or one frame `A`) of a sequence: the shot's volume file
    /// and outputs then carry a `####` that becomes each frame number.
    #[arg(long, value_name = "A-B")]
    pub frames: Option<String>,
    /// Overrides one of the shot's settings, by its dotted key: `--set render.spectral=hero
    /// --set camera.width=640 --set light.0.intensity=2`. The value is TOML (`64`, `0.5`,
    /// `[0, 1, 2]`, `"text"`) or else taken as text; repeatable, applied in order before the
    /// shot's checks (and before --spp, --seed and the other flags).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = plume_cli::overrides::Override::parse)]
    pub set: Vec<plume_cli::overrides::Override>,
    /// Skip a frame whose outputs already hold this render: its EXR reads whole and its
    /// plume/shot is this frame's settings as they are now (the same shot, seed and
    /// samples), and its PNG and --stats-json exist. A frame whose shot changed renders
    /// again. A render of a fixed sample count that an interrupt cut short is finished: the
    /// pixels it holds are kept and only the rest rendered, to the EXR an uninterrupted
    /// render writes. For a farm's retried or preempted job, or a sequence resumed after an
    /// interrupt.
    #[arg(long)]
    pub skip_rendered: bool,
    /// Write the outputs every S seconds while the render runs: a render of a fixed sample
    /// count with the rows done so far (the others at 0 samples), which --skip-rendered
    /// finishes; a progressive one with its passes so far (whole, with fewer samples),
    /// which --skip-rendered renders again. A render killed outright (SIGKILL, a crash, a
    /// lost node) leaves the last of them.
    #[arg(long, value_name = "S", value_parser = crate::cmd::args::positive::<f64>)]
    pub checkpoint: Option<f64>,
    /// Check the shot, or each frame of --frames, as a render would, and render nothing:
    /// its settings, its volumes read and their structures built, its outputs writable,
    /// its film's memory. Prints what each would render (with --skip-rendered, what is
    /// left of it); the exit status says whether all are ready. A farm's pre-flight.
    #[arg(long)]
    pub check: bool,
    /// With --check: print one JSON document in place of the lines, for a farm's submitter:
    /// `{"ready", "frames": [{"frame", "exr", "status" (ready, already rendered or error),
    /// "error", "volumes", "structure", "load_seconds", "width", "height", "crop", "spp",
    /// "time_limit", "film_bytes", "pixels", "pixels_left"}]}`.
    #[arg(long, requires = "check")]
    pub json: bool,
}

pub fn run(a: &Args) -> Result<ExitCode, CmdError> {
    let mut checked = Vec::new();
    let run = |checked: &mut Vec<_>| match a.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| format!("--threads {n}: {e}").into())
            .and_then(|pool| pool.install(|| run_shots(a, checked))),
        None => run_shots(a, checked),
    };
    let done = run(&mut checked);
    if !a.json {
        return done;
    }
    // --check --json: the document, whatever happened; an error before any frame (a bad
    // shot, a bad --frames) is one entry without a frame, and on stderr as always.
    let code = match done {
        Ok(code) => code,
        Err(e) => {
            eprintln!("plume: error: {e}");
            checked.push(serde_json::json!({
                "frame": null,
                "status": "error",
                "error": e.to_string(),
            }));
            ExitCode::FAILURE
        }
    };
    let ready = code == ExitCode::SUCCESS;
    let doc = serde_json::json!({ "ready": ready, "frames": checked });
    println!("{doc:#}");
    Ok(code)
}

/// One frame's entry in `--check --json`: which frame, its EXR, what the check found.
fn checked_entry(frame: Option<u64>, shot: &Shot, status: &str) -> serde_json::Value {
    serde_json::json!({
        "frame": frame,
        "exr": shot.output.exr.display().to_string(),
        "status": status,
        "error": null,
    })
}

/// `--crop X0,Y0,X1,Y1` as the override `camera.crop=[X0,Y0,X1,Y1]`.
fn crop_override(arg: &str) -> Result<plume_cli::overrides::Override, String> {
    let n: Vec<&str> = arg.split(',').map(str::trim).collect();
    if n.len() != 4 || n.iter().any(|v| v.parse::<u32>().is_err()) {
        return Err(format!("{arg}: expected four pixel numbers X0,Y0,X1,Y1"));
    }
    plume_cli::overrides::Override::parse(&format!("camera.crop=[{}]", n.join(",")))
}

/// The image format a render writes to an output: its extension and its name in messages.
type Format = (&'static str, &'static str);

/// The files a render writes, each with what named it (the flag when given, else the
/// shot's key) and the image format written there (none for the figures).
fn outputs<'s>(
    a: &Args,
    shot: &'s Shot,
    stats_json: Option<&'s Path>,
) -> Vec<(&'s Path, &'static str, Option<Format>)> {
    let by = |flag: bool, flag_name, key| if flag { flag_name } else { key };
    let mut files = vec![(
        shot.output.exr.as_path(),
        by(a.output.is_some(), "-o", "output.exr"),
        Some(("exr", "an EXR")),
    )];
    if let Some(png) = &shot.output.png {
        files.push((
            png.as_path(),
            by(a.png.is_some(), "--png", "output.png"),
            Some(("png", "a PNG")),
        ));
    }
    if let Some(deep) = &shot.output.deep {
        files.push((deep.as_path(), "output.deep", Some(("exr", "an EXR"))));
    }
    if let Some(json) = stats_json {
        files.push((json, "--stats-json", None));
    }
    files
}

/// Refuses, before anything renders, an output that is the file rendered from (a render
/// whose shot renders again, by default to its own name), and one whose name says another
/// image format than the one written to it (an EXR in `beauty.png`, a PNG preview in
/// `beauty.exr`). With `--skip-rendered` the EXR may be the render rendered from, which
/// then is finished in place, or refused when it is not this render's
/// ([`finishes_in_place`]).
fn check_image_names(shot: &Shot, a: &Args) -> Result<(), CmdError> {
    let source = plume_cli::inputs::absolute(&a.shot);
    for (path, by, _) in outputs(a, shot, a.stats_json.as_deref()) {
        let in_place = a.skip_rendered && path == shot.output.exr.as_path();
        if plume_cli::inputs::absolute(path) == source && !in_place {
            // A render's shot names no outputs, so its EXR defaults to the render itself.
            let hint = if by == "output.exr" {
                " (give -o OUT.exr to write elsewhere)"
            } else {
                ""
            };
            return Err(format!(
                "{}: {by} {}: is the file rendered from, which the render would write over{hint}",
                a.shot.display(),
                path.display(),
            )
            .into());
        }
    }
    for (path, by, format) in outputs(a, shot, None) {
        let Some((want, written)) = format else {
            continue;
        };
        if let Some(ext) = crate::cmd::args::other_image_format(path, want) {
            return Err(format!(
                "{}: {by} {}: plume writes {written} there, but the name ends in .{ext}",
                a.shot.display(),
                path.display(),
            )
            .into());
        }
    }
    Ok(())
}

/// Warns when the shot rendered from is a merge of renders under several seeds: its shot is
/// the first input's, so what renders is that seed's samples alone, not the merge.
fn warn_of_merged_seeds(a: &Args, shot: &Shot) {
    // Asked for samples of its own (--seed, --spp, --time-limit), it is a new render.
    let own = a.seed.is_some() || a.spp.is_some() || a.time_limit.is_some();
    if own || !plume_cli::rendered::is_openexr_file(&a.shot) {
        return;
    }
    let Ok(r) = plume_cli::rendered::Render::read_header(&a.shot) else {
        return;
    };
    let seeds = r.seeds();
    if seeds.len() >= 2 {
        eprintln!(
            "plume: warning: {} merges renders under {} seeds ({}): its shot is the first's, \
             so this renders seed {} at {} spp alone, not the merge (--spp N renders N \
             samples under one seed)",
            a.shot.display(),
            seeds.len(),
            seeds.join(", "),
            shot.render.seed,
            shot.render.spp
        );
    }
}

/// Refuses a film too large for the memory this process may still take
/// ([`plume_cli::memory::free`]), before the render, which would otherwise end in an
/// allocation failure: the error says how much it needs and what crops would do.
fn check_memory(
    a: &Args,
    shot: &Shot,
    kept: Option<&plume_cli::resume::Kept>,
) -> Result<(), CmdError> {
    let need = shot.flat_film_bytes() + kept.map_or(0, plume_cli::resume::Kept::bytes);
    check_film_memory(&a.shot, shot, need)
}

/// Refuses a film of `need` bytes that the memory left would not hold, with how many
/// crops would: before the volumes are read (the flat film), and once they are (with the
/// deep slabs they can fill, [`scene::check_scene`]).
fn check_film_memory(shot_path: &Path, shot: &Shot, need: u64) -> Result<(), CmdError> {
    let [x0, y0, x1, y1] = shot.render_window();
    let Some(free) = plume_cli::memory::short_of(need) else {
        return Ok(());
    };
    // Crops of half what is free, so that the volume and the rest keep room.
    let crops = need.div_ceil((free.bytes / 2).max(1)).max(2);
    let deep = match shot.deep_slabs() {
        0 => String::new(),
        n => format!(" (with its deep image's {n} slabs where the volumes are)"),
    };
    Err(format!(
        "{}: the {}x{} film needs about {}{deep} and {} leaves {}: render it in about \
         {crops} crops (--crop X0,Y0,X1,Y1), on several machines or one after another, and \
         join them with plume merge",
        shot_path.display(),
        x1 - x0,
        y1 - y0,
        plume_cli::memory::shown(need),
        free.source,
        plume_cli::memory::shown(free.bytes),
    )
    .into())
}

/// Refuses an output that cannot be written (its folder cannot be made, a folder in its
/// place, no permission) before the render, which would otherwise run to the end and then
/// have nowhere to go ([`volume_core::replace::check_writable`]: no output is touched).
fn check_writable(a: &Args, shot: &Shot, stats_json: Option<&Path>) -> Result<(), CmdError> {
    for (path, by, _) in outputs(a, shot, stats_json) {
        volume_core::replace::check_writable(path).map_err(|e| {
            format!(
                "{}: {by} {}: cannot be written ({e}), so nothing was rendered",
                a.shot.display(),
                path.display()
            )
        })?;
    }
    Ok(())
}

/// Renders (or checks) the shot or each frame of `--frames`; under `--check --json` each
/// frame's entry goes into `checked` instead of a line.
fn run_shots(a: &Args, checked: &mut Vec<serde_json::Value>) -> Result<ExitCode, CmdError> {
    let sets: Vec<_> = a.set.iter().chain(&a.crop).cloned().collect();
    let mut shot = match quick_look(&a.shot, a.frames.as_deref(), &sets)? {
        Some(shot) => shot,
        None => Shot::load_with(&a.shot, &sets)?,
    };
    if let Some(spp) = a.spp {
        shot.render.spp = spp;
    }
    if let Some(seed) = a.seed {
        shot.render.seed = seed;
    }
    if let Some(t) = a.time_limit {
        shot.render.time_limit = Some(t);
    } else if a.spp.is_some() {
        shot.render.time_limit = None;
    }
    if let Some(o) = &a.output {
        shot.output.exr = o.clone();
        // The preview follows the EXR it previews: `-o shots/a.exr` writes `shots/a.png`,
        // not the shot's own PNG, which two renders to different EXRs would both overwrite.
        if shot.output.png.is_some() {
            shot.output.png = Some(o.with_extension("png"));
        }
        // So does the deep image, as `shots/a_deep.exr`.
        if shot.output.deep.is_some() {
            shot.output.deep = Some(deep_beside(o));
        }
    }
    if let Some(p) = &a.png {
        shot.output.png = Some(p.clone());
    }
    if let Some(st) = &a.structure {
        shot.volume.structure = st.clone();
    }
    if let Some(f) = a.resolution_scale {
        shot.camera
            .scale_resolution(f)
            .map_err(|e| format!("{}: {e}", a.shot.display()))?;
    }
    check_image_names(&shot, a)?;
    warn_of_merged_seeds(a, &shot);
    // Renders stop cleanly at an interrupt (plume_cli::interrupt): a progressive one
    // between passes, one of a fixed sample count after the pixels in hand (finished later
    // with --skip-rendered: plume_cli::resume); a sequence then starts no more frames.
    plume_cli::interrupt::arm(if progressive(&shot) {
        "the pass in hand"
    } else {
        "the pixels in hand"
    });
    let Some(range) = &a.frames else {
        let kept = match a.skip_rendered {
            true => match finishes_in_place(a, &shot)? {
                Earlier::Whole => {
                    match a.json {
                        true => checked.push(checked_entry(None, &shot, "already rendered")),
                        false => println!(
                            "{}: already rendered (--skip-rendered)",
                            shown(&shot.output.exr)
                        ),
                    }
                    return Ok(ExitCode::SUCCESS);
                }
                Earlier::Part(k) => Some(k),
                Earlier::Nothing => None,
            },
            false => None,
        };
        return Ok(
            match render_or_check(a, &shot, None, a.stats_json.as_deref(), kept, checked)? {
                Some(cut) => ExitCode::from(cut.signal.1),
                None => ExitCode::SUCCESS,
            },
        );
    };
    let frames = plume_cli::inputs::parse_frames(range)?;
    let pattern = |p: &std::path::Path, what: &str| -> Result<String, CmdError> {
        let s = p.display().to_string();
        if !s.contains('#') {
            return Err(format!(
                "{}: --frames needs a #### frame pattern in {what} ({s})",
                a.shot.display()
            )
            .into());
        }
        Ok(s)
    };
    let vol = pattern(&shot.volume.file, "volume.file")?;
    let exr = pattern(&shot.output.exr, "output.exr")?;
    let png = shot
        .output
        .png
        .as_deref()
        .map(|p| pattern(p, "output.png"))
        .transpose()?;
    let deep = shot
        .output
        .deep
        .as_deref()
        .map(|p| pattern(p, "output.deep"))
        .transpose()?;
    let stats_json = a
        .stats_json
        .as_deref()
        .map(|p| pattern(p, "--stats-json"))
        .transpose()?;
    let t = Instant::now();
    let mut failed = 0;
    let mut done = 0;
    let mut skipped = 0;
    // The signal that cut the last frame short, if one did.
    let mut cut = None;
    for &n in &frames {
        if plume_cli::interrupt::requested() {
            break;
        }
        done += 1;
        let mut f = shot.clone();
        let fill = |p: &str| {
            std::path::PathBuf::from(
                plume_cli::inputs::fill_frame(p, n).unwrap_or_else(|| p.to_string()),
            )
        };
        f.volume.file = fill(&vol);
        for i in &mut f.instances {
            // Instances follow the sequence where their file names a frame pattern.
            i.file = fill(&i.file.display().to_string());
        }
        f.output.exr = fill(&exr);
        f.output.png = png.as_deref().map(fill);
        f.output.deep = deep.as_deref().map(fill);
        let stats = stats_json.as_deref().map(fill);
        let earlier = match a.skip_rendered {
            true => earlier_render(&f, stats.as_deref()),
            false => Earlier::Nothing,
        };
        let kept = match earlier {
            Earlier::Whole => {
                match a.json {
                    true => checked.push(checked_entry(Some(n), &f, "already rendered")),
                    false => println!("frame {n}: {} already rendered", shown(&f.output.exr)),
                }
                skipped += 1;
                continue;
            }
            Earlier::Part(k) => Some(k),
            Earlier::Nothing => None,
        };
        match render_or_check(a, &f, Some(n), stats.as_deref(), kept, checked) {
            Ok(c) => {
                // A frame stopped before its first pixel was not rendered.
                done -= usize::from(c.is_some_and(|c| c.before_any));
                cut = c.map(|c| c.signal);
            }
            Err(e) => {
                eprintln!("plume: error: frame {n}: {e}");
                if a.json {
                    let mut entry = checked_entry(Some(n), &f, "error");
                    entry["error"] = e.to_string().into();
                    checked.push(entry);
                }
                failed += 1;
            }
        }
    }
    // Stopped short: frames left out, or the last frame cut short (its passes ended early,
    // or its pixels). An interrupt after the last frame's last pixel cut nothing.
    plume_cli::interrupt::acknowledge();
    let interrupted = plume_cli::interrupt::signal()
        .filter(|_| done < frames.len())
        .or(cut);
    if !a.json {
        println!(
            "{} {} of {} frames{} in {:.2} s{}",
            if a.check {
                "ready to render:"
            } else {
                "rendered"
            },
            done - failed - skipped,
            frames.len(),
            if skipped > 0 {
                format!(" ({skipped} already rendered)")
            } else {
                String::new()
            },
            t.elapsed().as_secs_f64(),
            interrupted.map_or(String::new(), |(name, _)| match done.checked_sub(1) {
                Some(last) => format!(" (stopped by {name} after frame {})", frames[last]),
                // The signal came before the first frame began: nothing was started.
                None => format!(
                    " (stopped by {name} before frame {})",
                    frames.first().map_or(String::new(), |f| f.to_string())
                ),
            })
        );
    }
    Ok(match interrupted {
        Some((_, code)) => ExitCode::from(code),
        None if failed > 0 => ExitCode::FAILURE,
        None => ExitCode::SUCCESS,
    })
}

/// What a frame's outputs already hold of its render (`--skip-rendered`).
enum Earlier {
    /// Nothing to keep: no EXR, or a cut, foreign or other shot's one.
    Nothing,
    /// The whole render, its every output there.
    Whole,
    /// The pixels of a render of a fixed sample count that an interrupt cut short, or
    /// every pixel with an output missing: the rest is rendered and the outputs written.
    Part(plume_cli::resume::Kept),
}

/// What `shot`'s outputs already hold of its render: its EXR reads whole as a plume render
/// whose `plume/shot` is the text this render would write ([`Shot::rendered_settings`]:
/// every setting, the seed and samples included, inputs by absolute path). A progressive
/// render's is whole when its PNG and figures exist too and no interrupt cut it short
/// ([`plume_cli::rendered::CUT_SHORT`]); one of a fixed sample count keeps
/// the pixels that have all their samples. Anything else, a missing, cut or foreign file
/// among them, renders the frame again.
fn earlier_render(shot: &Shot, stats_json: Option<&Path>) -> Earlier {
    let exists = |p: Option<&Path>| p.is_none_or(Path::exists);
    let Ok((r, pixels)) = plume_cli::rendered::Render::read(&shot.output.exr) else {
        return Earlier::Nothing;
    };
    // Both in today's form: a render made before a key existed had its default.
    let now = shot.rendered_settings().parse::<toml::Table>().ok();
    if now.and_then(|t| Shot::settings_in_todays_form(&t)).as_ref() != Some(&r.shot) {
        return Earlier::Nothing;
    }
    let outputs = exists(shot.output.png.as_deref())
        && exists(shot.output.deep.as_deref())
        && exists(stats_json);
    if progressive(shot) {
        // A progressive render cut short holds fewer passes than it was asked for.
        return match outputs && r.cut_short().is_none() {
            true => Earlier::Whole,
            false => Earlier::Nothing,
        };
    }
    let [x0, y0, x1, y1] = shot.render_window();
    let window = (x1 - x0) as usize * (y1 - y0) as usize;
    match plume_cli::resume::Kept::new(pixels, window, shot.render.spp) {
        Some(k) if k.all() && outputs => Earlier::Whole,
        // A deep render keeps its done pixels' deep samples too, from the deep image
        // written with the EXR (the same settings); without it, it renders again whole.
        Some(k) if k.count > 0 => match &shot.output.deep {
            None => Earlier::Part(k),
            Some(deep) => match earlier_deep(deep, &r.shot_text) {
                Some(image) => k.with_deep(image).map_or(Earlier::Nothing, Earlier::Part),
                None => Earlier::Nothing,
            },
        },
        _ => Earlier::Nothing,
    }
}

/// The deep image at `path`, read whole, when it carries the `plume/shot` text `settings`
/// (the EXR's beside it).
fn earlier_deep(path: &Path, settings: &str) -> Option<oiio_sys::DeepImage> {
    let text = plume_cli::rendered::shot_text(path).ok()?;
    if text != settings {
        return None;
    }
    oiio_sys::read_deep(path).ok()
}

/// [`earlier_render`] for `--skip-rendered`, refusing an EXR that is the render rendered
/// from (`plume render cut.exr -o cut.exr --skip-rendered`, which finishes it in place)
/// when it is not this render (another seed, an override), which would write over it.
fn finishes_in_place(a: &Args, shot: &Shot) -> Result<Earlier, CmdError> {
    let earlier = earlier_render(shot, a.stats_json.as_deref());
    let source = plume_cli::inputs::absolute(&a.shot);
    if matches!(earlier, Earlier::Nothing)
        && plume_cli::inputs::absolute(&shot.output.exr) == source
    {
        return Err(format!(
            "{}: is the file rendered from, and not this render (its settings differ), which \
             would write over it: give -o OUT.exr to write elsewhere",
            a.shot.display()
        )
        .into());
    }
    Ok(earlier)
}

/// User + system CPU seconds of this process so far, all threads (getrusage).
pub fn cpu_seconds() -> f64 {
    // SAFETY: getrusage writes only into the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return 0.0;
    }
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(u.ru_utime) + tv(u.ru_stime)
}

/// A progress bar of `len` steps, or a hidden one.
fn bar_or_hidden(show: bool, len: u64, what: &str) -> indicatif::ProgressBar {
    if show {
        plume_cli::progress::bar(len, what)
    } else {
        indicatif::ProgressBar::hidden()
    }
}

/// An interrupt that cut a frame's render short: the signal's name and the exit status it
/// gives, and whether it came before the first pixel (so that nothing was written).
#[derive(Clone, Copy)]
struct Cut {
    signal: (&'static str, u8),
    before_any: bool,
}

/// Renders one shot (one frame), or the pixels of it `kept` lacks, writes its outputs and
/// prints its summary line. Returns the signal's name and exit status when an interrupt
/// cut the render short: a progressive render's passes, or a fixed sample count's pixels.
fn render_shot(
    a: &Args,
    shot: &Shot,
    stats_json: Option<&std::path::Path>,
    kept: Option<plume_cli::resume::Kept>,
) -> Result<Option<Cut>, CmdError> {
    if shot.render.noise_threshold > 0.0 && shot.render.min_spp < 16 {
        eprintln!(
            "plume: warning: {}: render.min_spp {} is below 16: with so few samples a pixel's \
             variance estimate is often near 0 and it stops early with a biased mean \
             (BENCHMARKS.md, adaptive sampling)",
            a.shot.display(),
            shot.render.min_spp
        );
    }
    check_writable(a, shot, stats_json)?;
    check_memory(a, shot, kept.as_ref())?;
    // Snapshots of the outputs as the rows fill in, or as a progressive render's passes add
    // up (--checkpoint), each a render cut short: a progressive one's says so.
    let written = std::sync::atomic::AtomicUsize::new(0);
    let snapshot = progressive(shot).then_some(plume_cli::rendered::CHECKPOINT);
    let checkpoint =
        |film: integrator::film::Film| match write_outputs(shot, film, kept.as_ref(), snapshot) {
            Ok(_) => {
                written.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            Err(e) => eprintln!("plume: warning: checkpoint not written: {e}"),
        };
    let rows = Rows {
        done: kept.as_ref().map(|k| &k.done[..]),
        checkpoints: a.checkpoint.map(|every| integrator::render::Checkpoints {
            every: std::time::Duration::from_secs_f64(every),
            write: &checkpoint,
        }),
    };
    let Rendered {
        film,
        stats,
        secs,
        cpu_secs,
        load,
        structure,
        adaptive,
    } = render_film_rows(&a.shot, shot, true, &rows)?;
    plume_cli::interrupt::acknowledge();
    // Stopped while the volumes loaded, before a pixel was rendered (a progressive render
    // too: its first pass gives every pixel a sample): the outputs stay as they were (a
    // finished render among them, or the earlier render `kept` holds).
    if let Some(signal) = plume_cli::interrupt::signal() {
        if film.samples.iter().all(|&n| n == 0) {
            let exr = &shot.output.exr;
            println!(
                "stopped by {} before the first pixel: nothing rendered, {}",
                signal.0,
                match exr.exists() {
                    true => format!("and {} left as it was", shown(exr)),
                    false => format!("{} not written", shown(exr)),
                }
            );
            let before_any = true;
            return Ok(Some(Cut { signal, before_any }));
        }
    }
    let checkpoints = written.load(std::sync::atomic::Ordering::Relaxed);
    let c = &shot.camera;
    // A progressive render cut short says so, for --skip-rendered to render it again.
    let signal = plume_cli::interrupt::signal().filter(|_| progressive(shot));
    let samples = write_outputs(shot, film, kept.as_ref(), signal.map(|s| s.0))?;
    // Cut short: a progressive render's passes, or pixels a fixed sample count left out.
    let missing = samples.iter().filter(|&&n| n == 0).count();
    let cut = plume_cli::interrupt::signal().filter(|_| progressive(shot) || missing > 0);
    let threads = rayon::current_num_threads();
    let paths = stats.paths.max(1) as f64;
    let (spp_min, spp_max) = plume_cli::rendered::spp_range(samples.iter().copied());
    // Every pixel's count, but for those an interrupt left out.
    let spp = spp_max;
    let spp_mean = samples.iter().map(|&n| f64::from(n)).sum::<f64>() / samples.len().max(1) as f64;
    // "48 spp", or adaptive: "16–256 spp (adaptive: mean 37.5, threshold 0.01, 0
    // pixels above it)".
    let spp_label = match &adaptive {
        Some(r) => format!(
            "{} spp (adaptive: mean {spp_mean:.1}, threshold {}, {} pixels above it)",
            if spp_min == spp_max {
                spp_min.to_string()
            } else {
                format!("{spp_min}–{spp_max}")
            },
            r.threshold,
            r.unconverged
        ),
        None => format!("{spp} spp"),
    };
    if let Some(path) = stats_json {
        let json = serde_json::json!({
            "seconds": secs,
            "cpu_seconds": cpu_secs,
            "load_seconds": load,
            "paths": stats.paths,
            "paths_per_second": paths / secs,
            "paths_per_second_per_core": paths / secs / threads as f64,
            "density_lookups_per_path": stats.lookups as f64 / paths,
            "null_collisions_per_path": stats.null_collisions as f64 / paths,
            "non_finite_samples": stats.non_finite,
            "wavelengths_dropped_per_path": stats.wavelengths_dropped as f64 / paths,
            "spp": spp,
            "spp_min": spp_min,
            "spp_max": spp_max,
            "spp_mean": spp_mean,
            "noise_threshold": adaptive.map(|r| r.threshold),
            "width": c.width,
            "height": c.height,
            "crop": c.crop,
            "wavelengths": shot.render.wavelengths,
            "tracking": shot.render.tracking,
            "structure": structure,
            "threads": threads,
            // The signal that cut the render short, or null.
            "interrupted": cut.map(|(name, _)| name),
            // Pixels without samples (left out by an interrupt), and those an earlier render
            // of the shot held (--skip-rendered).
            "missing_pixels": missing,
            "kept_pixels": kept.as_ref().map_or(0, |k| k.count),
            "checkpoints": checkpoints,
        });
        volume_core::replace::write_bytes_replacing(path, format!("{json:#}\n").as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    }
    println!(
        "rendered {}x{}{} at {}, {} wavelengths, {}{}, {} structure in {secs:.2} s ({threads} thread{}; load {load:.2} s): {:.2} M paths/s ({:.2} M per core), {:.1} lookups and {:.1} null collisions per path{}{} → {}{}{}",
        c.width,
        c.height,
        c.crop.map_or(String::new(), |[x0, y0, x1, y1]| format!(
            " (crop {x0},{y0}–{x1},{y1}: {}x{})",
            x1 - x0,
            y1 - y0
        )),
        spp_label,
        shot.render.wavelengths,
        tracking_label(shot),
        estimators_label(shot),
        structure,
        if threads == 1 { "" } else { "s" },
        paths / secs / 1e6,
        paths / secs / 1e6 / threads as f64,
        stats.lookups as f64 / paths,
        stats.null_collisions as f64 / paths,
        if stats.wavelengths_dropped > 0 { format!(", {:.2} wavelengths dropped per 100 paths", 100.0 * stats.wavelengths_dropped as f64 / paths) } else { String::new() },
        if stats.non_finite > 0 { format!(", {} non-finite samples dropped", stats.non_finite) } else { String::new() },
        shown(&shot.output.exr),
        shot.output.deep.as_ref().map_or(String::new(), |p| format!(", {}", shown(p))),
        shot.output.png.as_ref().map_or(String::new(), |p| format!(", {}", shown(p))),
    );
    if checkpoints > 0 {
        println!(
            "wrote {checkpoints} checkpoint{} on the way (--checkpoint {})",
            if checkpoints == 1 { "" } else { "s" },
            a.checkpoint.unwrap_or_default()
        );
    }
    if let Some(k) = &kept {
        println!(
            "kept {} of {} pixels from the earlier render in {} (--skip-rendered)",
            k.count,
            samples.len(),
            shown(&shot.output.exr)
        );
    }
    // An interrupted render wrote what it had: say so, and exit as the signal would have
    // (128 + its number), so that a farm sees the job as stopped.
    match cut {
        Some((name, _)) if progressive(shot) => {
            println!("stopped early by {name}: the images hold the passes rendered before it")
        }
        Some((name, _)) => println!(
            "stopped early by {name}: {missing} of {} pixels not rendered (0 samples, alpha \
             0); plume render --skip-rendered with the same shot renders only those",
            samples.len()
        ),
        None => {}
    }
    Ok(cut.map(|signal| Cut {
        signal,
        before_any: false,
    }))
}

/// [`render_shot`], or under `--check` [`check_shot`] (its entry into `checked` under
/// `--json`, for `frame`).
fn render_or_check(
    a: &Args,
    shot: &Shot,
    frame: Option<u64>,
    stats_json: Option<&Path>,
    kept: Option<plume_cli::resume::Kept>,
    checked: &mut Vec<serde_json::Value>,
) -> Result<Option<Cut>, CmdError> {
    if !a.check {
        return render_shot(a, shot, stats_json, kept);
    }
    // An error is its caller's entry: run_shots makes a frame's, run a shot's.
    let ready = check_shot(a, shot, stats_json, kept.as_ref())?;
    if a.json {
        let mut entry = checked_entry(frame, shot, "ready");
        if let (Some(e), serde_json::Value::Object(r)) = (entry.as_object_mut(), ready) {
            e.extend(r);
        }
        checked.push(entry);
    }
    Ok(None)
}

/// `--check`: every check a render of `shot` makes before its first sample, its volumes
/// read and its scene built ([`scene::check_scene`]), and nothing rendered or written;
/// prints what it would render (not under `--json`), and returns its figures.
fn check_shot(
    a: &Args,
    shot: &Shot,
    stats_json: Option<&Path>,
    kept: Option<&plume_cli::resume::Kept>,
) -> Result<serde_json::Value, CmdError> {
    check_writable(a, shot, stats_json)?;
    check_memory(a, shot, kept)?;
    let loaded = scene::check_scene(&a.shot, shot)?;
    let [x0, y0, x1, y1] = shot.render_window();
    let pixels = (x1 - x0) as usize * (y1 - y0) as usize;
    let pixels_left = kept.map_or(pixels, |k| pixels - k.count);
    let left = kept.map_or(String::new(), |_| {
        format!("; {pixels_left} of its {pixels} pixels left to render (--skip-rendered)")
    });
    let c = &shot.camera;
    let figures = serde_json::json!({
        "volumes": loaded.volumes,
        "structure": loaded.structure,
        "load_seconds": loaded.seconds,
        "width": c.width,
        "height": c.height,
        "crop": c.crop,
        "spp": shot.render.spp,
        "time_limit": shot.render.time_limit,
        "film_bytes": loaded.film_bytes,
        "pixels": pixels,
        "pixels_left": pixels_left,
    });
    if a.json {
        return Ok(figures);
    }
    println!(
        "{}: ready: {} volume{} read and built ({} structure) in {:.2} s, {}x{} at {}, the \
         film about {}{left}",
        shot.output.exr.display(),
        loaded.volumes,
        if loaded.volumes == 1 { "" } else { "s" },
        loaded.structure,
        loaded.seconds,
        c.width,
        c.height,
        match shot.render.time_limit {
            Some(t) => format!("passes of {} spp for {t} s", shot.render.spp),
            None => format!("{} spp", shot.render.spp),
        },
        plume_cli::memory::shown(loaded.film_bytes),
    );
    Ok(figures)
}

/// Writes a render's EXR and PNG preview as the shot says, with the pixels `kept` holds
/// (an earlier render cut short: [`plume_cli::resume`]) as it wrote them; returns every
/// pixel's samples as written. `cut_by` names what cut a progressive render short (a
/// signal, or a checkpoint), which its `plume/shot` then says ([`plume_cli::rendered::CUT_SHORT`]).
fn write_outputs(
    shot: &Shot,
    mut film: integrator::film::Film,
    kept: Option<&plume_cli::resume::Kept>,
    cut_by: Option<&str>,
) -> Result<Vec<u32>, CmdError> {
    use integrator::film::{ColorSpace, ExrCompression};
    film.compression = ExrCompression::from_name(&shot.output.compression).unwrap_or_default();
    film.half = shot.output.half;
    let mut settings = shot.rendered_settings();
    if let Some(name) = cut_by {
        settings.push_str(&plume_cli::rendered::cut_short_line(name));
    }
    film.settings = Some(settings);
    film.colorspace = ColorSpace::from_name(&shot.output.colorspace).unwrap_or_default();
    let mut layer = film.exr_layer();
    if let Some(k) = kept {
        k.fill_layer(&mut layer)
            .map_err(|e| format!("{}: {e}", shot.output.exr.display()))?;
    }
    // The samples as written, the kept pixels' among them.
    let samples = plume_cli::rendered::channel(&layer.channels, "samples").map_or_else(
        || film.samples.clone(),
        |v| v.iter().map(|&n| n as u32).collect(),
    );
    // The deep image first: an EXR on disk then has its done pixels done in the deep image
    // beside it, whichever write a kill comes between, for --skip-rendered to keep.
    if let Some(path) = &shot.output.deep {
        let mut image = plume_cli::deep_image::deep_image(&film)
            .map_err(|e| format!("{}: cannot write the deep image: {e}", path.display()))?;
        if let Some(k) = kept {
            k.fill_deep(&mut image)
                .map_err(|e| format!("{}: {e}", path.display()))?;
        }
        plume_cli::deep_image::write_deep_image(
            path,
            &image,
            layer.settings.as_deref(),
            layer.camera,
        )
        .map_err(|e| format!("{}: cannot write the deep image: {e}", path.display()))?;
    }
    layer.write(&shot.output.exr)?;
    if let Some(png) = &shot.output.png {
        let mut preview = film.preview();
        if let Some(k) = kept {
            k.fill_preview(&mut preview, film.colorspace);
        }
        preview.write_png(png, shot.output.exposure)?;
    }
    Ok(samples)
}

/// The deep image beside EXR `o`: `NAME_deep.exr` for `NAME.exr`.
fn deep_beside(o: &Path) -> std::path::PathBuf {
    let stem = o
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    o.with_file_name(format!("{stem}_deep.exr"))
}

/// Whether the shot renders in passes that an interrupt can end between.
fn progressive(shot: &Shot) -> bool {
    shot.render.time_limit.is_some() || shot.render.noise_threshold > 0.0
}

/// A written file as the summary names it: its real path (symbolic links resolved, so no
/// `shots/../..`), relative to the working directory when it lies below it; as given when
/// it cannot be resolved.
fn shown(path: &Path) -> String {
    let real = std::fs::canonicalize(path);
    let cwd = std::env::current_dir().and_then(std::fs::canonicalize);
    match (real, cwd) {
        (Ok(r), Ok(c)) => r.strip_prefix(&c).unwrap_or(&r).display().to_string(),
        (Ok(r), Err(_)) => r.display().to_string(),
        _ => path.display().to_string(),
    }
}

/// What the summary line adds after the tracking: `, forced camera rays` under delta
/// tracking with them, `, absorption events` with `render.absorption = "event"`, and `, ESTIMATOR emission` when the shot emits (the values `auto`
/// resolved to, so that a log says what ran).
fn estimators_label(shot: &Shot) -> String {
    let mut label = String::new();
    if shot.render.camera_rays == "forced" && shot.render.tracking == "delta" {
        label.push_str(", forced camera rays");
    }
    if shot.render.absorption == "event" {
        label.push_str(", absorption events");
    }
    if let Some(e) = &shot.emission {
        label.push_str(&format!(", {} emission", e.estimator));
    }
    label
}

/// The free flights a shot's render uses, as the summary line names them: regular
/// tracking, or delta tracking (by decomposition tracking when asked and some flights do
/// not gather emission) and, for a chromatic medium, how its wavelengths share the flights.
fn tracking_label(shot: &Shot) -> String {
    let r = &shot.render;
    if r.tracking == "regular" {
        return "regular tracking".into();
    }
    // Flights that gather emission do not decompose: under collision gathering (and FNEE,
    // which adds to it), none does.
    let gathers_all = shot
        .emission
        .as_ref()
        .is_some_and(|e| matches!(e.estimator.as_str(), "collision" | "fnee"));
    let flights = if r.free_flight == "decomposition" && !gathers_all {
        "decomposition tracking"
    } else {
        "delta tracking"
    };
    let chromatic = shot.chromatic();
    match (chromatic, r.spectral.as_str()) {
        (false, _) => flights.into(),
        (true, "hero") => format!("{flights} with hero-wavelength MIS"),
        (true, p) if r.wavelength_roulette => {
            format!("{flights} with spectral tracking ({p} probabilities, wavelength roulette)")
        }
        (true, p) => format!("{flights} with spectral tracking ({p} probabilities)"),
    }
}
