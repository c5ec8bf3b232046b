//! The track-length line estimator of emission along a regular-tracking flight, with its
//! MIS weight against (forward) next-event estimation.

use volume_core::walk::MajorantWalk;
use volume_core::{Mix, WorldRay};

use crate::medium::EmissionWeight;
use crate::motion::Probe;
use crate::render::{EmissionEstimator, Scene, Stats};
use crate::rng::Pcg32;
use crate::track::{regular_tracking, regular_tracking_pieces};

use super::gather::emission_at;
use super::media::PathMedia;
use super::mis::PathWeights;
use super::Emitted;

/// The MIS weight of line emission along one flight: 1 on camera rays and without a
/// next-event estimator; against NEE, per point, `p_phase / (p_phase + p_V(y) s² / T(s))`
/// (both in volume measure: the line reaches `y` at distance `s` with probability `T(s)`
/// from a direction of density `p_phase`); against FNEE, per direction,
/// `p_phase / (p_phase + p_dir)`.
pub(super) enum LineWeight {
    One,
    PerPoint { phase_pdf: f32 },
    PerDirection(f32),
}

impl LineWeight {
    pub(super) fn new<W: MajorantWalk, const N: usize>(
        s: &Scene<'_, W>,
        media: &PathMedia<'_, '_, W, N>,
        depth: u32,
        phase_pdf: Option<f32>,
        world: &WorldRay,
    ) -> LineWeight {
        let Some(pp) = phase_pdf.filter(|_| depth > 0) else {
            return LineWeight::One;
        };
        match s.emission {
            EmissionEstimator::LineNee => LineWeight::PerPoint { phase_pdf: pp },
            EmissionEstimator::LineFnee => {
                let pd = media.direction_pdf(0, world);
                LineWeight::PerDirection(pp / (pp + pd))
            }
            _ => LineWeight::One,
        }
    }
}

/// A regular-tracking flight of the first instance along `wr`, up to `far` at most, that adds the line
/// integral of emission up to its collision to `le` (one uniform point per cell crossed:
/// `E[∫₀^t ε ds] = ∫ T ε ds`, the track-length line estimator), weighted by `weight`.
#[allow(clippy::too_many_arguments)]
pub(super) fn line_flight<W: MajorantWalk, const N: usize>(
    s: &Scene<'_, W>,
    media: &PathMedia<'_, '_, W, N>,
    g: &volume_core::walk::VoxelGrid,
    world: &WorldRay,
    wr: &volume_core::WalkRay,
    far: f32,
    weight: &LineWeight,
    path: &PathWeights<N>,
    le: &mut Emitted<'_, N>,
    rng: &mut Pcg32,
    st: &mut Stats,
) -> crate::track::Flight {
    let inst = &s.instances[0];
    let Some(em) = &inst.medium.emission else {
        return regular_tracking(g, &media.ext(0), wr, 0.0, far, rng);
    };
    let ext = media.ext(0);
    let c0 = &media.coeff[0];
    let low = c0.sigma_t.iter().fold(f32::INFINITY, |m, &v| m.min(v));
    // Flames may burn where the extinction is 0: the walk visits the flame's cells too.
    let cover = Mix {
        weights: [
            0.0,
            if em.weight == EmissionWeight::Flame {
                1.0
            } else {
                0.0
            },
        ],
    };
    let sampler = inst.emitter;
    // Each piece: one uniform point, while the flight is walked (no buffer).
    let f = regular_tracking_pieces(
        g,
        &ext,
        wr,
        0.0,
        far,
        cover,
        rng,
        |seg, t0, t1, depth, rng| {
            if t1 <= t0 {
                return;
            }
            let t = t0 + (t1 - t0) * rng.next_f32();
            let p = Probe::along(inst.volume, inst.motion, wr, world, t, media.time);
            let e = emission_at(inst, em, c0, &p, st);
            if e.iter().all(|&v| v == 0.0) {
                return;
            }
            // The density integral to t exactly: the depth to the segment plus its cubic's
            // integral to t.
            let reach = path.reaching(c0, low, depth + seg.integral_to(t - seg.t0));
            let wt = match weight {
                LineWeight::One => 1.0,
                LineWeight::PerDirection(x) => *x,
                LineWeight::PerPoint { phase_pdf } => {
                    let pv = sampler.map_or(0.0, |e| e.pdf_at(wr.at(t)));
                    reach.against_nee(path, *phase_pdf, pv, t)
                }
            };
            let k = (t1 - t0) * wt;
            le.add(0, &std::array::from_fn(|j| reach.thr[j] * k * e[j]), t);
        },
    );
    st.lookups += u64::from(f.lookups);
    f
}
