//! `plume_volume_fit_kdtree`: the kd-tree a host fits to its collision rates is the tree
//! `KdParams::for_rates` builds (the one `plume render` fits to a shot), interval for
//! interval; without a fit it is the default tree; a fit after the tree's first use, or on
//! an asset that stores its tree, is refused and changes nothing.

use std::path::{Path, PathBuf};

use volume_core::bounds::CellBounds;
use volume_core::walk::{GlobalBound, KdParams, KdTree, MajorantWalk, Structure};
use volume_core::{Asset, Mix, Volume, WorldRay};

/// The smoke frame, written as an asset holding only `structures`.
fn asset(
    structures: impl Fn(&CellBounds) -> Vec<Structure>,
    name: &str,
) -> (plume_tests::Scratch, PathBuf, Volume) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let vdb = root.join("data/smoke/fluid_data_0020.vdb");
    let load = || {
        vdb_frame::load_frame(&vdb, &vdb_frame::FrameSettings::default())
            .expect("smoke frame")
            .0
    };
    let volume = load();
    let cells = CellBounds::new(&volume);
    let dir = plume_tests::Scratch::new(&format!("capi-fit-{name}"));
    let path = dir.join(name);
    Asset {
        structures: structures(&cells),
        volume,
        temporal: None,
        metadata: vec![],
    }
    .write(&path)
    .expect("write asset");
    (dir, path, load())
}

/// Rays through the plume, in several directions.
fn rays() -> Vec<plume::PlumeRay> {
    (0..24)
        .map(|i| {
            let a = i as f32 * 0.7;
            let dir = glam::Vec3::new(a.cos(), a.sin(), 0.3 * (1.3 * a).sin()).normalize();
            let centre = glam::Vec3::new(1.48, 1.48, 1.2);
            plume::PlumeRay {
                origin: (centre - 3.0 * dir).to_array(),
                dir: dir.to_array(),
                t_min: 0.0,
                t_max: f32::INFINITY,
                time: 0.0,
            }
        })
        .collect()
}

/// The kd-tree's intervals of `ray` through the C ABI.
///
/// # Safety
/// `v` is a live volume handle.
unsafe fn c_intervals(v: *mut plume::PlumeVolume, ray: &plume::PlumeRay) -> Vec<[f32; 4]> {
    let mix = plume::PlumeMix {
        density: 1.0,
        flame: 1.0,
    };
    let mut buf = vec![std::mem::zeroed::<plume::PlumeInterval>(); 4096];
    let mut n = 0usize;
    assert_eq!(
        plume::plume_intervals_collect(v, 2, &mix, ray, buf.as_mut_ptr(), buf.len(), &mut n),
        plume::PlumeStatus::Ok
    );
    buf[..n]
        .iter()
        .map(|i| [i.t0, i.t1, i.majorant, i.minorant])
        .collect()
}

/// The intervals of `ray` through `tree`, built in Rust.
fn rust_intervals(volume: &Volume, tree: &KdTree, ray: &plume::PlumeRay) -> Vec<[f32; 4]> {
    let world = WorldRay {
        origin: glam::Vec3::from(ray.origin).as_dvec3(),
        dir: glam::Vec3::from(ray.dir).as_dvec3(),
    };
    let Some(wr) = volume.walk_ray(&world) else {
        return Vec::new();
    };
    tree.walk(&wr, ray.t_min, ray.t_max, Mix::SUM)
        .map(|i| [i.t0, i.t1, i.majorant, i.minorant])
        .collect()
}

fn open(path: &Path) -> *mut plume::PlumeVolume {
    let c = std::ffi::CString::new(path.display().to_string()).expect("path");
    let mut v = std::ptr::null_mut();
    // SAFETY: a NUL-terminated path and a writable out pointer.
    assert_eq!(
        unsafe { plume::plume_volume_open(c.as_ptr(), &mut v) },
        plume::PlumeStatus::Ok
    );
    v
}

