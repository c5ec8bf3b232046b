//! The multiple-importance weights a path carries: hero-wavelength MIS's throughput and PDF
//! ratios, the line estimator's reach, and the direction weights between phase sampling and
//! forward next-event estimation.

use crate::spectrum::Spectrum;

use super::media::Coefficients;

/// How the emission a delta-tracking flight gathers is weighted against forward next-event
/// estimation's directions ([`EmissionEstimator::Fnee`](crate::render::EmissionEstimator::Fnee)):
/// the balance heuristic over directions, whose densities per steradian both strategies know — the
/// phase function's and the emitter's `p_k(ω) = ∫ p_V(x + sω) s² ds` — whatever the flight's
/// distance sampling, since each flight's gathering is an unbiased estimate of `∫ T ε ds` along its
/// direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum DirectionMis {
    /// Weight 1: camera rays, and the estimators without FNEE.
    None,
    /// A phase-sampled direction of density `p_phase`: instance `k`'s emission weighted by
    /// `p_phase / (p_phase + p_k(ω))`.
    Phase(f32),
    /// The direction of a point drawn from instance `k`'s emitter: that instance's emission
    /// only (its weight `f / (p_k + p_phase)` is in the flight's `beta`).
    Only(usize),
}

/// [`DirectionMis`]'s weight of each instance's emission along one flight, its emitter's
/// direction density found (one walk of its block grid) the first time the instance's
/// emission is non-zero on the flight.
pub(super) struct DirectionWeights {
    pub(super) mis: DirectionMis,
    /// The first instances' weights once found (NaN before).
    pub(super) found: [f32; 4],
}

impl DirectionWeights {
    pub(super) fn new(mis: DirectionMis) -> Self {
        DirectionWeights {
            mis,
            found: [f32::NAN; 4],
        }
    }

    /// Whether the flight gathers instance `k`'s emission at all.
    pub(super) fn gathers(&self, k: usize) -> bool {
        !matches!(self.mis, DirectionMis::Only(j) if j != k)
    }

    /// Instance `k`'s weight; `pdf` gives its emitter's direction density.
    pub(super) fn of(&mut self, k: usize, pdf: impl FnOnce() -> f32) -> f32 {
        let DirectionMis::Phase(pp) = self.mis else {
            return 1.0;
        };
        if let Some(w) = self.found.get(k).filter(|w| !w.is_nan()) {
            return *w;
        }
        let sum = pp + pdf();
        let w = if sum > 0.0 { pp / sum } else { 0.0 };
        if let Some(slot) = self.found.get_mut(k) {
            *slot = w;
        }
        w
    }
}

/// A path's hero-wavelength MIS state at the origin of a flight along which a line estimator
/// gathers emission: `β_j = f_j / p_h` and `r_j = p_j / p_h` (see [`trace`](super::trace)).
pub(super) struct PathWeights<const N: usize> {
    pub(super) beta: Spectrum<N>,
    pub(super) ratio: Spectrum<N>,
    /// `mean_k r_k`.
    pub(super) mean_ratio: f32,
    /// [`throughput`]: `β_j / mean_k r_k`, what a light (and, in a grey medium, every line
    /// point) multiplies.
    pub(super) thr: Spectrum<N>,
}

/// What a line estimator's point at density integral `depth` along the flight carries.
pub(super) struct Reach<const N: usize> {
    /// `β_j T_j / mean_k r_k T_k`: wavelength `j`'s throughput to the point over the
    /// balance heuristic's density of reaching it, summed over the wavelengths that could
    /// have been the hero (the track-length estimator reaches a point with probability
    /// `T_k`). Grey extinction: `β_j / mean_k r_k`.
    pub(super) thr: Spectrum<N>,
    /// `−ln max_k T_k`: the smallest extinction's optical depth to the point.
    pub(super) tau: f32,
    /// `mean_k r_k T_k / max_k T_k`.
    pub(super) mean: f32,
}

impl<const N: usize> PathWeights<N> {
    pub(super) fn new(beta: Spectrum<N>, ratio: Spectrum<N>) -> Self {
        let mean_ratio = ratio.iter().sum::<f32>() / N as f32;
        PathWeights {
            beta,
            ratio,
            mean_ratio,
            thr: throughput(&beta, &ratio),
        }
    }

    /// The same path with every throughput times `k` (a direction's sampling weight).
    pub(super) fn scaled(&self, k: f32) -> Self {
        PathWeights {
            beta: self.beta.map(|b| b * k),
            thr: self.thr.map(|b| b * k),
            ..*self
        }
    }

    /// [`Reach`] at density integral `depth` along the flight, for the first instance's
    /// coefficients `c` whose smallest extinction is `low`. Transmittances are taken
    /// relative to the largest, so none overflows where the hero's has underflowed.
    pub(super) fn reaching(&self, c: &Coefficients<N>, low: f32, depth: f32) -> Reach<N> {
        let tau = low * depth;
        if !c.chromatic {
            return Reach {
                thr: self.thr,
                tau,
                mean: self.mean_ratio,
            };
        }
        let rel = c.sigma_t.map(|s| (-(s - low) * depth).exp());
        let mean = self.ratio.iter().zip(&rel).map(|(r, t)| r * t).sum::<f32>() / N as f32;
        let thr = std::array::from_fn(|j| {
            if mean > 0.0 {
                self.beta[j] * rel[j] / mean
            } else {
                0.0
            }
        });
        Reach { thr, tau, mean }
    }
}

impl<const N: usize> Reach<N> {
    /// Line emission's balance-heuristic weight at a point a distance `t` from the vertex
    /// against NEE's: the line reaches it from a direction of density `phase_pdf` with
    /// probability `T_k` for each wavelength `k` the path could have followed, NEE draws it
    /// with volume density `pv`, `pv · t²` in the line's measure, whatever the wavelength:
    /// `mean_k r_k T_k p_phase / (mean_k r_k T_k p_phase + mean_k r_k pv t²)`.
    pub(super) fn against_nee(
        &self,
        path: &PathWeights<N>,
        phase_pdf: f32,
        pv: f32,
        t: f32,
    ) -> f32 {
        let tr = (-self.tau).exp();
        if tr > 0.0 && self.mean > 0.0 {
            let line = self.mean * phase_pdf;
            line / (line + path.mean_ratio * pv * t * t / tr)
        } else {
            0.0
        }
    }
}

/// The throughput that multiplies a light: `β_j / mean r` (hero-wavelength MIS's balance
/// heuristic over the wavelengths; `r` is all 1 for grey media).
pub(super) fn throughput<const N: usize>(beta: &Spectrum<N>, ratio: &Spectrum<N>) -> Spectrum<N> {
    let mean = ratio.iter().sum::<f32>() / N as f32;
    beta.map(|b| if mean > 0.0 { b / mean } else { 0.0 })
}
