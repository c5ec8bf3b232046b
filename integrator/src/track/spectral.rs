//! Spectral tracking (Kutz, Habel, Li & Novák 2017, "Spectral and Decomposition Tracking
//! for Rendering Heterogeneous Volumes", §4, Alg. 2): one free flight for all of a path's
//! wavelengths in a chromatic medium. Tentative collisions follow a common majorant
//! `μ̄ ≥ max_λ μ_t(x, λ)`; at each, the event — absorption, scattering or null — is chosen with
//! probabilities `P_a, P_s, P_n` that need no PDF, and every wavelength's weight is multiplied
//! by `μ_event(λ) / (μ̄ P_event)`, so each wavelength's estimate stays unbiased.

use super::ray_medium::RayMedium;
use crate::rng::Pcg32;
use crate::spectrum::Spectrum;

/// How the event probabilities are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventProbabilities {
    /// `P_e ∝ max_λ μ_e(λ)` (the paper's eq. 14).
    Max,
    /// `P_e ∝ mean_λ |w_λ| μ_e(λ)`, weighted by the path's throughput so far (eq. 15):
    /// wavelengths the path has already lost count less.
    History,
}

/// What a spectral-tracking flight ended in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpectralEvent {
    /// Scattered at `t`.
    Scatter(f32),
    /// Absorbed: the path ends.
    Absorb,
    /// Left the medium.
    Escape,
}

/// One spectral-tracking flight through `m`, whose intervals and extinction are the
/// common majorant's density field times `sigma_max` (so `m.mu(t) / sigma_max` is the
/// density `ρ`). The medium's coefficients per wavelength are `sigma_t[λ] · ρ` and
/// `albedo[λ]`. `weight` (the path's throughput, for [`EventProbabilities::History`]) is
/// multiplied in place by the flight's per-wavelength weights. Returns the event and the
/// lookups made.
#[allow(clippy::too_many_arguments)]
pub fn spectral_tracking<M: RayMedium, const N: usize>(
    m: &M,
    sigma_max: f32,
    sigma_t: &Spectrum<N>,
    albedo: &Spectrum<N>,
    choice: EventProbabilities,
    weight: &mut Spectrum<N>,
    rng: &mut Pcg32,
) -> (SpectralEvent, u32, u32) {
    spectral_decomposition_tracking(m, sigma_max, sigma_t, albedo, choice, false, weight, rng)
}

/// The event at a tentative collision of rate `mu_bar` where the wavelengths' extinction is
/// `mu_t[λ]`: chosen by `choice`, the weights updated; `Some(true)` for scattering,
/// `Some(false)` for absorption, `None` for a null event.
pub(crate) fn spectral_event<const N: usize>(
    mu_bar: f32,
    mu_t: &Spectrum<N>,
    albedo: &Spectrum<N>,
    choice: EventProbabilities,
    weight: &mut Spectrum<N>,
    rng: &mut Pcg32,
) -> Option<bool> {
    // μ_a, μ_s and μ_n per wavelength.
    let mut ev = [[0.0f32; N]; 3];
    for j in 0..N {
        ev[0][j] = mu_t[j] * (1.0 - albedo[j]);
        ev[1][j] = mu_t[j] * albedo[j];
        ev[2][j] = mu_bar - mu_t[j];
    }
    let score = |e: &[f32; N]| -> f32 {
        match choice {
            // Over the wavelengths the path still carries (a dropped one's weight is 0).
            EventProbabilities::Max => e
                .iter()
                .zip(weight.iter())
                .filter(|(_, w)| **w != 0.0)
                .fold(0.0f32, |a, (v, _)| a.max(v.abs())),
            EventProbabilities::History => {
                e.iter()
                    .zip(weight.iter())
                    .map(|(v, w)| (v * w).abs())
                    .sum::<f32>()
                    / N as f32
            }
        }
    };
    let p = [score(&ev[0]), score(&ev[1]), score(&ev[2])];
    let total = p[0] + p[1] + p[2];
    if total <= 0.0 {
        // Nothing left to carry (a zero throughput): end as absorbed.
        return Some(false);
    }
    let u = rng.next_f32() * total;
    let e = if u < p[0] {
        0
    } else if u < p[0] + p[1] {
        1
    } else {
        2
    };
    if e == 0 {
        return Some(false);
    }
    let pe = p[e] / total;
    for j in 0..N {
        weight[j] *= ev[e][j] / (mu_bar * pe);
    }
    (e == 1).then_some(true)
}

