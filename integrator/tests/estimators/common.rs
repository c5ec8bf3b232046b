//! Scenes and helpers shared by the integrator's statistical tests.
#![allow(dead_code)]

use glam::DVec3;
use integrator::camera::Camera;
use integrator::light::Environment;
use integrator::render::{Instance, Medium, Scene, Settings, Tracking};
use volume_core::bounds::CellBounds;
use volume_core::walk::{KdParams, KdTree, VoxelGrid};
use volume_core::{
    ChannelBuilder, ChannelKind, IndexTransform, Lookup, Mix, NonFinitePolicy, TileInput, Volume,
    VoxelCenter,
};

/// A 64³-voxel cube of density `value` (voxel size 1/64: the unit cube), made of active
/// tiles, plus one voxel of density `hot` far from the centre line so that the global
/// majorant is `hot` (about 2σ_t: ratio tracking is really tested).
pub fn cube(value: f32, hot: f32) -> Volume {
    let density = tiles(ChannelKind::Density, 0..8, 0..8, 0..8, |t| {
        [if t == [0, 0, 0] { hot } else { value }, 0.0, 0.0]
    });
    Volume::new(vec![density], Lookup::Nearest, VoxelCenter::Cell).expect("volume")
}

/// A channel of 8³-voxel tiles of voxel size 1/64 over tile ranges `x`, `y`, `z`, tile `t`
/// holding `value(t)`.
pub fn tiles(
    kind: ChannelKind,
    x: std::ops::Range<i32>,
    y: std::ops::Range<i32>,
    z: std::ops::Range<i32>,
    value: impl Fn([i32; 3]) -> [f32; 3],
) -> volume_core::Channel {
    tiles_sized(kind, 1.0 / 64.0, x, y, z, value)
}

/// [`tiles`] with voxels of edge `voxel`.
pub fn tiles_sized(
    kind: ChannelKind,
    voxel: f64,
    x: std::ops::Range<i32>,
    y: std::ops::Range<i32>,
    z: std::ops::Range<i32>,
    value: impl Fn([i32; 3]) -> [f32; 3],
) -> volume_core::Channel {
    let mut b = ChannelBuilder::new(
        kind,
        IndexTransform::uniform(voxel),
        NonFinitePolicy::Reject,
    );
    for i in x {
        for j in y.clone() {
            for k in z.clone() {
                b.add_tile(&TileInput {
                    origin: [i * 8, j * 8, k * 8],
                    dim: 8,
                    value: value([i, j, k]),
                })
                .expect("tile");
            }
        }
    }
    b.finish().expect("build").0
}

/// A grey medium of density-channel extinction `sigma_t`, `albedo` and HG `g`, no emission.
pub fn grey(sigma_t: f32, albedo: f32, g: f32) -> Medium {
    Medium::grey(sigma_t, albedo, g, Mix::DENSITY)
}

/// A scene of `v` walked by `kd`: delta tracking with ratio-tracked shadow rays, a constant
/// sky of luminance `sky`, no sun, lights or map.
pub fn scene<'a>(
    v: &'a Volume,
    kd: &'a KdTree,
    medium: Medium,
    camera: Camera,
    sky: f32,
) -> Scene<'a, KdTree> {
    Scene {
        instances: vec![Instance {
            volume: v,
            walk: kd,
            voxels: None,
            medium,
            emitter: None,
            motion: None,
        }],
        tracking: Tracking::DeltaRatio,
        transmittance: integrator::track::Transmittance::ResidualRatio(
            integrator::track::Control::Zero,
        ),
        camera,
        environment: Environment { intensity: sky },
        camera_sees_environment: true,
        exact_colour: true,
        sun: None,
        lights: Vec::new(),
        equiangular: false,
        emission: integrator::render::EmissionEstimator::Collision,
        chromatic: integrator::render::ChromaticFlights::spectral(
            integrator::track::EventProbabilities::History,
        ),
        decomposition: false,
        forced_first: false,
        env_map: None,
        holdout: None,
        light_groups: integrator::light_groups::LightGroups::by_kind(0),
    }
}

/// Far away with a tiny field of view: every ray crosses the unit cube along x through
/// y = z = ½.
pub fn along_x() -> Camera {
    Camera::look_at(
        DVec3::new(-1000.0, 0.5, 0.5),
        DVec3::new(0.5, 0.5, 0.5),
        DVec3::Z,
        0.001,
        4,
        4,
    )
    .expect("camera")
}

/// Render settings with Russian roulette from bounce 3 and a box filter.
pub fn settings(width: u32, height: u32, spp: u32, seed: u64, max_depth: u32) -> Settings {
    Settings {
        width,
        height,
        spp,
        seed,
        max_depth,
        rr_depth: 3,
        absorption: Default::default(),
        filter: integrator::render::Filter::Box,
        shutter: (0.0, 0.0),
        crop: None,
        light_groups: false,
        scattering: false,
        deep: 0,
    }
}

