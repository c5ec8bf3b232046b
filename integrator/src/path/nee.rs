//! Next-event estimation of emission from a vertex: points drawn from the emitters in
//! proportion to emitted power, connected (NEE) or followed as directions (FNEE, line FNEE).

use glam::DVec3;
use volume_core::walk::MajorantWalk;
use volume_core::WorldRay;

use crate::motion::Probe;
use crate::render::{EmissionEstimator, Instance, Scene, Stats};
use crate::rng::Pcg32;
use crate::spectrum::Spectrum;

use super::gather::{emission_at, gathering_walk, Span};
use super::line::{line_flight, LineWeight};
use super::media::PathMedia;
use super::mis::{DirectionMis, PathWeights};
use super::Emitted;

/// Next-event estimation of emission from vertex `p` (incoming direction `wi`): a point
/// drawn from each emissive instance's emitter in proportion to emitted power. `Nee`: the
/// point connected (no MIS). `LineNee`: the same, balance-weighted against the line's
/// density of reaching it. `LineFnee`: the point's direction only; emission line-integrated
/// along it up to a distance-sampled collision, balance-weighted against phase sampling of
/// that direction.
#[allow(clippy::too_many_arguments)]
pub(super) fn emission_nee<W: MajorantWalk, const N: usize>(
    s: &Scene<'_, W>,
    media: &PathMedia<'_, '_, W, N>,
    voxels: Option<&volume_core::walk::VoxelGrid>,
    p: DVec3,
    wi: glam::Vec3,
    phase: crate::phase::HenyeyGreenstein,
    path: &PathWeights<N>,
    le: &mut Emitted<'_, N>,
    rng: &mut Pcg32,
    st: &mut Stats,
) {
    let thr = &path.thr;
    for (k, inst) in s.instances.iter().enumerate() {
        let (Some(em), Some(sampler)) = (&inst.medium.emission, inst.emitter) else {
            continue;
        };
        let Some(EmitterDraw { world, wr, r, pv }) = EmitterDraw::new(inst, sampler, p, rng) else {
            continue;
        };
        let dir = world.dir;
        let f = phase.eval(wi, dir.as_vec3());
        match (s.emission, voxels) {
            (EmissionEstimator::LineFnee, Some(g)) => {
                let pd = sampler.direction_pdf(&wr);
                if pd <= 0.0 {
                    continue;
                }
                let wt = pd / (pd + f);
                line_flight(
                    s,
                    media,
                    g,
                    &world,
                    &wr,
                    f32::INFINITY,
                    &LineWeight::One,
                    &path.scaled(f * wt / pd),
                    le,
                    rng,
                    st,
                );
            }
            _ => {
                let r32 = r as f32;
                if s.emission == EmissionEstimator::Nee && r32 < media.coeff[k].near_field {
                    continue; // the near field is gathered along the next flight
                }
                let at = Probe::along(inst.volume, inst.motion, &wr, &world, r32, media.time);
                let e = emission_at(inst, em, &media.coeff[k], &at, st);
                if e.iter().all(|&x| x == 0.0) {
                    continue;
                }
                let tr = media.shadow(p, dir, r32, rng, st);
                let mut wt = 1.0;
                if s.emission == EmissionEstimator::LineNee {
                    // The line's density of reaching y over every wavelength the path could
                    // have followed, `f · mean_k r_k T_k / r²`, against NEE's `mean_k r_k pv`
                    // (grey extinction: `f T / r²` against `pv`).
                    let reach =
                        path.ratio.iter().zip(&tr).map(|(r, t)| r * t).sum::<f32>() / N as f32;
                    let p_line = f * reach / (r32 * r32);
                    let p_nee = path.mean_ratio * pv;
                    wt = p_nee / (p_nee + p_line);
                }
                let kf = f * wt / (pv * r32 * r32);
                // (From a vertex: the deep slab is the first vertex's.)
                le.add(k, &std::array::from_fn(|j| thr[j] * kf * tr[j] * e[j]), 0.0);
            }
        }
    }
}

