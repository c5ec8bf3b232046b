//! The C side of the ABI: the example host, an 8-thread stress test and every error path,
//! compiled with the system C compiler against libplume (static and shared, found through
//! the pkg-config file) and run; one run under valgrind memcheck.

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{DVec3, Vec3};
use integrator::rng::Pcg32;
use integrator::track::{residual_ratio_tracking_in, Control, Extinction, SingleRay};
use volume_core::bounds::CellBounds;
use volume_core::walk::{GlobalBound, KdParams, KdTree, Structure, SuperVoxelGrid};
use volume_core::{Asset, ChannelKind, Mix, WorldRay};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// target/<profile>/deps, where libplume.a and libplume.so are: cargo compiles a library
/// once with every crate type it lists, so the unit this test binary links as an rlib also
/// wrote the C libraries, from the same sources and with the same features (a feature change
/// rebuilds them; `the_shared_library_links_openvdb_only_with_the_vdb_feature` checks it).
fn lib_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    let dir = exe.parent().expect("target/<profile>/deps").to_path_buf();
    assert!(
        dir.join("libplume.so").is_file() && dir.join("libplume.a").is_file(),
        "cargo wrote no libplume.so and libplume.a beside {}",
        exe.display()
    );
    dir
}

/// The test's scratch folder (removed when it passes, kept when it fails).
fn scratch(name: &str) -> plume_tests::Scratch {
    plume_tests::Scratch::new(&format!("capi-{}-{name}", cfg!(feature = "vdb") as u8))
}

/// A `.plume` asset of the shipped fire frame 24 (density, temperature and flame; no
/// velocity, so the error paths have a missing channel) with all three structures.
fn fire_asset(dir: &Path) -> PathBuf {
    let vdb = root().join("data/fire/fluid_data_0024.vdb");
    let settings = vdb_frame::FrameSettings {
        map: vdb_frame::GridMap::mantaflow().only(&[
            ChannelKind::Density,
            ChannelKind::Temperature,
            ChannelKind::Flame,
        ]),
        ..Default::default()
    };
    let (volume, _) = vdb_frame::load_frame(&vdb, &settings).expect("fire frame");
    let cells = CellBounds::new(&volume);
    let structures = vec![
        Structure::Global(GlobalBound::build(&cells)),
        Structure::SuperVoxel(SuperVoxelGrid::build(&cells, 8)),
        Structure::KdTree(KdTree::build(&cells, KdParams::default())),
    ];
    let path = dir.join("fire_0024.plume");
    Asset {
        volume,
        structures,
        temporal: None,
        metadata: vec![("source".into(), vdb.display().to_string())],
    }
    .write(&path)
    .expect("write asset");
    path
}

/// VDB libraries a static link of a `vdb`-feature libplume needs.
const VDB_LIBS: &str = "-lopenvdb -ltbb -lImath-3_1 -lstdc++";

/// A pkg-config directory whose plume.pc and plume-static.pc point at `libdir` (from
/// capi/plume.pc.in, as the install script fills it in).
fn pkg_config_dir(dir: &Path, libdir: &Path) -> PathBuf {
    let template =
        std::fs::read_to_string(root().join("capi/plume.pc.in")).expect("capi/plume.pc.in");
    let pc = template
        .replace("@PREFIX@", &libdir.display().to_string())
        .replace("@LIBDIR@", &libdir.display().to_string())
        .replace(
            "@INCLUDEDIR@",
            &root().join("capi/include").display().to_string(),
        )
        .replace("@VERSION@", env!("CARGO_PKG_VERSION"))
        .replace(
            "@VDB_LIBS@",
            if cfg!(feature = "vdb") { VDB_LIBS } else { "" },
        );
    let pcdir = dir.join("pkgconfig");
    std::fs::create_dir_all(&pcdir).expect("pkgconfig dir");
    for (name, libs) in [
        ("plume", "-L${libdir} -lplume"),
        ("plume-static", "${libdir}/libplume.a"),
    ] {
        std::fs::write(pcdir.join(format!("{name}.pc")), pc.replace("@LIBS@", libs))
            .expect("plume.pc");
    }
    pcdir
}