/// Spectral tracking, optionally combined with decomposition tracking \[KHLN17\] (`decompose`):
/// each interval's minorant is a homogeneous control whose tentative collisions (rate
/// `sigma_max · minorant`) need no lookup — its wavelengths' extinction is
/// `sigma_t[λ] · minorant` — and the residual `ρ − minorant` is spectrally tracked against the
/// rest of the majorant. Each tentative collision picks its event from its own component's
/// coefficients; the two Poisson processes superpose to the whole medium.
#[allow(clippy::too_many_arguments)]
pub fn spectral_decomposition_tracking<M: RayMedium, const N: usize>(
    m: &M,
    sigma_max: f32,
    sigma_t: &Spectrum<N>,
    albedo: &Spectrum<N>,
    choice: EventProbabilities,
    decompose: bool,
    weight: &mut Spectrum<N>,
    rng: &mut Pcg32,
) -> (SpectralEvent, u32, u32) {
    let (mut lookups, mut nulls) = (0, 0);
    let exp = |rate: f32, rng: &mut Pcg32| {
        if rate > 0.0 {
            -(1.0 - rng.next_f32()).ln() / rate
        } else {
            f32::INFINITY
        }
    };
    for iv in m.intervals(0.0, f32::INFINITY) {
        // Density units: the interval's bounds over sigma_max.
        let min = if decompose {
            (iv.minorant / sigma_max)
                .max(0.0)
                .min(iv.majorant / sigma_max)
        } else {
            0.0
        };
        let mu_c = sigma_max * min;
        let mu_r = iv.majorant - mu_c;
        let (mut tc, mut tr) = (iv.t0 + exp(mu_c, rng), iv.t0 + exp(mu_r, rng));
        loop {
            let control = tc < tr;
            let t = tc.min(tr);
            if t >= iv.t1 {
                break;
            }
            let (rate, mu_t): (f32, Spectrum<N>) = if control {
                (mu_c, sigma_t.map(|s| s * min))
            } else {
                lookups += 1;
                let rho = m.mu(t) / sigma_max;
                (mu_r, sigma_t.map(|s| s * (rho - min)))
            };
            match spectral_event(rate, &mu_t, albedo, choice, weight, rng) {
                Some(true) => return (SpectralEvent::Scatter(t), lookups, nulls),
                Some(false) => return (SpectralEvent::Absorb, lookups, nulls),
                None => nulls += 1,
            }
            if control {
                tc += exp(mu_c, rng);
            } else {
                tr += exp(mu_r, rng);
            }
        }
    }
    (SpectralEvent::Escape, lookups, nulls)
}

/// Ratio tracking for every wavelength through one set of tentative collisions of the
/// common majorant: `T_λ ≈ Π (1 − σ_t[λ] ρ(x) / μ̄)` (unbiased per wavelength; weights may
/// go negative only if the majorant did not bound a wavelength's extinction). Wavelengths
/// not in `carried` (dropped by [`drop_wavelengths`], which the majorant need not bound)
/// get 0.
pub fn spectral_ratio_tracking<M: RayMedium, const N: usize>(
    m: &M,
    sigma_max: f32,
    sigma_t: &Spectrum<N>,
    carried: &[bool; N],
    t_max: f32,
    rng: &mut Pcg32,
) -> (Spectrum<N>, u32) {
    let mut tr = carried.map(|c| if c { 1.0f32 } else { 0.0 });
    let mut lookups = 0;
    let mut tc = super::TentativeCollisions::new(m.intervals(0.0, t_max), |iv| iv.majorant);
    while let Some((t, mu_bar)) = tc.next(rng) {
        lookups += 1;
        let rho = m.mu(t) / sigma_max;
        for j in 0..N {
            tr[j] *= 1.0 - sigma_t[j] * rho / mu_bar;
        }
        if tr.iter().all(|v| v.abs() < 0.05) {
            // Russian roulette on small estimates, as ratio tracking does.
            if rng.next_f32() < 0.5 {
                return ([0.0; N], lookups);
            }
            for v in &mut tr {
                *v *= 2.0;
            }
        }
    }
    (tr, lookups)
}