/// A point drawn from an instance's emitter in proportion to emitted power, seen from a
/// vertex: the world ray towards it, that ray in the instance's walk space, its distance
/// and its density per unit world volume.
pub(super) struct EmitterDraw {
    pub(super) world: WorldRay,
    pub(super) wr: volume_core::WalkRay,
    pub(super) r: f64,
    pub(super) pv: f32,
}

impl EmitterDraw {
    /// A draw from `sampler`, instance `inst`'s emitter, seen from `p`; `None` where it
    /// gives no direction (the vertex on the point, a point outside the walk).
    pub(super) fn new<W>(
        inst: &Instance<'_, W>,
        sampler: &crate::emitters::EmissionSampler,
        p: DVec3,
        rng: &mut Pcg32,
    ) -> Option<Self> {
        let (u, v) = (
            rng.next_f32(),
            [rng.next_f32(), rng.next_f32(), rng.next_f32()],
        );
        let (h, pv) = sampler.sample(u, v);
        let d = inst.volume.walk_to_world(h)? - p;
        let r = d.length();
        if r.is_nan() || r <= 1e-9 || pv.is_nan() || pv <= 0.0 {
            return None;
        }
        let world = WorldRay {
            origin: p,
            dir: d / r,
        };
        let wr = inst.volume.walk_ray(&world)?;
        Some(EmitterDraw { world, wr, r, pv })
    }
}

/// A scattering vertex: where, the direction the path arrived along, and its phase function.
pub(super) struct Vertex {
    pub(super) p: DVec3,
    pub(super) wi: glam::Vec3,
    pub(super) phase: crate::phase::HenyeyGreenstein,
}

/// Forward next-event estimation of emission under delta tracking
/// ([`EmissionEstimator::Fnee`](crate::render::EmissionEstimator::Fnee), after Simon et al. 2017
/// [SHZD17], whose line integral along the direction this replaces with the collision estimator):
/// for each emissive instance `k`, a point drawn in proportion to its emitted power gives a
/// direction `ω` of density `p_k(ω)` per steradian, along which a delta-tracking (or, in a
/// chromatic medium, spectral-tracking) flight of its own gathers `k`'s emission at its tentative
/// collisions up to its collision, weighted by `f(ω) / (p_k(ω) + p_phase(ω))` — `f / p_k` times the
/// balance heuristic against the phase-sampled flight ([`DirectionMis`]). The flight's collision is
/// not used. `beta` and `ratio` are the path's after the vertex's albedo (and spectral weights).
pub(super) fn fnee_flights<W: MajorantWalk, const N: usize>(
    media: &PathMedia<'_, '_, W, N>,
    v: &Vertex,
    beta: &Spectrum<N>,
    ratio: &Spectrum<N>,
    le: &mut Emitted<'_, N>,
    rng: &mut Pcg32,
    st: &mut Stats,
) {
    for (k, inst) in media.s.instances.iter().enumerate() {
        let (Some(_), Some(sampler)) = (&inst.medium.emission, inst.emitter) else {
            continue;
        };
        let Some(EmitterDraw { world, wr, .. }) = EmitterDraw::new(inst, sampler, v.p, rng) else {
            continue;
        };
        // Past `reach` the instance emits nothing along the direction: the flight stops there.
        let (pd, reach) = sampler.direction_pdf_reach(&wr);
        let f = v.phase.eval(v.wi, world.dir.as_vec3());
        if pd.is_nan() || pd <= 0.0 || f.is_nan() {
            continue;
        }
        let scale = f / (pd + f);
        let Some(rays) = media.rays(&world, f32::INFINITY) else {
            continue;
        };
        let mut gather = media.gather(beta, ratio, le.reborrow(), DirectionMis::Only(k));
        gather.beta = gather.beta.map(|b| b * scale);
        gathering_walk(media, &world, &rays, gather, Span::Until(reach), rng, st);
    }
}