/// Compiles `source` into `dir/name`, linked with libplume.a (`pkg-config --static
/// plume-static`) or libplume.so (`pkg-config plume`).
fn compile(source: &Path, dir: &Path, name: &str, link_static: bool, defines: &[&str]) -> PathBuf {
    let pcdir = pkg_config_dir(&dir.join(format!("{name}-pc")), &lib_dir());
    let mut pc = Command::new("pkg-config");
    pc.env("PKG_CONFIG_PATH", &pcdir)
        .args(["--cflags", "--libs"]);
    if link_static {
        pc.args(["--static", "plume-static"]);
    } else {
        pc.arg("plume");
    }
    let flags = pc.output().expect("pkg-config runs");
    assert!(
        flags.status.success(),
        "pkg-config: {}",
        String::from_utf8_lossy(&flags.stderr)
    );
    let flags = String::from_utf8(flags.stdout).expect("flags");
    let exe = dir.join(name);
    let out = Command::new("cc")
        .args([
            "-std=c11",
            "-O2",
            "-g",
            "-ffp-contract=off",
            "-Wall",
            "-Wextra",
            "-Werror",
        ])
        .args(defines)
        .arg(source)
        .arg("-o")
        .arg(&exe)
        .args(flags.split_whitespace())
        .args(["-lpthread", "-lm"])
        .output()
        .expect("cc runs");
    assert!(
        out.status.success(),
        "cc {}: {}",
        source.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

/// A scratch directory, the fire asset in it, and the C program `source` compiled there.
fn setup(
    name: &str,
    source: &str,
    link_static: bool,
    defines: &[&str],
) -> (plume_tests::Scratch, PathBuf, PathBuf) {
    let dir = scratch(name);
    let asset = fire_asset(&dir);
    let exe = compile(&root().join(source), &dir, name, link_static, defines);
    (dir, asset, exe)
}

/// `-DPLUME_TEST_VDB` when the library has `.vdb` support.
fn vdb_defines() -> &'static [&'static str] {
    if cfg!(feature = "vdb") {
        &["-DPLUME_TEST_VDB"]
    } else {
        &[]
    }
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().expect("program runs");
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn read_pfm(path: &Path) -> (usize, usize, Vec<f32>) {
    let bytes = std::fs::read(path).expect("pfm");
    let mut lines = 0;
    let mut header_end = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\n' {
            lines += 1;
            if lines == 3 {
                header_end = i + 1;
                break;
            }
        }
    }
    let header = String::from_utf8_lossy(&bytes[..header_end]);
    let dims: Vec<usize> = header
        .lines()
        .nth(1)
        .expect("dims")
        .split_whitespace()
        .map(|s| s.parse().expect("dim"))
        .collect();
    let (w, h) = (dims[0], dims[1]);
    let floats: Vec<f32> = bytes[header_end..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    assert_eq!(floats.len(), w * h);
    // Bottom row first: flip to top-down.
    let mut img = vec![0.0; w * h];
    for j in 0..h {
        img[j * w..(j + 1) * w].copy_from_slice(&floats[(h - 1 - j) * w..(h - j) * w]);
    }
    (w, h, img)
}

/// The example host's image computed through the Rust API directly (same rays, same
/// random streams, same estimator and structure).
fn rust_image(asset: &Path, w: usize, h: usize, spp: usize, sigma_t: f32) -> Vec<f32> {
    let a = Asset::read(asset).expect("asset");
    let kd = a
        .structures
        .iter()
        .find(|s| s.kind() == "kdtree")
        .expect("kd-tree");
    // The world box, through the ABI's own query (what the host reads).
    let mut info = std::mem::MaybeUninit::<plume::PlumeVolumeInfo>::uninit();
    let path = std::ffi::CString::new(asset.display().to_string()).expect("path");
    let mut v = std::ptr::null_mut();
    // SAFETY: valid pointers; the handle is released below.
    let info = unsafe {
        assert_eq!(
            plume::plume_volume_open(path.as_ptr(), &mut v),
            plume::PlumeStatus::Ok
        );
        assert_eq!(
            plume::plume_volume_info(v, info.as_mut_ptr()),
            plume::PlumeStatus::Ok
        );
        plume::plume_volume_release(v);
        info.assume_init()
    };
    let (lo, hi) = (info.world_min, info.world_max);
    let ext = Extinction::new(&a.volume, Mix::DENSITY, sigma_t);
    let mut img = vec![0.0f32; w * h];
    for j in 0..h {
        for i in 0..w {
            let x = lo[0] + (i as f32 + 0.5) / w as f32 * (hi[0] - lo[0]);
            let z = hi[2] - (j as f32 + 0.5) / h as f32 * (hi[2] - lo[2]);
            let world = WorldRay {
                origin: Vec3::new(x, lo[1] - 1.0, z).as_dvec3(),
                dir: DVec3::Y,
            };
            let walk = a.volume.walk_ray(&world).expect("walk ray");
            let m = SingleRay::new(kd, &ext, &walk);
            let mut rng = Pcg32::new(7, (j * w + i) as u64);
            let mut sum = 0.0f32;
            for _ in 0..spp {
                sum += residual_ratio_tracking_in(&m, Control::Zero, 0.0, 1.0e30, &mut rng).value;
            }
            img[j * w + i] = sum / spp as f32;
        }
    }
    img
}

#[test]
fn the_c_host_renders_the_rust_image_bit_for_bit() {
    let (dir, asset, host) = setup("host", "capi/examples/transmittance.c", true, &[]);
    let (w, h, spp) = (48, 80, 8);
    let render = |threads: &str| {
        let pfm = dir.join(format!("t{threads}.pfm"));
        let said = run(Command::new(&host).args([
            asset.as_os_str(),
            pfm.as_os_str(),
            "48".as_ref(),
            "80".as_ref(),
            threads.as_ref(),
            "8".as_ref(),
            "20".as_ref(),
        ]));
        assert!(said.contains("mean transmittance"), "{said}");
        read_pfm(&pfm)
    };
    let (pw, ph, c_img) = render("4");
    assert_eq!((pw, ph), (w, h));
    let r_img = rust_image(&asset, w, h, spp, 20.0);
    let differ = c_img
        .iter()
        .zip(&r_img)
        .filter(|(a, b)| a.to_bits() != b.to_bits())
        .count();
    assert_eq!(differ, 0, "{differ} of {} pixels differ", w * h);
    // A real image: clear sky at the border, dense smoke somewhere.
    let min = c_img.iter().copied().fold(1.0f32, f32::min);
    assert_eq!(c_img[0], 1.0, "the corner ray misses the smoke");
    assert!(min < 0.2, "the densest pixel lets {min} through");
    // Threads do not change the image.
    assert_eq!(render("1").2, c_img);
}

#[test]
fn eight_threads_on_shared_handles_agree_with_one() {
    let (_dir, asset, exe) = setup("stress", "capi/tests/c/stress.c", true, &[]);
    let said = run(Command::new(&exe).arg(&asset));
    assert!(said.contains("agree"), "{said}");
}

/// Bad files for the error paths: a truncated asset and a foreign file.
fn bad_files(dir: &Path, asset: &Path) -> (PathBuf, PathBuf) {
    let bytes = std::fs::read(asset).expect("asset");
    let truncated = dir.join("truncated.plume");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).expect("truncated");
    let foreign = root().join("data/fire/fluid_data_0025.vdb");
    (truncated, foreign)
}

