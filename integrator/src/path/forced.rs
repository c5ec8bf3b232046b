//! Forced first scattering on camera rays: ratio tracking through, one tentative collision
//! kept by weighted reservoir sampling as the path's first vertex.

use crate::rng::Pcg32;
use crate::spectrum::Spectrum;

/// Forced first scattering's state along a camera ray
/// ([`delta_tracking_emissive`](super::gather::delta_tracking_emissive) given one): the ray is
/// ratio-tracked through — `w_j` is the product of `1 − μ_j/μ̄` over the tentative collisions so
/// far at wavelength `j`, the transmittance estimate once the walk ends — and one tentative
/// collision `x_i` is kept in proportion to `m_i = max_j a_ij`, where
/// `a_ij = w_ij μ_j(x_i)/μ̄(x_i)` (weighted reservoir sampling), the path's next vertex, with
/// weight `a_cj · Σ_i m_i / m_c` for the one kept, `c`. Then
/// `E[a_cj Σ_i m_i / m_c · L_j(x_c)] = Σ_i a_ij L_j(x_i)`, whose expectation is `∫ T_j μ_j L_j dt`,
/// and the background takes `w_j`: every camera sample both scatters and sees through, where delta
/// tracking draws one or the other. In a grey medium `a_cj = m_c` and the weight `Σ_i m_i`
/// telescopes to `1 − w` (before Russian roulette). In a chromatic one (a single instance) the
/// tentative collisions come at the common majorant of every wavelength, as spectral tracking's
/// [KHLN17]; the walk's sampling does not depend on the wavelength, so hero-wavelength MIS's PDF
/// ratios stay 1 over it.
pub(super) struct Forced<const N: usize> {
    pub(super) w: Spectrum<N>,
    /// `μ_j / μ` for the walk's extinction `μ` (all 1 in a grey medium).
    pub(super) scale: Spectrum<N>,
    pub(super) weight: f32,
    /// The vertex kept: its `t` and `a_cj / m_c`.
    pub(super) chosen: Option<(f32, Spectrum<N>)>,
}

impl<const N: usize> Forced<N> {
    /// The ratio-tracking weight below which Russian roulette plays (unbiased: kept with
    /// probability `max_j w_j / FLOOR`, every `w_j` scaled so that the largest is `FLOOR`).
    pub(super) const FLOOR: f32 = 0.05;

    /// The camera ray's transmittance estimate so far: the mean of the weights (the
    /// path's `escaped_first` once the walk ends).
    #[inline]
    pub(super) fn transmittance(&self) -> f32 {
        self.w.iter().sum::<f32>() / N as f32
    }

    pub(super) fn new(scale: Spectrum<N>) -> Self {
        Forced {
            w: [1.0; N],
            scale,
            weight: 0.0,
            chosen: None,
        }
    }

    /// A tentative collision at `t` where the walk's extinction is `mu` under rate `mu_bar`;
    /// `false` once the walk may stop (its weights rouletted to 0).
    pub(super) fn collide(&mut self, t: f32, mu: f32, mu_bar: f32, rng: &mut Pcg32) -> bool {
        let a: Spectrum<N> =
            std::array::from_fn(|j| self.w[j] * (mu * self.scale[j] / mu_bar).clamp(0.0, 1.0));
        let m = a.iter().fold(0.0f32, |m, &v| m.max(v));
        self.weight += m;
        if m > 0.0 && rng.next_f32() * self.weight < m {
            self.chosen = Some((t, a.map(|v| v / m)));
        }
        for (w, a) in self.w.iter_mut().zip(a) {
            *w -= a;
        }
        let top = self.w.iter().fold(0.0f32, |m, &v| m.max(v));
        if top < Self::FLOOR {
            if rng.next_f32() * Self::FLOOR < top {
                let k = Self::FLOOR / top;
                self.w = self.w.map(|w| if w == top { Self::FLOOR } else { w * k });
            } else {
                self.w = [0.0; N];
                return false;
            }
        }
        true
    }
}
