//! `plume bench mitsuba` and `plume bench cycles`: plume against another renderer on the
//! same shot (non-emissive for Mitsuba; Cycles also takes Blender's fire), in one run:
//! Mitsuba 3 (`scalar_rgb`, `volpath`: delta tracking
//! with one global majorant, ratio-tracked shadow rays) or Blender's Cycles (3.4 on the
//! CPU: Principled Volume, ray marching at its own step size). Lights and camera are
//! translated one to one: a delta sun whose RGB irradiance is plume's blackbody sun in
//! linear sRGB, a constant sky of the sky's RGB, grey σ and albedo, so that RGB and spectral
//! transport agree.
//!
//! Mitsuba gets the shot's density grid written densely as a `.vol` placed so that voxel
//! centres coincide (Mitsuba's grid volume puts values at the cell centres of its unit
//! cube), with one voxel of zeros around it so both renderers see the same field at the
//! edges. Cycles imports the shot's own `.vdb` as a volume object. Each runs through its
//! script in `scripts/`; only these benchmarks need them.

use std::io::Write;
use std::path::Path;
use std::process::{Command, ExitCode};

use glam::{DVec3, IVec3};
use integrator::spectrum::{cmf, d65, xyz_to_linear_srgb};
use volume_core::{ChannelKind, Volume};

use super::super::CmdError;
use super::{film_rgb, rmse};
use crate::cmd::render::render_film_with;

/// The renderer plume is compared with.
#[derive(Clone, Copy, PartialEq)]
pub enum Renderer {
    Mitsuba,
    /// With its volume step rate.
    Cycles {
        step_rate: f64,
    },
}

impl Renderer {
    fn name(self) -> &'static str {
        match self {
            Renderer::Mitsuba => "Mitsuba",
            Renderer::Cycles { .. } => "Cycles",
        }
    }

    /// How to get it, for the error when its script fails.
    fn install(self) -> &'static str {
        match self {
            Renderer::Mitsuba => "is Mitsuba installed? pip install mitsuba",
            Renderer::Cycles { .. } => "is Blender installed? apt-get install blender",
        }
    }
}

/// What the benchmark is asked to do.
pub struct ExternalArgs<'a> {
    pub renderer: Renderer,
    pub shot: &'a Path,
    pub sets: &'a [plume_cli::overrides::Override],
    pub out: &'a Path,
    pub width: u32,
    pub spp: u32,
    pub reference_spp: u32,
    /// The other renderer's samples per pixel.
    pub other_spp: u32,
    /// The program that runs the script: `python3` for Mitsuba, `blender` for Cycles.
    pub program: &'a str,
    pub script: &'a Path,
}

/// Linear sRGB of a spectrum (1 nm sum, normalised as the film is: constant 1 has Y = 1).
fn srgb_of(s: impl Fn(f32) -> f32) -> [f32; 3] {
    let (mut xyz, mut y) = ([0.0f64; 3], 0.0f64);
    for i in 0..=470 {
        let nm = 360.0 + i as f32;
        let c = cmf(nm);
        for a in 0..3 {
            xyz[a] += f64::from(s(nm) * c[a]);
        }
        y += f64::from(c[1]);
    }
    xyz_to_linear_srgb(xyz.map(|v| (v / y) as f32))
}

