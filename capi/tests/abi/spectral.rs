//! Hero-wavelength MIS through the C ABI: the PDF ratios of `plume_free_flight_spectral` and
//! `plume_transmittance_spectral`, combined by the balance heuristic over heroes chosen
//! uniformly among the wavelengths, must give every wavelength its own transmittance on a
//! shipped frame (exact by the voxel walk, an independent estimator).

use std::path::Path;

use glam::DVec3;
use integrator::rng::Pcg32;
use integrator::track::optical_depth;
use volume_core::bounds::CellBounds;
use volume_core::walk::{KdParams, KdTree, Structure, VoxelGrid};
use volume_core::{Asset, Mix, WorldRay};

// The integrator's statistical test helpers (`mean_and_error`), shared rather than copied.
use crate::common::mean_and_error;

#[test]
fn spectral_flights_and_shadow_rays_give_every_wavelength_its_transmittance() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = plume_tests::Scratch::new("capi-spectral");
    let vdb = root.join("data/smoke/fluid_data_0020.vdb");
    let (volume, _) =
        vdb_frame::load_frame(&vdb, &vdb_frame::FrameSettings::default()).expect("smoke frame");
    let cells = CellBounds::new(&volume);
    let grid = VoxelGrid::build(&cells);
    // Through the plume along x (unit direction: σ_t per world unit is per unit t).
    let (origin, dir_w) = (DVec3::new(-1.0, 1.48, 1.2), DVec3::X);
    let wr = volume
        .walk_ray(&WorldRay { origin, dir: dir_w })
        .expect("the ray meets the frame");
    let depth = optical_depth(&grid, &volume, &wr, 0.0, f32::INFINITY, Mix::DENSITY, None);
    assert!(depth > 0.05, "the ray should cross smoke: ∫ρ = {depth}");
    // Four wavelengths' σ_t, from optical depth 0.25 to 2 along the ray.
    let base = (0.5 / depth) as f32;
    let sigma = [base, 0.5 * base, 2.0 * base, 4.0 * base];
    let path = dir.join("smoke_0020.plume");
    Asset {
        structures: vec![Structure::KdTree(KdTree::build(
            &cells,
            KdParams::default(),
        ))],
        volume,
        temporal: None,
        metadata: vec![],
    }
    .write(&path)
    .expect("write asset");
    let cpath = std::ffi::CString::new(path.display().to_string()).expect("path");
    let ray = plume::PlumeRay {
        origin: origin.as_vec3().to_array(),
        dir: dir_w.as_vec3().to_array(),
        t_min: 0.0,
        t_max: f32::INFINITY,
        time: 0.0,
    };
    // SAFETY: valid pointers and a handle released at the end.
    unsafe {
        let mut v = std::ptr::null_mut();
        assert_eq!(
            plume::plume_volume_open(cpath.as_ptr(), &mut v),
            plume::PlumeStatus::Ok
        );
        let mut random = std::mem::zeroed::<plume::PlumeRandom>();
        assert_eq!(
            plume::plume_random_seed(&mut random, 3, 7),
            plume::PlumeStatus::Ok
        );
        let mut pick = Pcg32::new(11, 5);
        for j in 0..4 {
            let truth = (-f64::from(sigma[j]) * depth).exp();
            // The hero: each wavelength with probability ¼, as hero rotation gives it.
            let hero = |pick: &mut Pcg32| {
                let h = ((pick.next_f32() * 4.0) as usize).min(3);
                let medium = plume::PlumeMedium {
                    sigma_t: sigma[h],
                    mix: plume::PlumeMix {
                        density: 1.0,
                        flame: 0.0,
                    },
                };
                (medium, sigma.map(|s| s / sigma[h]))
            };
            let mean = |r: &[f32; 4]| f64::from(r.iter().sum::<f32>() / 4.0);
            let (shadow, se_s) = mean_and_error(20_000, || {
                let (medium, scales) = hero(&mut pick);
                let (mut product, mut ratios) = (0.0f32, [0.0f32; 4]);
                assert_eq!(
                    plume::plume_transmittance_spectral(
                        v,
                        2,
                        &medium,
                        &ray,
                        &mut random,
                        scales.as_ptr(),
                        4,
                        &mut product,
                        ratios.as_mut_ptr(),
                    ),
                    plume::PlumeStatus::Ok
                );
                f64::from(product * ratios[j]) / mean(&ratios)
            });
            let (escape, se_f) = mean_and_error(20_000, || {
                let (medium, scales) = hero(&mut pick);
                let mut f = std::mem::zeroed::<plume::PlumeFlight>();
                let mut ratios = [0.0f32; 4];
                assert_eq!(
                    plume::plume_free_flight_spectral(
                        v,
                        2,
                        (j % 2) as u32, // delta and decomposition tracking
                        &medium,
                        &ray,
                        &mut random,
                        scales.as_ptr(),
                        4,
                        &mut f,
                        ratios.as_mut_ptr(),
                    ),
                    plume::PlumeStatus::Ok
                );
                f64::from(1 - f.collided) * f64::from(ratios[j]) / mean(&ratios)
            });
            assert!(
                (shadow - truth).abs() < 4.0 * se_s + 1e-3,
                "wavelength {j}: shadow rays {shadow} vs exact {truth} (σ̂ {se_s})"
            );
            assert!(
                (escape - truth).abs() < 4.0 * se_f + 1e-3,
                "wavelength {j}: flights' escape {escape} vs exact {truth} (σ̂ {se_f})"
            );
        }
        assert_eq!(plume::plume_volume_release(v), plume::PlumeStatus::Ok);
    }
}