fn last_error() -> String {
    // SAFETY: plume_last_error returns a NUL-terminated string owned by this thread.
    unsafe { std::ffi::CStr::from_ptr(plume::plume_last_error()) }
        .to_string_lossy()
        .into_owned()
}

#[test]
fn a_fitted_kd_tree_is_the_tree_built_for_the_hosts_rates() {
    let (_dir, path, volume) = asset(
        |c| vec![Structure::Global(GlobalBound::build(c))],
        "global.plume",
    );
    let cells = CellBounds::new(&volume);
    let edge = volume
        .reference()
        .expect("a channel")
        .transform()
        .min_voxel_edge() as f32;
    // A thick look: σ_t 400 per metre on the smoke, 60 on the flame.
    let rates = [400.0, 60.0];
    let fitted = KdTree::build(
        &cells,
        KdParams::for_rates(rates, edge).expect("valid rates"),
    );
    let default = KdTree::build(&cells, KdParams::default());
    assert_ne!(
        fitted.leaf_count(),
        default.leaf_count(),
        "the look must ask for another tree, or this test shows nothing"
    );
    let (fit, plain) = (open(&path), open(&path));
    // SAFETY: live handles, released at the end.
    unsafe {
        assert_eq!(
            plume::plume_volume_fit_kdtree(fit, rates[0], rates[1]),
            plume::PlumeStatus::Ok,
            "{}",
            last_error()
        );
        let (mut same_fit, mut same_plain, mut total) = (0, 0, 0);
        for ray in rays() {
            let want_fit = rust_intervals(&volume, &fitted, &ray);
            let want_plain = rust_intervals(&volume, &default, &ray);
            total += 1;
            same_fit += usize::from(c_intervals(fit, &ray) == want_fit);
            same_plain += usize::from(c_intervals(plain, &ray) == want_plain);
        }
        assert_eq!(same_fit, total, "fitted volume's intervals");
        assert_eq!(same_plain, total, "unfitted volume's intervals");
        // Once used, the tree stays: a second fit is refused and changes nothing.
        assert_eq!(
            plume::plume_volume_fit_kdtree(plain, rates[0], rates[1]),
            plume::PlumeStatus::InvalidArgument
        );
        assert!(last_error().contains("already built"), "{}", last_error());
        let ray = &rays()[3];
        assert_eq!(
            c_intervals(plain, ray),
            rust_intervals(&volume, &default, ray)
        );
        assert_eq!(plume::plume_volume_release(fit), plume::PlumeStatus::Ok);
        assert_eq!(plume::plume_volume_release(plain), plume::PlumeStatus::Ok);
    }
}

#[test]
fn a_stored_kd_tree_is_not_refitted_and_bad_rates_are_refused_by_name() {
    let (_dir, path, _) = asset(
        |c| vec![Structure::KdTree(KdTree::build(c, KdParams::default()))],
        "kd.plume",
    );
    let v = open(&path);
    // SAFETY: a live handle, released at the end.
    unsafe {
        assert_eq!(
            plume::plume_volume_fit_kdtree(v, 100.0, 0.0),
            plume::PlumeStatus::InvalidArgument
        );
        assert!(last_error().contains("already built"), "{}", last_error());
        for (d, f, needle) in [
            (f32::NAN, 1.0, "density_rate"),
            (1.0, -2.0, "flame_rate"),
            (f32::INFINITY, 0.0, "density_rate"),
            (0.0, 0.0, "both 0"),
        ] {
            assert_eq!(
                plume::plume_volume_fit_kdtree(v, d, f),
                plume::PlumeStatus::InvalidArgument
            );
            assert!(last_error().contains(needle), "{d}, {f}: {}", last_error());
        }
        assert_eq!(
            plume::plume_volume_fit_kdtree(std::ptr::null(), 1.0, 1.0),
            plume::PlumeStatus::NullArgument
        );
        assert_eq!(plume::plume_volume_release(v), plume::PlumeStatus::Ok);
    }
}
