//! `plume bench motion`: time-resolved voxels \[Wre16\] against Eulerian blur \[KK07\] and the
//! static frame, on one shot's frames, in one run: storage against keeping every sub-frame,
//! compression error, build time, render time, and RMSE against a ground truth averaged
//! from static renders of advected sub-frame volumes at stratified shutter times; frame
//! interpolation between the neighbouring frames' files (the labelled baseline) beside them.

use std::process::ExitCode;
use std::time::Instant;

use volume_core::temporal::{advect_channel, AdvectSettings, Tolerance};
use volume_core::{ChannelKind, Volume};

use super::super::CmdError;
use crate::cmd::render::{render_film, render_film_with};
use plume_cli::frame::load_frame;

pub(super) fn motion(
    path: &std::path::Path,
    sets: &[plume_cli::overrides::Override],
    frames: &[std::path::PathBuf],
    spp: u32,
    truth_states: u32,
    truth_spp: u32,
    width: u32,
) -> Result<ExitCode, CmdError> {
    let base = super::render::load_resized(path, sets, width)?;
    let mb = base
        .motion_blur
        .clone()
        .ok_or_else(|| format!("{}: the shot has no [motion_blur]", path.display()))?;
    let shutter = base.camera.shutter;
    println!(
        "{}: {}x{}, shutter {:?} frames, {} sub-frames, tolerance {} relative; {spp} spp; truth: {truth_states} static sub-frame renders, {truth_spp} spp in all; {} threads",
        path.display(),
        base.camera.width,
        base.camera.height,
        shutter,
        mb.sub_frames,
        mb.tolerance,
        rayon::current_num_threads()
    );
    println!(
        "  {:<22} {:>8} {:>9} {:>9} {:>8} {:>9} {:>9} {:>8} | {:>7} {:>7} {:>7} {:>7} | {:>9} {:>9} {:>9} {:>9}",
        "frame", "voxels", "static MB", "curves MB", "×static", "all-sub MB", "max err", "build s",
        "static s", "euler s", "advect s", "interp s", "RMSE stat", "RMSE eul", "RMSE adv", "RMSE int"
    );
    for frame in frames {
        let mut shot = base.clone();
        shot.volume.file = frame.clone();
        let settings = crate::cmd::render::frame_settings(&shot.volume);
        let (volume, _) = load_frame(frame, &settings)?;
        let density = volume
            .channel(ChannelKind::Density)
            .ok_or_else(|| format!("{}: no density", frame.display()))?;
        let vel = volume
            .channel(ChannelKind::Velocity)
            .ok_or_else(|| format!("{}: no velocity", frame.display()))?;
        // The shot's settings, and the exact frozen states of the truth beside them.
        let shot_settings = crate::cmd::render::advect_settings(shutter, &mb, vel);
        let adv = |settings: AdvectSettings| {
            advect_channel(&volume, ChannelKind::Density, &settings)
                .map_err(|e| format!("{}: {e}", frame.display()))
        };
        let t0 = Instant::now();
        let (tc, report) = adv(shot_settings)?;
        let build = t0.elapsed().as_secs_f64();
        let static_bytes = density.bytes() as f64;
        // Every sub-frame kept: one static channel per sub-frame state.
        let all_sub = static_bytes * f64::from(mb.sub_frames);
        let (max_err, _) = tc.compression_error();

        // Ground truth: static renders of the advected field frozen at stratified times.
        let exact = Tolerance {
            absolute: 0.0,
            relative: 0.0,
        };
        let mut truth: Option<Vec<[f64; 3]>> = None;
        for k in 0..truth_states {
            let t = shutter[0] + (shutter[1] - shutter[0]) * (k as f32 + 0.5) / truth_states as f32;
            let (state, _) = adv(AdvectSettings {
                shutter: [t, t],
                sub_frames: 2,
                tolerance: exact,
                ..shot_settings
            })?;
            let frozen = state.frozen(t)?;
            let v = Volume::new(vec![frozen], volume.lookup(), volume.center())?;
            let mut s = shot.clone();
            s.motion_blur = None;
            s.camera.shutter = [t, t];
            s.render.spp = (truth_spp / truth_states).max(1);
            s.render.seed = 1000 + u64::from(k);
            let r = render_film_with(path, &s, false, Some(v))?;
            let img = super::film_rgb(&r.film);
            let acc = truth.get_or_insert_with(|| vec![[0.0; 3]; img.len()]);
            for (a, p) in acc.iter_mut().zip(&img) {
                for c in 0..3 {
                    a[c] += f64::from(p[c]) / f64::from(truth_states);
                }
            }
        }
        let truth: Vec<[f32; 3]> = truth
            .unwrap_or_default()
            .iter()
            .map(|p| p.map(|x| x as f32))
            .collect();

        let run = |mode: Option<&str>| -> Result<(f64, f64), CmdError> {
            let mut s = shot.clone();
            s.render.spp = spp;
            s.render.seed = 1;
            match mode {
                None => s.motion_blur = None,
                Some(m) => {
                    if let Some(b) = s.motion_blur.as_mut() {
                        b.mode = m.to_string();
                    }
                }
            }
            let r = render_film(path, &s, false)?;
            Ok((r.secs, super::rmse(&super::film_rgb(&r.film), &truth)))
        };
        let (ts, es) = run(None)?;
        let (te, ee) = run(Some("eulerian"))?;
        let (ta, ea) = run(Some("advected"))?;
        // Frame interpolation (the labelled baseline) between the neighbouring frames' files.
        let (ti, ei) = run(Some("interpolated"))?;
        let name = frame
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        println!(
            "  {:<22} {:>8} {:>9.3} {:>9.3} {:>7.2}x {:>9.3} {:>9.5} {:>8.2} | {:>7.2} {:>7.2} {:>7.2} {:>7.2} | {:>9.5} {:>9.5} {:>9.5} {:>9.5}",
            name,
            report.voxels,
            static_bytes / 1e6,
            tc.bytes() as f64 / 1e6,
            tc.bytes() as f64 / static_bytes,
            all_sub / 1e6,
            max_err,
            build,
            ts,
            te,
            ta,
            ti,
            es,
            ee,
            ea,
            ei
        );
    }
    Ok(ExitCode::SUCCESS)
}
