//! Motion blur: emission estimators under a shutter, time-resolved voxels, frame
//! interpolation and the shipped explosion's motion.

use super::{assert_blocks_agree, block_stats, fire_body, plume, shot, smoke_body, tmp};
use plume_tests::data;

#[test]
fn a_burning_frame_blurred_over_a_shutter_agrees_between_emission_estimators() {
    // The fire frame over a half-frame shutter, flame and temperature moving with the smoke:
    // collision gathering and NEE (whose emitter must cover where the flame goes) agree per
    // block, six seeds each, for time-resolved voxels and for Eulerian blur.
    // (integrator/tests/motion.rs checks fast motion analytically. Over long shutters NEE's
    // emitter, built from each voxel's maximum over the shutter, matches the emission at any
    // one time poorly and its fireflies outgrow six seeds: over a two-frame shutter it
    // agrees only when measured over 20 seeds.)
    let dir = tmp("fire_blur");
    let blurred = |seed: u64, estimator: &str, mode: &str| {
        format!(
            "{}\n[motion_blur]\nmode = \"{mode}\"\nsub_frames = 9\n",
            fire_body(&dir, seed, "delta", estimator)
                .replace("height = 48", "height = 48\nshutter = [-0.25, 0.25]")
        )
    };
    for mode in ["advected", "eulerian"] {
        let collision = block_stats(&dir, |seed| blurred(seed, "collision", mode));
        let nee = block_stats(&dir, |seed| blurred(seed, "nee", mode));
        assert_blocks_agree(&collision, &nee, &format!("{mode}, nee"));
    }
}

#[test]
fn time_resolved_blur_renders_the_static_frame_when_closed_and_suits_every_tracker() {
    // `advected` motion blur with the shutter closed at the cached frame: every voxel's
    // curve is its own value, the kd-tree is rebuilt from the curves' bounds, and the image
    // must match the static render (block means, six seeds each).
    let dir = tmp("advected");
    let still = block_stats(&dir, |seed| smoke_body(&dir, &format!("seed = {seed}")));
    let resolved = block_stats(&dir, |seed| {
        format!(
            "{}\n[motion_blur]\nmode = \"advected\"\nsub_frames = 3\n",
            smoke_body(&dir, &format!("seed = {seed}"))
        )
    });
    assert_blocks_agree(&still, &resolved, "advected, shutter closed");
    // Over a half-frame shutter, regular tracking on the curves at each path's time (its
    // voxel walk covering the shutter) agrees with delta tracking.
    let blurred = |seed: u64, tracking: &str| {
        format!(
            "{}\n[motion_blur]\nmode = \"advected\"\nsub_frames = 5\n",
            smoke_body(&dir, &format!("seed = {seed}\ntracking = \"{tracking}\""))
                .replace("height = 48", "height = 48\nshutter = [-0.25, 0.25]")
        )
    };
    let delta = block_stats(&dir, |seed| blurred(seed, "delta"));
    let regular = block_stats(&dir, |seed| blurred(seed, "regular"));
    assert_blocks_agree(&delta, &regular, "advected, regular tracking");
}

#[test]
fn frame_interpolation_at_the_next_frames_time_renders_the_next_frame() {
    // `interpolated` motion blur of smoke frame 20 with the shutter closed at +1 frame: every
    // voxel's curve ends at its value in frame 21, so the image must match the static render
    // of frame 21 (block means, six seeds each) though the kd-tree is built from the curves.
    let dir = tmp("interpolated");
    let next = block_stats(&dir, |seed| {
        smoke_body(&dir, &format!("seed = {seed}")).replace("0020.vdb", "0021.vdb")
    });
    let interpolated = block_stats(&dir, |seed| {
        format!(
            "{}\n[motion_blur]\nmode = \"interpolated\"\n",
            smoke_body(&dir, &format!("seed = {seed}"))
                .replace("height = 48", "height = 48\nshutter = [1.0, 1.0]")
        )
    });
    assert_blocks_agree(&next, &interpolated, "interpolated at +1 frame");
    // A shutter reaching a frame that is not there names its file.
    let body = format!(
        "{}\n[motion_blur]\nmode = \"interpolated\"\n",
        smoke_body(&dir, "").replace("height = 48", "height = 48\nshutter = [-0.25, 0.25]")
    );
    let r = plume(&["render", shot(&dir, &body).to_str().expect("utf-8")]);
    assert!(!r.status.success());
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        e.contains("fluid_data_0019.vdb: cannot read: no such file"),
        "{e}"
    );
}

#[test]
fn the_shipped_explosion_moves_over_a_half_frame_shutter() {
    // Frame 7's density advected over a 180° shutter (the explosion_blur shot's settings):
    // the smoke reaches voxels it does not fill at the frame, and the curves vary in time.
    use volume_core::temporal::{advect_channel, AdvectSettings, Tolerance};
    let (v, _) = plume_cli::frame::load_frame(
        &data().join("explosion/fluid_data_0007.vdb"),
        &plume_cli::frame::FrameSettings::default(),
    )
    .expect("frame 7");
    let density = v
        .channel(volume_core::ChannelKind::Density)
        .expect("density");
    let at_frame = density
        .active_voxels_iter()
        .filter(|(_, c)| c[0] > 0.0)
        .count() as u64;
    let size = v
        .channel(volume_core::ChannelKind::Velocity)
        .expect("velocity")
        .transform()
        .voxel_size()
        .x;
    let settings = AdvectSettings {
        shutter: [-0.25, 0.25],
        sub_frames: 17,
        max_step_voxels: 1.0,
        scale: (size * 0.1 * 25.0 / 24.0) as f32,
        tolerance: Tolerance {
            absolute: 1e-4,
            relative: 0.01,
        },
    };
    let (tc, report) =
        advect_channel(&v, volume_core::ChannelKind::Density, &settings).expect("advect");
    assert!(
        report.voxels > at_frame * 11 / 10,
        "{report:?}: {at_frame} voxels at the frame"
    );
    assert!(report.max_displacement_voxels > 4.0, "{report:?}");
    // Curves that change: more than one kept sample on most voxels, fewer than all.
    assert!(report.kept_samples > 3 * report.voxels, "{report:?}");
    assert!(report.kept_samples < report.raw_samples, "{report:?}");
    // At the frame's time the curves give back the frame.
    let mut worst = 0.0f32;
    for (vx, c) in density.active_voxels_iter() {
        worst = worst.max((tc.voxel_at(vx, 0.0) - c[0]).abs());
    }
    assert!(
        worst < 0.01,
        "curves at time 0 differ from the frame by {worst}"
    );
}