/// The mean of the pixels' luminance and the spread (σ) of the pixel means.
pub fn luminance(film: &integrator::film::Film) -> (f64, f64) {
    let y: Vec<f64> = (0..film.xyz.len())
        .map(|i| film.xyz[i][1] / f64::from(film.samples[i]))
        .collect();
    let n = y.len() as f64;
    let mean = y.iter().sum::<f64>() / n;
    (
        mean,
        (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

/// `v`'s kd-tree (default parameters) and voxel walk.
pub fn walks(v: &Volume) -> (KdTree, VoxelGrid) {
    let cells = CellBounds::new(v);
    (
        KdTree::build(&cells, KdParams::default()),
        VoxelGrid::build(&cells),
    )
}

/// The mean XYZ of a film's pixels and the standard error of that mean, per component.
pub fn mean_xyz(film: &integrator::film::Film) -> ([f64; 3], [f64; 3]) {
    let n = film.xyz.len() as f64;
    let px: Vec<[f64; 3]> = (0..film.xyz.len())
        .map(|i| film.xyz[i].map(|c| c / f64::from(film.samples[i])))
        .collect();
    let mean: [f64; 3] = std::array::from_fn(|c| px.iter().map(|p| p[c]).sum::<f64>() / n);
    let se = std::array::from_fn(|c| {
        (px.iter().map(|p| (p[c] - mean[c]).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
    });
    (mean, se)
}

/// `s` with its (first) volume's voxel walk, for regular tracking.
pub fn with_voxels<'a>(mut s: Scene<'a, KdTree>, voxels: &'a VoxelGrid) -> Scene<'a, KdTree> {
    s.instances[0].voxels = Some(voxels);
    s
}

/// Every emission estimator as [`burning_scene`] renders it, and whether camera rays are
/// forced (collision gathering both ways).
pub const EVERY_EMISSION_ESTIMATOR: [(integrator::render::EmissionEstimator, bool); 7] = {
    use integrator::render::EmissionEstimator as E;
    [
        (E::Collision, false),
        (E::Collision, true),
        (E::Nee, false),
        (E::Fnee, false),
        (E::Line, false),
        (E::LineNee, false),
        (E::LineFnee, false),
    ]
};

/// [`burning_cube`] `v` (walked by `kd` and `grid`) as `medium` with its `emitter`, seen
/// [`along_x`] under a sky of luminance `sky`: emission estimated by `est`, the collision
/// and NEE estimators under delta tracking (camera rays forced with `forced`), the line
/// ones under regular tracking.
#[allow(clippy::too_many_arguments)]
pub fn burning_scene<'a>(
    v: &'a Volume,
    kd: &'a KdTree,
    grid: &'a VoxelGrid,
    medium: Medium,
    emitter: Option<&'a integrator::emitters::EmissionSampler>,
    est: integrator::render::EmissionEstimator,
    forced: bool,
    sky: f32,
) -> Scene<'a, KdTree> {
    use integrator::render::EmissionEstimator as E;
    let mut s = scene(v, kd, medium, along_x(), sky);
    s.emission = est;
    s.forced_first = forced;
    s.instances[0].emitter = emitter;
    if matches!(est, E::Line | E::LineNee | E::LineFnee) {
        s = with_voxels(s, grid);
        s.tracking = Tracking::Regular;
    }
    s
}

/// A channel of `kind` holding `value` over the unit cube (64³ voxels of 1/64, as tiles).
pub fn filled(kind: ChannelKind, value: f32) -> volume_core::Channel {
    tiles(kind, 0..8, 0..8, 0..8, |_| [value, 0.0, 0.0])
}

/// The mean of `n` draws of `f` and its standard error.
pub fn mean_and_error(n: usize, mut f: impl FnMut() -> f64) -> (f64, f64) {
    let (mut sum, mut sum2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let x = f();
        sum += x;
        sum2 += x * x;
    }
    let mean = sum / n as f64;
    (
        mean,
        ((sum2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt(),
    )
}

/// Each XYZ component of `got` (mean, standard error) within 4σ̂ plus 0.2% of `truth`.
pub fn assert_xyz_near(got: &([f64; 3], [f64; 3]), truth: &[f64; 3], what: &str) {
    let (m, se) = got;
    for c in 0..3 {
        assert!(
            (m[c] - truth[c]).abs() < 4.0 * se[c] + 2e-3 * truth[c],
            "{what}: XYZ[{c}] {} vs {} (σ̂ {})",
            m[c],
            truth[c],
            se[c]
        );
    }
}

/// Two estimates (mean, standard error) of XYZ agree within 4 combined σ̂ plus 0.1%.
pub fn assert_xyz_agree(a: &([f64; 3], [f64; 3]), b: &([f64; 3], [f64; 3]), what: &str) {
    for c in 0..3 {
        let tol = 4.0 * (a.1[c] * a.1[c] + b.1[c] * b.1[c]).sqrt() + 1e-3 * b.0[c];
        assert!(
            (a.0[c] - b.0[c]).abs() < tol,
            "{what}: XYZ[{c}] {} vs {} (tolerance {tol})",
            a.0[c],
            b.0[c]
        );
    }
}

/// Each pixel's mean luminance (CIE Y).
pub fn pixel_luminance(film: &integrator::film::Film) -> Vec<f64> {
    film.xyz
        .iter()
        .zip(&film.samples)
        .map(|(xyz, &n)| xyz[1] / f64::from(n))
        .collect()
}

/// Two images of one scene by independent estimators, compared pixel by pixel: the
/// differences carry only the two estimators' noise (the pixels' signal cancels), so their
/// mean must be 0 within 4 standard errors plus 0.3% of `reference`'s mean.
pub fn assert_pixels_agree(image: &[f64], reference: &[f64], what: &str) {
    let n = reference.len() as f64;
    let m0 = reference.iter().sum::<f64>() / n;
    let d: Vec<f64> = image.iter().zip(reference).map(|(a, b)| a - b).collect();
    let md = d.iter().sum::<f64>() / n;
    let se = (d.iter().map(|x| (x - md).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    assert!(
        md.abs() < 4.0 * se + 3e-3 * m0,
        "{what}: mean difference {md} from the reference's {m0} (σ̂ {se})"
    );
}

/// A pinhole camera at `eye` looking at `at`, z up, `fov` degrees, `width`×`height` pixels.
pub fn camera(eye: [f64; 3], at: [f64; 3], fov: f64, width: u32, height: u32) -> Camera {
    Camera::look_at(
        DVec3::from_array(eye),
        DVec3::from_array(at),
        DVec3::Z,
        fov,
        width,
        height,
    )
    .expect("camera")
}

/// A unit cube of density 1, flame 0.5 and heat 2 (16³ voxels of 1/16, as tiles): a burning
/// medium whose chords are exact under nearest lookups. (At 64³ the line estimators' voxel
/// walks made its tests the suite's slowest, for the same truths.)
pub fn burning_cube(lookup: Lookup) -> Volume {
    // Not [`filled`], which is 64³.
    let coarse =
        |kind, value| tiles_sized(kind, 1.0 / 16.0, 0..2, 0..2, 0..2, |_| [value, 0.0, 0.0]);
    Volume::new(
        vec![
            coarse(ChannelKind::Density, 1.0),
            coarse(ChannelKind::Flame, 0.5),
            coarse(ChannelKind::Temperature, 2.0),
        ],
        lookup,
        VoxelCenter::Cell,
    )
    .expect("volume")
}

/// The physical emission model (pbrt-v4's form): `ε = σ_a · intensity · B(T) / Y(B(2000 K))`
/// with T = 1000 K · heat, below 500 K dark, emission-sampling rate 5.
pub fn physical_emission(intensity: f32) -> integrator::render::Emission {
    integrator::render::Emission::with(
        integrator::render::EmissionWeight::Absorption,
        integrator::render::Temperature::Channel {
            offset: 0.0,
            scale: 1000.0,
            cutoff: 500.0,
        },
        intensity,
        Some(2000.0),
        5.0,
    )
}

/// Single scattering seen along x through y = z = ½ in the unit cube of extinction `mu`,
/// `albedo`, isotropic, from a point light of `intensity` at (½, ½, `z`), over the camera
/// ray's first `depth` into the cube: the midpoint quadrature (`n` points) of
/// `e^{−μt} · albedo·μ · (1/4π) · I/r² · e^{−μ·inside}` over t in [0, depth], with
/// `r² = (t − ½)² + (z − ½)²` and the shadow ray's `r · min(1, ½ / (z − ½))` inside the cube.
pub fn point_light_single_scattering(
    mu: f64,
    albedo: f64,
    intensity: f64,
    z: f64,
    depth: f64,
    n: usize,
) -> f64 {
    (0..n)
        .map(|k| {
            let t = depth * (k as f64 + 0.5) / n as f64;
            let h = z - 0.5;
            let r2 = (t - 0.5).powi(2) + h * h;
            let inside = r2.sqrt() * (0.5 / h).min(1.0);
            (-mu * t).exp() * albedo * mu / (4.0 * std::f64::consts::PI) * intensity / r2
                * (-mu * inside).exp()
                * depth
                / n as f64
        })
        .sum::<f64>()
}