#[test]
fn every_error_path_from_c_reports_and_does_not_crash() {
    // Linked against libplume.so this time.
    let (dir, asset, exe) = setup("errors", "capi/tests/c/errors.c", false, vdb_defines());
    let (truncated, foreign) = bad_files(&dir, &asset);
    let said = run(Command::new(&exe)
        .env("LD_LIBRARY_PATH", lib_dir())
        .args([&asset, &truncated, &foreign])
        .arg("slow"));
    assert!(said.contains("error paths checked"), "{said}");
    // The header is valid C++ too.
    let out = Command::new("c++")
        .args([
            "-std=c++17",
            "-fsyntax-only",
            "-Wall",
            "-Werror",
            "-x",
            "c++",
        ])
        .arg(root().join("capi/include/plume.h"))
        .output()
        .expect("c++ runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn valgrind_memcheck_is_clean() {
    let (dir, asset, host) = setup("valgrind", "capi/examples/transmittance.c", true, &[]);
    let (truncated, foreign) = bad_files(&dir, &asset);
    let errors = compile(
        &root().join("capi/tests/c/errors.c"),
        &dir,
        "errors",
        true,
        vdb_defines(),
    );
    let valgrind = |args: &[&std::ffi::OsStr]| {
        run(Command::new("valgrind")
            .args([
                "--quiet",
                "--error-exitcode=99",
                "--leak-check=full",
                "--errors-for-leak-kinds=definite,indirect",
            ])
            .args(args))
    };
    let pfm = dir.join("v.pfm");
    valgrind(&[
        host.as_os_str(),
        asset.as_os_str(),
        pfm.as_os_str(),
        "12".as_ref(),
        "20".as_ref(),
        "2".as_ref(),
        "2".as_ref(),
    ]);
    valgrind(&[
        errors.as_os_str(),
        asset.as_os_str(),
        truncated.as_os_str(),
        foreign.as_os_str(),
    ]);
}

/// The asset-only library must not pull in OpenVDB (the `vdb` feature does).
#[test]
fn the_shared_library_links_openvdb_only_with_the_vdb_feature() {
    let out = Command::new("readelf")
        .args(["-d"])
        .arg(lib_dir().join("libplume.so"))
        .output()
        .expect("readelf runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("NEEDED"), "{text}");
    assert_eq!(
        text.contains("libopenvdb"),
        cfg!(feature = "vdb"),
        "NEEDED entries:\n{text}"
    );
}

/// With the `vdb` feature, a `.vdb` frame opened through the ABI holds what its asset does.
#[cfg(feature = "vdb")]
#[test]
fn a_vdb_frame_opened_through_the_abi_matches_its_asset() {
    use std::ffi::CString;
    let dir = scratch("vdb");
    let asset = fire_asset(&dir);
    let vdb = CString::new(
        root()
            .join("data/fire/fluid_data_0024.vdb")
            .display()
            .to_string(),
    )
    .expect("path");
    let asset = CString::new(asset.display().to_string()).expect("path");
    let empty = CString::new("").expect("empty");
    let map = plume::PlumeGridMap {
        density: std::ptr::null(),
        temperature: std::ptr::null(),
        flame: std::ptr::null(),
        velocity: empty.as_ptr(),
    };
    // SAFETY: valid pointers; handles released at the end.
    unsafe {
        let (mut a, mut b) = (std::ptr::null_mut(), std::ptr::null_mut());
        assert_eq!(
            plume::plume_volume_open(asset.as_ptr(), &mut a),
            plume::PlumeStatus::Ok
        );
        assert_eq!(
            plume::plume_volume_open_vdb(vdb.as_ptr(), &map, 1, 1, &mut b),
            plume::PlumeStatus::Ok
        );
        let mut ia = std::mem::zeroed::<plume::PlumeVolumeInfo>();
        let mut ib = std::mem::zeroed::<plume::PlumeVolumeInfo>();
        plume::plume_volume_info(a, &mut ia);
        plume::plume_volume_info(b, &mut ib);
        assert_eq!(ia, ib);
        assert_eq!(ib.channel_mask, 0b0111, "velocity left out by the map");
        let (mut sa, mut sb) = (std::ptr::null_mut(), std::ptr::null_mut());
        plume::plume_sampler_create(a, 0, 1, &mut sa);
        plume::plume_sampler_create(b, 0, 1, &mut sb);
        let mut nonzero = 0;
        for k in 0..200 {
            let f = |a: usize| {
                ia.world_min[a]
                    + (ia.world_max[a] - ia.world_min[a]) * ((k * (a + 3)) % 17) as f32 / 17.0
            };
            let p = [f(0), f(1), f(2)];
            let (mut x, mut y) = (0.0f32, 0.0f32);
            plume::plume_sampler_sample(sa, &p, 0.0, &mut x, 1);
            plume::plume_sampler_sample(sb, &p, 0.0, &mut y, 1);
            assert_eq!(x, y, "at {p:?}");
            nonzero += (x > 0.0) as u32;
        }
        assert!(nonzero > 10, "{nonzero} of 200 points in smoke");
        let missing = CString::new("/nonexistent.vdb").expect("path");
        let mut m = std::ptr::null_mut();
        assert_eq!(
            plume::plume_volume_open_vdb(missing.as_ptr(), std::ptr::null(), 1, 1, &mut m),
            plume::PlumeStatus::Io
        );
        // A grid the host names must be in the frame: no channel is silently left out.
        let nothere = CString::new("nothere").expect("name");
        let named = plume::PlumeGridMap {
            density: nothere.as_ptr(),
            ..map
        };
        let mut c = std::ptr::null_mut();
        assert_eq!(
            plume::plume_volume_open_vdb(vdb.as_ptr(), &named, 1, 1, &mut c),
            plume::PlumeStatus::Io
        );
        let e = std::ffi::CStr::from_ptr(plume::plume_last_error()).to_string_lossy();
        assert!(
            c.is_null() && e.contains("no grid 'nothere' for the density channel"),
            "{e}"
        );
        // cell_centered 2 decides by the file: a Mantaflow frame, named so or renamed (by
        // the metadata on its grids), at cell centres; a file of no Mantaflow origin (its
        // grids without that metadata) at index
        // points; 3 is no choice.
        let renamed = dir.join("smoke.0024.vdb");
        std::fs::copy(root().join("data/fire/fluid_data_0024.vdb"), &renamed).expect("copy");
        let foreign = dir.join("cube.vdb");
        plume_tests::write_foreign_vdb(&foreign);
        for (file, want) in [
            (vdb.clone(), 1),
            (
                CString::new(renamed.display().to_string()).expect("path"),
                1,
            ),
            (
                CString::new(foreign.display().to_string()).expect("path"),
                0,
            ),
        ] {
            let mut v = std::ptr::null_mut();
            assert_eq!(
                plume::plume_volume_open_vdb(file.as_ptr(), std::ptr::null(), 1, 2, &mut v),
                plume::PlumeStatus::Ok
            );
            let mut info = std::mem::zeroed::<plume::PlumeVolumeInfo>();
            plume::plume_volume_info(v, &mut info);
            assert_eq!(info.cell_centered, want, "{file:?}");
            plume::plume_volume_release(v);
        }
        let mut v = std::ptr::null_mut();
        assert_eq!(
            plume::plume_volume_open_vdb(vdb.as_ptr(), std::ptr::null(), 1, 3, &mut v),
            plume::PlumeStatus::InvalidArgument
        );
        let e = std::ffi::CStr::from_ptr(plume::plume_last_error()).to_string_lossy();
        assert!(
            v.is_null() && e.contains("cell_centered: 3 is not 0"),
            "{e}"
        );
        for h in [sa, sb] {
            plume::plume_sampler_release(h);
        }
        plume::plume_volume_release(a);
        plume::plume_volume_release(b);
    }
}

/// A time-resolved asset through the ABI: samplers evaluate the curves at the call's time,
/// the trackers see the density at the ray's time, and a time outside the asset's shutter
/// is an error.
#[test]
fn a_time_resolved_asset_is_sampled_and_tracked_at_the_calls_time() {
    use volume_core::temporal::{advect_channels, AdvectSettings, Tolerance};
    let dir = scratch("temporal");
    let vdb = root().join("data/explosion/fluid_data_0007.vdb");
    let (volume, _) =
        vdb_frame::load_frame(&vdb, &vdb_frame::FrameSettings::default()).expect("frame 7");
    let scale = (volume
        .channel(ChannelKind::Velocity)
        .expect("velocity")
        .transform()
        .voxel_size()
        .x
        * 0.1
        * 25.0
        / 24.0) as f32;
    let settings = AdvectSettings {
        shutter: [-0.25, 0.25],
        sub_frames: 9,
        max_step_voxels: 1.0,
        scale,
        tolerance: Tolerance {
            absolute: 1e-4,
            relative: 0.01,
        },
    };
    let kinds = [
        ChannelKind::Density,
        ChannelKind::Flame,
        ChannelKind::Temperature,
    ];
    let (set, _) = advect_channels(&volume, &kinds, &settings, &|_, _| {}).expect("advect");
    let tc = set.get(ChannelKind::Density).expect("density").clone();
    let flame = set.get(ChannelKind::Flame).expect("flame").clone();
    let (max, min) = set.bounds_volumes(&volume).expect("bounds");
    let kd = KdTree::build(&CellBounds::over_time(&max, &min), KdParams::default());
    let path = dir.join("explosion_0007_blur.plume");
    Asset {
        volume: volume.clone(),
        structures: vec![Structure::KdTree(kd.clone())],
        temporal: Some(set.clone()),
        metadata: vec![],
    }
    .write(&path)
    .expect("write");
    let cpath = std::ffi::CString::new(path.display().to_string()).expect("path");
    // SAFETY: valid pointers; handles released at the end.
    unsafe {
        let mut v = std::ptr::null_mut();
        assert_eq!(
            plume::plume_volume_open(cpath.as_ptr(), &mut v),
            plume::PlumeStatus::Ok
        );
        let mut info = std::mem::zeroed::<plume::PlumeVolumeInfo>();
        plume::plume_volume_info(v, &mut info);
        let mut s = std::ptr::null_mut();
        assert_eq!(
            plume::plume_sampler_create(v, 0, 1, &mut s),
            plume::PlumeStatus::Ok
        );
        let (lo, hi) = (
            Vec3::from_array(info.world_min),
            Vec3::from_array(info.world_max),
        );
        let mut rng = Pcg32::new(5, 1);
        let mut moved = 0;
        for _ in 0..2000 {
            let p = lo + (hi - lo) * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            let time = -0.25 + 0.5 * rng.next_f32();
            let mut x = 0.0f32;
            assert_eq!(
                plume::plume_sampler_sample(s, &p.to_array(), time, &mut x, 1),
                plume::PlumeStatus::Ok
            );
            let want = tc.sample_world(p.as_dvec3(), volume.lookup(), volume.center(), time);
            assert_eq!(x.to_bits(), want.to_bits(), "at {p} t {time}");
            let still = volume
                .channel(ChannelKind::Density)
                .expect("density")
                .sample_world(p.as_dvec3(), volume.lookup(), volume.center(), 0);
            moved += ((x - still).abs() > 1e-3) as u32;
        }
        assert!(moved > 20, "only {moved} of 2000 samples moved");
        // Emission reads the flame where it is at the call's time.
        let em = plume::PlumeEmission {
            weight: 0,
            temperature: 0,
            t_min: 1500.0,
            t_max: 3000.0,
            offset: 0.0,
            scale: 1.0,
            cutoff: 0.01,
            intensity: 2.0,
            normalize_at: 3000.0,
            mix: plume::PlumeMix {
                density: 1.0,
                flame: 0.0,
            },
        };
        let model = integrator::medium::Emission::with(
            integrator::medium::EmissionWeight::Flame,
            integrator::medium::Temperature::FromFlame {
                t_min: 1500.0,
                t_max: 3000.0,
                cutoff: 0.01,
            },
            2.0,
            Some(3000.0),
            0.0,
        );
        let mut glowing = 0;
        for _ in 0..2000 {
            let p = lo + (hi - lo) * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            let time = -0.25 + 0.5 * rng.next_f32();
            let mut e = 0.0f32;
            assert_eq!(
                plume::plume_emission(
                    v,
                    &em,
                    &p.to_array(),
                    time,
                    1,
                    &600.0,
                    std::ptr::null(),
                    &mut e
                ),
                plume::PlumeStatus::Ok
            );
            let f = flame.sample_world(p.as_dvec3(), volume.lookup(), volume.center(), time);
            let want = model.radiance_at(f, 0.0, 0.0, 600.0);
            assert_eq!(e.to_bits(), want.to_bits(), "emission at {p} t {time}");
            glowing += (e > 0.0) as u32;
        }
        assert!(glowing > 20, "only {glowing} of 2000 points emit");
        let mut x = 0.0f32;
        assert_eq!(
            plume::plume_sampler_sample(s, &lo.to_array(), 0.5, &mut x, 1),
            plume::PlumeStatus::InvalidArgument
        );
        // Transmittance at the ray's time: the Rust-side MovingRay with the same numbers.
        let c = 0.5 * (lo + hi);
        let ray = plume::PlumeRay {
            origin: [c.x, lo.y - 1.0, c.z],
            dir: [0.0, 1.0, 0.0],
            t_min: 0.0,
            t_max: f32::INFINITY,
            time: 0.2,
        };
        let medium = plume::PlumeMedium {
            sigma_t: 25.0,
            mix: plume::PlumeMix {
                density: 1.0,
                flame: 0.0,
            },
        };
        let mut r = std::mem::zeroed::<plume::PlumeRandom>();
        plume::plume_random_seed(&mut r, 9, 4);
        let mut e = std::mem::zeroed::<plume::PlumeEstimate>();
        assert_eq!(
            plume::plume_transmittance(v, 2, 0, &medium, &ray, &mut r, &mut e),
            plume::PlumeStatus::Ok
        );
        let world = WorldRay {
            origin: Vec3::from_array(ray.origin).as_dvec3(),
            dir: DVec3::Y,
        };
        let walk = volume.walk_ray(&world).expect("walk");
        let ext = Extinction {
            temporal: Some((&set, 0.2)),
            ..Extinction::new(&volume, Mix::DENSITY, 25.0)
        };
        let structure = Structure::KdTree(kd);
        let m = SingleRay::new(&structure, &ext, &walk);
        let want = residual_ratio_tracking_in(
            &m,
            Control::Zero,
            0.0,
            f32::INFINITY,
            &mut Pcg32::new(9, 4),
        );
        assert_eq!(e.value.to_bits(), want.value.to_bits());
        assert!(e.value < 0.99, "the ray misses the smoke: T = {}", e.value);
        let late = plume::PlumeRay { time: 0.3, ..ray };
        assert_eq!(
            plume::plume_transmittance(v, 2, 0, &medium, &late, &mut r, &mut e),
            plume::PlumeStatus::InvalidArgument
        );
        plume::plume_sampler_release(s);
        plume::plume_volume_release(v);
    }
}