/// Writes the density channel densely over its bricks' box plus one voxel of zeros as a
/// Mitsuba `.vol` (format 3, float32, x fastest), and returns the grid's unit-cube-to-world
/// matrix (row-major 4×4).
fn write_vol(volume: &Volume, path: &Path) -> Result<[[f64; 4]; 4], CmdError> {
    let ch = volume
        .channel(ChannelKind::Density)
        .ok_or("the shot's volume has no density channel")?;
    let (lo, hi) = ch.voxel_bounds().ok_or("the density channel is empty")?;
    let (lo, hi) = (lo - IVec3::ONE, hi + IVec3::ONE);
    let r = hi - lo;
    let mut bytes = Vec::with_capacity(48 + 4 * (r.x * r.y * r.z) as usize);
    bytes.extend_from_slice(b"VOL\x03");
    for v in [1i32, r.x, r.y, r.z, 1] {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    // Unit-cube coordinate u holds index point lo + c − ½ + u·r (c: the voxel-centre offset),
    // so cell k's centre (u = (k + ½) / r) is voxel lo + k's value point.
    let t = ch.transform();
    let base = lo.as_dvec3() + DVec3::splat(volume.center().offset() - 0.5);
    let origin = t.index_to_world(base);
    let corner = t.index_to_world(base + r.as_dvec3());
    for v in [origin, corner] {
        for c in [v.x, v.y, v.z] {
            bytes.extend_from_slice(&(c as f32).to_le_bytes());
        }
    }
    for z in lo.z..hi.z {
        for y in lo.y..hi.y {
            for x in lo.x..hi.x {
                bytes.extend_from_slice(&ch.voxel(IVec3::new(x, y, z)).to_le_bytes());
            }
        }
    }
    std::fs::write(path, bytes).map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    let axis = |k: usize| {
        let mut e = DVec3::ZERO;
        e[k] = f64::from(r[k]);
        t.index_to_world(base + e) - origin
    };
    let (ax, ay, az) = (axis(0), axis(1), axis(2));
    Ok([
        [ax.x, ay.x, az.x, origin.x],
        [ax.y, ay.y, az.y, origin.y],
        [ax.z, ay.z, az.z, origin.z],
        [0.0, 0.0, 0.0, 1.0],
    ])
}

/// Linear sRGB pixels of an EXR.
fn read_exr_rgb(path: &Path) -> Result<Vec<[f32; 3]>, CmdError> {
    Ok(integrator::film::read_rgb(path)
        .map_err(|e| format!("{}: {e}", path.display()))?
        .2)
}

/// The other renderer's cost report. Cycles' script also times a render of one sample
/// first: its scene sync (BVH, volume upload) is then about `one_sample − (total − one
/// sample) / (spp − 1)`.
#[derive(serde::Deserialize)]
struct ExternalRun {
    cpu_seconds: f64,
    seconds: f64,
    paths: u64,
    version: String,
    one_sample_cpu_seconds: Option<f64>,
}

fn run_external(
    a: &ExternalArgs<'_>,
    scene: &Path,
    seed: u64,
) -> Result<(Vec<[f32; 3]>, ExternalRun), CmdError> {
    let exr = a
        .out
        .join(format!("{}_{seed}.exr", a.renderer.name().to_lowercase()));
    let mut cmd = Command::new(a.program);
    if matches!(a.renderer, Renderer::Cycles { .. }) {
        cmd.args([
            "-b",
            "--factory-startup",
            "--python-exit-code",
            "1",
            "--python",
        ]);
    }
    cmd.arg(a.script);
    if matches!(a.renderer, Renderer::Cycles { .. }) {
        cmd.arg("--");
    }
    let out = cmd
        .arg(scene)
        .arg(&exr)
        .args([
            "--spp",
            &a.other_spp.to_string(),
            "--seed",
            &seed.to_string(),
        ])
        .output()
        .map_err(|e| format!("{}: cannot run {}: {e}", a.script.display(), a.program))?;
    if !out.status.success() {
        return Err(format!(
            "{} failed ({}): {}",
            a.script.display(),
            a.renderer.install(),
            String::from_utf8_lossy(&out.stderr).trim()
        )
        .into());
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let run: ExternalRun =
        serde_json::from_str(stdout.lines().rfind(|l| l.starts_with('{')).unwrap_or(""))
            .map_err(|e| format!("{}: unreadable report ({e}): {stdout}", a.script.display()))?;
    Ok((read_exr_rgb(&exr)?, run))
}

/// Luminance-weighted mean of a pixel.
fn lum(p: [f32; 3]) -> f64 {
    f64::from(0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
}

pub(super) fn external(a: &ExternalArgs<'_>) -> Result<ExitCode, CmdError> {
    let name = a.renderer.name();
    let mut shot = super::render::load_resized(a.shot, a.sets, a.width)?;
    let m = &shot.medium;
    let grey = matches!(
        (&m.sigma_t, &m.albedo),
        (
            Some(plume_cli::shot::SpectrumValue::Scalar(_)),
            None | Some(plume_cli::shot::SpectrumValue::Scalar(_))
        )
    );
    let v = &shot.volume;
    if !grey || m.sigma_a.is_some() || m.flame_density != 0.0 {
        return Err(format!(
            "the {name} comparison needs a grey sigma_t and albedo on density alone"
        )
        .into());
    }
    if !shot.instances.is_empty() || v.albedo.is_some() || v.g.is_some() {
        return Err(format!(
            "the {name} comparison needs one volume with the [medium]'s albedo and g"
        )
        .into());
    }
    let c = &shot.camera;
    if c.shift != [0.0, 0.0] || c.aperture_radius != 0.0 || shot.holdout.is_some() {
        return Err(format!(
            "the {name} comparison renders a pinhole camera: camera.shift [0, 0], \
             camera.aperture_radius 0 and no [holdout]"
        )
        .into());
    }
    // Cycles also renders Blender's fire (the mantaflow emission model); Mitsuba no emission.
    let emits = shot.emission.is_some();
    if (emits && a.renderer == Renderer::Mitsuba)
        || !shot.light.is_empty()
        || shot.environment.map.is_some()
    {
        return Err(format!(
            "the {name} comparison needs a{} shot lit by a sun and a constant sky",
            if a.renderer == Renderer::Mitsuba {
                " non-emissive"
            } else {
                ""
            }
        )
        .into());
    }
    let sun = shot
        .sun
        .clone()
        .ok_or_else(|| format!("the {name} comparison needs a sun"))?;
    if let Some(s) = &mut shot.sun {
        s.angular_radius = 0.0; // the other renderer's sun is a delta light
    }
    let (sigma_t, albedo) = m
        .coefficients()
        .map(|(t, a)| (t.at(550.0) * v.density_scale, a.at(550.0)))
        .ok_or("bad medium coefficients")?;
    std::fs::create_dir_all(a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let (volume, sources) = plume_cli::frame::load_frame(
        &shot.volume.file,
        &crate::cmd::render::frame_settings(&shot.volume),
    )?;
    // What the renderer reads the density from (the .vdb itself, or a .vol of its values),
    // and for Cycles the fire's emission.
    let grid = match a.renderer {
        Renderer::Cycles { step_rate } => cycles_scene(&shot, &volume, &sources, step_rate)?,
        Renderer::Mitsuba => {
            let vol = a.out.join("density.vol");
            let grid_to_world = write_vol(&volume, &vol)?;
            let vol = vol.canonicalize().unwrap_or(vol);
            serde_json::json!({ "grid": vol.display().to_string(), "grid_to_world": grid_to_world })
        }
    };
    let sun_light =
        integrator::light::Sun::new(DVec3::from(sun.direction), sun.temperature, sun.intensity)
            .ok_or("sun.direction is zero")?;
    let sun_rgb = srgb_of(|nm| sun_light.spectrum.at(nm));
    let sky_rgb = srgb_of(|nm| d65(nm, shot.environment.intensity));
    let c = &shot.camera;
    // Mitsuba counts the camera vertex: its max_depth is plume's + 1; both use Russian
    // roulette, so "no limit" (-1) matches plume's 0.
    let max_depth = if shot.render.max_depth == 0 {
        -1
    } else {
        shot.render.max_depth as i64 + 1
    };
    let mut scene = serde_json::json!({
        "sigma_t": sigma_t,
        "albedo": albedo,
        "g": m.g,
        "eye": c.eye, "look_at": c.look_at, "up": c.up, "fov": c.fov,
        "width": c.width, "height": c.height,
        "sun_direction": (-DVec3::from(sun.direction).normalize()).to_array(),
        "sun_rgb": sun_rgb,
        "sky_rgb": sky_rgb,
        "max_depth": max_depth,
        "threads": rayon::current_num_threads(),
    });
    if let (Some(s), Some(g)) = (scene.as_object_mut(), grid.as_object()) {
        s.extend(g.clone());
    }
    let scene_path = a.out.join("scene.json");
    std::fs::File::create(&scene_path)
        .and_then(|mut f| writeln!(f, "{scene:#}"))
        .map_err(|e| format!("{}: {e}", scene_path.display()))?;

    let threads = rayon::current_num_threads();
    println!(
        "{}: {}x{}; plume {} spp and {name} {} spp against a {}-spp plume reference; {threads} threads",
        a.shot.display(),
        c.width,
        c.height,
        a.spp,
        a.other_spp,
        a.reference_spp
    );
    let with = |tracking: &str, structure: &str, spp: u32, seed: u64| {
        let mut s = shot.clone();
        s.render.tracking = tracking.into();
        s.volume.structure = structure.into();
        s.render.spp = spp;
        s.render.seed = seed;
        s.render.time_limit = None;
        s
    };
    let reference = render_film_with(
        a.shot,
        &with("delta", "kdtree", a.reference_spp, 1000),
        false,
        Some(volume.clone()),
    )?;
    let ref_rgb = film_rgb(&reference.film);
    println!(
        "  reference: {:.1} s, {:.1} CPU s",
        reference.secs, reference.cpu_secs
    );
    println!(
        "  {:<26} {:>9} {:>8} {:>12} {:>10} {:>13} {:>11}",
        "renderer", "CPU s", "s", "M paths/CPU s", "RMSE", "RMSE·√CPU s", "efficiency"
    );
    let (m1, run1) = run_external(a, &scene_path, 1)?;
    if m1.len() != ref_rgb.len() {
        return Err(format!("{name}'s image has another size").into());
    }
    let base = rmse(&m1, &ref_rgb) * run1.cpu_seconds.sqrt();
    println!(
        "  {:<26} {:>9.2} {:>8.2} {:>12.3} {:>10.5} {:>13.5} {:>10.2}x",
        match a.renderer {
            Renderer::Mitsuba => format!("Mitsuba {} volpath", run1.version),
            Renderer::Cycles { step_rate } =>
                format!("Cycles {} (CPU, step rate {step_rate})", run1.version),
        },
        run1.cpu_seconds,
        run1.seconds,
        run1.paths as f64 / run1.cpu_seconds / 1e6,
        rmse(&m1, &ref_rgb),
        base,
        1.0
    );
    let mut plume_runs = Vec::new();
    for (tracking, structure) in [("delta", "global"), ("delta", "kdtree")] {
        let r = render_film_with(
            a.shot,
            &with(tracking, structure, a.spp, 1),
            false,
            Some(volume.clone()),
        )?;
        let img = film_rgb(&r.film);
        let e = rmse(&img, &ref_rgb);
        let score = e * r.cpu_secs.sqrt();
        println!(
            "  {:<26} {:>9.2} {:>8.2} {:>12.3} {:>10.5} {:>13.5} {:>10.2}x",
            format!("plume {tracking}, {structure}"),
            r.cpu_secs,
            r.secs,
            r.stats.paths as f64 / r.cpu_secs / 1e6,
            e,
            score,
            (base / score).powi(2)
        );
        plume_runs.push((img, r.stats.lookups as f64 / r.stats.paths.max(1) as f64));
    }
    println!(
        "  (efficiency: (RMSE·√CPU s of {name} / that of the row)²; plume {:.1} lookups per path with the global bound, {:.1} with the kd-tree)",
        plume_runs[0].1, plume_runs[1].1
    );

    if let Some(one) = run1.one_sample_cpu_seconds {
        let per_sample = (run1.cpu_seconds - one) / f64::from(a.other_spp.max(2) - 1);
        let sampling = per_sample * f64::from(a.other_spp);
        println!(
            "  ({name}'s scene sync took about {:.2} CPU s of its {:.2}; on sampling alone its efficiency is {:.2}x that of its row)",
            (one - per_sample).max(0.0),
            run1.cpu_seconds,
            run1.cpu_seconds / sampling.max(1e-9)
        );
    }
    // Agreement: the other renderer's mean over two seeds against the reference, per 16×16 block, with
    // the noise of both estimated from second renders with other seeds.
    let (m2, _) = run_external(a, &scene_path, 2)?;
    let p2 = film_rgb(
        &render_film_with(
            a.shot,
            &with("delta", "kdtree", a.spp, 2),
            false,
            Some(volume.clone()),
        )?
        .film,
    );
    let p1 = &plume_runs[1].0;
    let (w, h) = (c.width as usize, c.height as usize);
    let ref_scale = f64::from(a.spp) / f64::from(a.reference_spp);
    let (mut worst, mut over3, mut blocks) = (0.0f64, 0, 0);
    let (mut diff_sum, mut var_sum) = (0.0f64, 0.0f64);
    for by in (0..h).step_by(16) {
        for bx in (0..w).step_by(16) {
            let block: Vec<usize> = (by..(by + 16).min(h))
                .flat_map(|y| (bx..(bx + 16).min(w)).map(move |x| y * w + x))
                .collect();
            let n = block.len() as f64;
            let (mut d, mut v, mut r) = (0.0f64, 0.0f64, 0.0f64);
            for &i in &block {
                let (a1, a2) = (lum(m1[i]), lum(m2[i]));
                d += 0.5 * (a1 + a2) - lum(ref_rgb[i]);
                // Var of the two-seed mean (a1 − a2)²/4; the reference's, from plume's two
                // seeds scaled to its sample count.
                let pr = (lum(p1[i]) - lum(p2[i])).powi(2) / 2.0 * ref_scale;
                v += (a1 - a2).powi(2) / 4.0 + pr;
                r += lum(ref_rgb[i]);
            }
            diff_sum += d;
            var_sum += v;
            // Where neither image is noisy (the sky seen directly) the two renderers'
            // colour conversions still differ in the last digits: a floor of 0.1% of the
            // block's mean keeps that from reading as thousands of σ.
            let (d, r) = (d / n, r / n);
            let z = d / ((v / (n * n)) + (1e-3 * r).powi(2)).sqrt().max(1e-30);
            if z.abs() > 3.0 {
                println!(
                    "    block at pixel ({bx}, {by}): {name} − reference {d:+.5} (z {z:+.2}, reference mean {r:.4})"
                );
            }
            worst = worst.max(z.abs());
            over3 += usize::from(z.abs() > 3.0);
            blocks += 1;
        }
    }
    let npx = (w * h) as f64;
    let mean_ref = ref_rgb.iter().map(|p| lum(*p)).sum::<f64>() / npx;
    println!(
        "  agreement ({name}, two seeds, vs the reference): mean luminance difference {:+.5} ± {:.5} (image mean {:.4}); {} of {} 16×16 blocks beyond 3σ, largest |z| {:.2}",
        diff_sum / npx,
        var_sum.sqrt() / npx,
        mean_ref,
        over3,
        blocks,
        worst
    );
    Ok(ExitCode::SUCCESS)
}

/// The mantaflow emission model as Cycles' nodes build it (scripts/cycles_render.py):
/// `ε = flame · intensity · B(T) / Y(B(T_max))` with `T = t_min + min(flame, 1) · (t_max −
/// t_min)` and nothing at or below the cutoff. Cycles' Blackbody node gives B(T)'s colour at
/// luminance 1, so the strength must carry the luminance ratio `Y(B(T)) / Y(B(T_max))`,
/// which has no node: it is fitted here as `exp(c0 + c1/T + c2/T² + c3 ln T + c4 T)` by
/// least squares over 64 temperatures; the fit's largest relative error is reported.
fn cycles_emission(e: &plume_cli::shot::EmissionSection) -> Result<serde_json::Value, CmdError> {
    if e.model != "mantaflow" {
        return Err("the Cycles comparison renders the mantaflow emission model only".into());
    }
    let (t0, t1) = (f64::from(e.temperature_min), f64::from(e.temperature_max));
    let (c, worst) = luminance_fit(t0, t1).ok_or("the emission's luminance fit is singular")?;
    println!(
        "  Cycles' emission: the luminance ratio Y(B(T)) / Y(B({t1} K)) fitted over {t0}–{t1} K, largest relative error {worst:.2e}"
    );
    Ok(serde_json::json!({
        "intensity": e.intensity,
        "t_min": t0,
        "t_max": t1,
        "cutoff": e.flame_cutoff,
        "luminance_fit": c,
    }))
}

/// Planck's law's luminance at `kelvin` (film units: only ratios matter here).
fn luminance(kelvin: f64) -> f64 {
    integrator::spectrum::xyz_of(|nm| f64::from(integrator::spectrum::planck(nm, kelvin as f32)))[1]
}

/// The fit's terms at `t` kelvin.
fn fit_basis(t: f64) -> [f64; 5] {
    [1.0, 1.0 / t, 1.0 / (t * t), t.ln(), t]
}

/// `ln(Y(B(T)) / Y(B(t1)))` fitted over `t0 … t1` kelvin as `Σ c_k basis_k(T)` by least
/// squares over 64 temperatures (the normal equations, columns scaled to their size at
/// `t1`); with the fit's largest relative error over 1000 temperatures between them.
fn luminance_fit(t0: f64, t1: f64) -> Option<([f64; 5], f64)> {
    let y_max = luminance(t1);
    let scale = fit_basis(t1).map(f64::abs);
    let (mut ata, mut atb) = ([[0.0f64; 5]; 5], [0.0f64; 5]);
    for i in 0..64 {
        let t = t0 + (t1 - t0) * f64::from(i) / 63.0;
        let row: [f64; 5] = std::array::from_fn(|k| fit_basis(t)[k] / scale[k]);
        let target = (luminance(t) / y_max).ln();
        for i in 0..5 {
            atb[i] += row[i] * target;
            for j in 0..5 {
                ata[i][j] += row[i] * row[j];
            }
        }
    }
    let c = solve(ata, atb)?;
    let c: [f64; 5] = std::array::from_fn(|k| c[k] / scale[k]);
    let fit = |t: f64| (0..5).map(|k| c[k] * fit_basis(t)[k]).sum::<f64>().exp();
    let worst = (0..1000)
        .map(|i| t0 + (t1 - t0) * f64::from(i) / 999.0)
        .map(|t| (fit(t) * y_max / luminance(t) - 1.0).abs())
        .fold(0.0f64, f64::max);
    Some((c, worst))
}

/// `x` with `a x = b` by Gaussian elimination with partial pivoting; `None` if singular.
fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    for col in 0..N {
        let p = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[p][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, p);
        b.swap(col, p);
        let pivot = a[col];
        for r in col + 1..N {
            let f = a[r][col] / pivot[col];
            for (x, p) in a[r][col..].iter_mut().zip(&pivot[col..]) {
                *x -= f * p;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0f64; N];
    for r in (0..N).rev() {
        x[r] = (b[r] - (r + 1..N).map(|k| a[r][k] * x[k]).sum::<f64>()) / a[r][r];
    }
    Some(x)
}

/// What Cycles reads: the file plume's density (and flame) came from and their grids'
/// names (a frame's noise-upres file when it has one), which Cycles imports with the
/// file's transform and samples at cell centres (i + ½), so only an unplaced, cell-centred
/// `.vdb` frame whose channels share one file is the field plume renders; and a fire's
/// emission ([`cycles_emission`]).
fn cycles_scene(
    shot: &plume_cli::shot::Shot,
    volume: &Volume,
    sources: &[plume_cli::frame::ChannelSource],
    step_rate: f64,
) -> Result<serde_json::Value, CmdError> {
    let v = &shot.volume;
    let vdb = v.file.extension().and_then(|e| e.to_str()) == Some("vdb");
    if !vdb || v.placed() {
        return Err(format!(
            "the Cycles comparison needs the shot's volume to be an unplaced .vdb, not {}",
            v.file.display()
        )
        .into());
    }
    if shot.render.max_depth != 0 {
        return Err(
            "the Cycles comparison needs render.max_depth = 0 (no limit but Russian roulette)"
                .into(),
        );
    }
    if volume.center() != volume_core::VoxelCenter::Cell {
        return Err(
            "the Cycles comparison needs voxel_center = \"cell\", where Cycles puts values".into(),
        );
    }
    let source = |kind| sources.iter().find(|s| s.kind == kind);
    let density = source(ChannelKind::Density).ok_or("the shot's volume has no density")?;
    let mut grids = serde_json::json!({
        "vdb": density.path.canonicalize().unwrap_or(density.path.clone()).display().to_string(),
        "density_grid": density.grid,
        "step_rate": step_rate,
    });
    if let Some(e) = &shot.emission {
        let flame =
            source(ChannelKind::Flame).ok_or("the shot emits and its volume has no flame")?;
        if flame.path != density.path {
            return Err(format!(
                "the Cycles comparison needs the density and flame in one file ({} and {})",
                density.path.display(),
                flame.path.display()
            )
            .into());
        }
        grids["flame_grid"] = flame.grid.clone().into();
        grids["emission"] = cycles_emission(e)?;
    }
    Ok(grids)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fit Cycles' emission strength is built from follows Planck's law to 10⁻³ over
    /// the shipped fire's and explosion's ranges and Blender's default one, at temperatures off
    /// its nodes too (without its 1/T² term it was 1.2% off on the fire's range).
    #[test]
    fn the_luminance_fit_follows_plancks_law_over_a_flames_range() {
        for (t0, t1) in [(800.0, 3200.0), (1500.0, 3000.0), (1500.0, 4200.0)] {
            let (c, worst) = luminance_fit(t0, t1).expect("fit");
            assert!(worst < 1e-3, "{t0}–{t1} K: {worst}");
            // The same, evaluated here at temperatures off the fit's nodes.
            for t in [t0 + 1.3, 0.5 * (t0 + t1) + 0.7, t1 - 2.9] {
                let fit: f64 = (0..5).map(|k| c[k] * fit_basis(t)[k]).sum::<f64>().exp();
                let exact = luminance(t) / luminance(t1);
                assert!(
                    (fit / exact - 1.0).abs() < 1e-3,
                    "{t} K: {fit} against {exact}"
                );
            }
        }
    }

    #[test]
    fn solve_inverts_a_system_that_needs_pivoting() {
        let a = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]];
        let x = [1.5, -2.0, 0.25];
        let b: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| a[i][j] * x[j]).sum());
        let got = solve(a, b).expect("regular");
        for (g, w) in got.iter().zip(x) {
            assert!((g - w).abs() < 1e-12, "{got:?}");
        }
        assert!(solve([[1.0, 2.0], [2.0, 4.0]], [1.0, 2.0]).is_none());
    }
}