/// Below this share of the path's largest weight, the wavelength that sets the common
/// majorant is rouletted by [`drop_wavelengths`].
pub const DROP_BELOW: f32 = 0.25;

/// Wavelength-wise Russian roulette at a path vertex: while the carried wavelength with the
/// largest extinction (the one that sets spectral tracking's common majorant) weighs less
/// than `DROP_BELOW` of the path's largest weight `w_max`, it survives with probability
/// `q = w / (DROP_BELOW · w_max)` and weight `w / q`, or is dropped (weight 0, no longer in
/// `carried`) and the next is tried.
///
/// Each wavelength's estimate stays unbiased — Russian roulette on one component of the
/// spectral estimator, with a probability that depends only on the path so far — and the
/// flights and shadow rays after it need a majorant only over the wavelengths still
/// carried. Spectral tracking's flights otherwise run at the bluest wavelength's majorant
/// for the whole path, long after the history probabilities [KHLN17, eq. 15] have stopped
/// counting that wavelength, so in a medium whose extinction spans an order of magnitude over
/// the spectrum most of their tentative collisions are for a wavelength the path no longer
/// carries. Returns how many wavelengths it dropped.
pub fn drop_wavelengths<const N: usize>(
    sigma_t: &Spectrum<N>,
    weight: &mut Spectrum<N>,
    carried: &mut [bool; N],
    rng: &mut Pcg32,
) -> u32 {
    let mut dropped = 0;
    loop {
        let top = (0..N)
            .filter(|&j| carried[j])
            .fold(0.0f32, |m, j| m.max(weight[j]));
        let Some(j) = (0..N)
            .filter(|&j| carried[j])
            .max_by(|&a, &b| sigma_t[a].total_cmp(&sigma_t[b]))
        else {
            return dropped;
        };
        if top <= 0.0 {
            return dropped;
        }
        let q = weight[j] / (DROP_BELOW * top);
        if q >= 1.0 {
            return dropped;
        }
        if rng.next_f32() < q {
            weight[j] /= q;
            return dropped;
        }
        weight[j] = 0.0;
        carried[j] = false;
        dropped += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wavelength-wise roulette keeps every wavelength's expected weight (each is a Russian
    /// roulette of its own), drops only the wavelengths that set the majorant, in order of
    /// extinction, and never the path's largest weight.
    #[test]
    fn dropping_wavelengths_keeps_each_expected_weight() {
        let mut rng = Pcg32::new(5, 9);
        let sigma_t = [140.0f32, 80.0, 28.0, 12.0];
        for start in [
            [0.01f32, 0.05, 0.6, 1.0],
            [0.02, 0.9, 0.4, 0.1],
            [1.0, 0.5, 0.3, 0.2],
        ] {
            let n = 200_000;
            let (mut sum, mut sq) = ([0.0f64; 4], [0.0f64; 4]);
            for _ in 0..n {
                let mut w = start;
                let mut carried = [true; 4];
                drop_wavelengths(&sigma_t, &mut w, &mut carried, &mut rng);
                let top = (0..4)
                    .max_by(|&a, &b| start[a].total_cmp(&start[b]))
                    .unwrap();
                assert!(carried[top] && w[top] == start[top], "{start:?} → {w:?}");
                for j in 0..4 {
                    assert_eq!(carried[j], w[j] > 0.0);
                    // Dropped only behind every wavelength of larger extinction.
                    if !carried[j] {
                        assert!((0..j).all(|k| !carried[k]), "{carried:?}");
                    }
                    sum[j] += f64::from(w[j]);
                    sq[j] += f64::from(w[j]).powi(2);
                }
            }
            for j in 0..4 {
                let mean = sum[j] / n as f64;
                let sd = ((sq[j] / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
                assert!(
                    (mean - f64::from(start[j])).abs() <= 4.0 * sd + 1e-7,
                    "{start:?}: wavelength {j} mean {mean} ± {sd}"
                );
            }
        }
        // A weight of 0 (a wavelength the path lost) is dropped, the others kept as they are.
        let mut w = [0.0f32, 1.0, 0.9, 0.8];
        let mut carried = [true; 4];
        assert_eq!(
            drop_wavelengths(&sigma_t, &mut w, &mut carried, &mut rng),
            1
        );
        assert_eq!(
            (w, carried),
            ([0.0, 1.0, 0.9, 0.8], [false, true, true, true])
        );
    }

    /// The bound on one collision's weight factor `μ_e(λ) / (μ̄ P_e)` under the maximum
    /// probabilities (Kutz et al. 2017, eq. 14): `P_e = max_λ μ_e(λ) / Σ_e' max_λ μ_e'(λ)`
    /// and `μ_e(λ) ≤ max_λ μ_e(λ)` give `factor ≤ Σ_e max_λ μ_e(λ) / μ̄`, at most 3 (each
    /// maximum is at most μ̄), and 1 for a grey medium. Under the history probabilities
    /// (eq. 15) factors are non-negative but unbounded (a wavelength the path has lost counts
    /// less); both keep every weight finite.
    #[test]
    fn collision_weights_stay_within_the_papers_bounds() {
        let mut rng = Pcg32::new(17, 3);
        for case in 0..20_000 {
            let grey = case % 5 == 0;
            let mut mu_t = [0.0f32; 4];
            let mut albedo = [0.0f32; 4];
            for j in 0..4 {
                mu_t[j] = if grey && j > 0 {
                    mu_t[0]
                } else {
                    5.0 * rng.next_f32()
                };
                albedo[j] = if grey && j > 0 {
                    albedo[0]
                } else {
                    rng.next_f32()
                };
            }
            let peak = mu_t.iter().copied().fold(0.0f32, f32::max);
            let mu_bar = peak * (1.0 + 2.0 * rng.next_f32()) + 1e-3;
            let max_of = |f: &dyn Fn(usize) -> f32| (0..4).map(f).fold(0.0f32, f32::max);
            let sum_max = max_of(&|j| mu_t[j] * (1.0 - albedo[j]))
                + max_of(&|j| mu_t[j] * albedo[j])
                + max_of(&|j| mu_bar - mu_t[j]);
            let bound = sum_max / mu_bar;
            assert!(bound <= 3.0 + 1e-5);
            for choice in [EventProbabilities::Max, EventProbabilities::History] {
                let mut w = [1.0f32; 4];
                let before = w;
                let event = spectral_event(mu_bar, &mu_t, &albedo, choice, &mut w, &mut rng);
                for j in 0..4 {
                    let factor = w[j] / before[j];
                    assert!(factor.is_finite() && factor >= 0.0, "{choice:?}: {factor}");
                    if choice == EventProbabilities::Max && event != Some(false) {
                        assert!(
                            factor <= bound * (1.0 + 1e-5),
                            "factor {factor} above {bound} (μ̄ {mu_bar}, μ_t {mu_t:?}, albedo {albedo:?})"
                        );
                        if grey {
                            assert!((factor - 1.0).abs() < 1e-4, "grey factor {factor}");
                        }
                    }
                }
            }
        }
    }
}
