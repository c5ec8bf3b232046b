//! Exact colour in grey media. Where every instance's extinction and albedo are the same at
//! every wavelength, nothing a path samples depends on its wavelengths: its throughput is
//! one number `τ`, and each light (or flame) it reaches adds `τ · S(λ)`. The film's XYZ is
//! then `Σ τ ∫ S c̄ dλ`, and estimating the integral from the path's wavelengths (the
//! spectral estimate) only adds colour noise. With `render.exact_colour` each spectrum `S`
//! a grey path meets is replaced by a *proxy* at the path's wavelengths whose XYZ estimate
//! is `∫ S c̄ dλ` exactly: the conditional expectation over the wavelengths given the path
//! (Rao–Blackwellisation), so the image keeps its mean and loses the colour noise. The
//! integrals are the tables' sums ([`crate::spectrum::xyz_of`]), which the spectral estimate
//! converges to; Planck's law is tabulated over temperature.

use std::sync::OnceLock;

use crate::spectrum::{xyz_of, PlanckAt, Spectrum, XyzWeights};

/// Spectra at a path's `N` wavelengths that the film reads as given XYZ: with `K` the
/// 3 × `N` matrix of the path's [`XyzWeights`] (the film's XYZ of radiance `l` is `K l`),
/// the proxy of `xyz` is `Kᵀ (K Kᵀ)⁻¹ xyz`, the smallest spectrum with `K l = xyz`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct XyzProxy<const N: usize> {
    /// Row `j`: `(K Kᵀ)⁻¹ k_j`.
    p: [[f32; 3]; N],
}

impl<const N: usize> XyzProxy<N> {
    /// The proxy of the path whose film weights are `k`; `None` for fewer than three
    /// wavelengths (`K Kᵀ` is singular) or weights that do not span XYZ.
    pub fn new(k: &XyzWeights<N>) -> Option<XyzProxy<N>> {
        if N < 3 {
            return None;
        }
        let mut g = [[0.0f64; 3]; 3];
        for kj in &k.k {
            for (a, row) in g.iter_mut().enumerate() {
                for (b, v) in row.iter_mut().enumerate() {
                    *v += f64::from(kj[a]) * f64::from(kj[b]);
                }
            }
        }
        let inv = inverse(&g)?;
        Some(XyzProxy {
            p: k.k.map(|kj| {
                [0, 1, 2].map(|a| {
                    let v: f64 = (0..3).map(|b| inv[a][b] * f64::from(kj[b])).sum();
                    v as f32
                })
            }),
        })
    }

    /// The spectrum the film reads as `xyz`.
    #[inline]
    pub fn of(&self, xyz: [f32; 3]) -> Spectrum<N> {
        self.p
            .map(|p| p[0] * xyz[0] + p[1] * xyz[1] + p[2] * xyz[2])
    }
}

/// The inverse of a symmetric positive 3 × 3 matrix, or `None` when it is (near) singular.
fn inverse(g: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |i: usize, j: usize| {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
        g[i1][j1] * g[i2][j2] - g[i1][j2] * g[i2][j1]
    };
    let det = g[0][0] * c(0, 0) + g[0][1] * c(0, 1) + g[0][2] * c(0, 2);
    let scale = g[0][0] * g[1][1] * g[2][2];
    if !(det.is_finite() && det > 1e-9 * scale) {
        return None;
    }
    Some([0, 1, 2].map(|i| [0, 1, 2].map(|j| c(j, i) / det)))
}

/// Planck's law's XYZ ([`xyz_of`] of `B(λ, T)` in W·sr⁻¹·m⁻²·nm⁻¹, as
/// [`PlanckAt::radiance`]) at `kelvin`: from a table, 300 K to 10⁵ K, integrated directly
/// above it; 0 below 300 K, where a blackbody's visible radiance is under 10⁻¹² of a 1000 K
/// one's. The table is indexed by the bits of the f32 temperature (64 intervals an octave,
/// so no logarithm) and holds `ln Y`, `X / Y` and `Z / Y` as cubic Hermite polynomials
/// between its nodes, from the values and temperature derivatives there (`∂B/∂T` in closed
/// form): relative error under 4·10⁻⁶ from 1000 K, under 10⁻⁵ below (tested; f32 rounding
/// of the coefficients, not the cubic, sets it), at one `exp` an evaluation where Planck's
/// law at four wavelengths takes four. Linear pieces needed 1024 nodes an octave to stay
/// within 10⁻⁵ and 2·10⁻⁵, and their 8,600 integrals took 0.2 s of the first flame a
/// process met (measured); these 540 nodes, two integrals each, take an eighth of the work.
pub fn planck_xyz(kelvin: f32) -> [f32; 3] {
    const LO: f32 = 300.0;
    const HI: f32 = 1e5;
    /// Mantissa bits below the index: 2^(23 − 17) = 64 intervals an octave. Octave
    /// boundaries fall on nodes (300 = 2⁸ · (1 + 11/64)), where the bits stop being linear in
    /// the temperature.
    const SHIFT: u32 = 17;
    /// Per interval and channel, the cubic's coefficients in the fraction `f` of the way.
    static T: OnceLock<Vec<[[f32; 4]; 3]>> = OnceLock::new();
    if kelvin.is_nan() || kelvin < LO {
        return [0.0; 3];
    }
    if kelvin >= HI {
        let k = f64::from(kelvin);
        return xyz_of(|nm| planck_f64(f64::from(nm), k)).map(|v| v as f32);
    }
    let rows = T.get_or_init(|| {
        let n = ((HI.to_bits() - LO.to_bits()) >> SHIFT) as usize + 1;
        let node = |i: usize| f64::from(f32::from_bits(LO.to_bits() + ((i as u32) << SHIFT)));
        // Each node's channels and their derivatives in the temperature.
        let at = |t: f64| {
            let [x, y, z] = xyz_of(|nm| planck_f64(f64::from(nm), t));
            let [dx, dy, dz] = xyz_of(|nm| planck_dt_f64(f64::from(nm), t));
            let dln = dy / y;
            (
                [y.ln(), x / y, z / y],
                [dln, dx / y - x / y * dln, dz / y - z / y * dln],
            )
        };
        let nodes: Vec<_> = (0..=n).map(|i| (node(i), at(node(i)))).collect();
        nodes
            .windows(2)
            .map(|w| {
                let ((t0, (p0, m0)), (t1, (p1, m1))) = (w[0], w[1]);
                let h = t1 - t0;
                [0, 1, 2].map(|k| {
                    let (d0, d1) = (h * m0[k], h * m1[k]);
                    let c2 = 3.0 * (p1[k] - p0[k]) - 2.0 * d0 - d1;
                    let c3 = 2.0 * (p0[k] - p1[k]) + d0 + d1;
                    [p0[k], d0, c2, c3].map(|c| c as f32)
                })
            })
            .collect()
    });
    let d = kelvin.to_bits() - LO.to_bits();
    let row = &rows[(d >> SHIFT) as usize];
    let f = (d & ((1 << SHIFT) - 1)) as f32 * (1.0 / (1u32 << SHIFT) as f32);
    let cubic = |c: &[f32; 4]| c[0] + f * (c[1] + f * (c[2] + f * c[3]));
    let y = cubic(&row[0]).exp();
    [y * cubic(&row[1]), y, y * cubic(&row[2])]
}

/// Planck's law in f64 with [`PlanckAt`]'s units (W·sr⁻¹·m⁻²·nm⁻¹, λ in nm), for the table:
/// [`crate::spectrum::planck`] is f32, whose `exp` overflows below ~540 nm at 300 K and whose
/// rounding at large `c2/(λT)` would put 4·10⁻⁵ of error into the table's cool end (measured).
fn planck_f64(nm: f64, kelvin: f64) -> f64 {
    C1 / nm.powi(5) / ((C2 / (nm * kelvin)).exp_m1())
}

/// The radiation constants of [`planck_f64`]: `c₁ = 2hc²` (W·nm⁴·sr⁻¹·m⁻², so that `B` is
/// per nm with λ in nm) and `c₂ = hc/k` (nm·K).
const C1: f64 = 1.191_042_972e20;
const C2: f64 = 1.438_776_877e7;

/// `∂B/∂T` of [`planck_f64`]: `B · (x / T) / (1 − e⁻ˣ)` with `x = c₂ / (λ T)`.
fn planck_dt_f64(nm: f64, kelvin: f64) -> f64 {
    let x = C2 / (nm * kelvin);
    planck_f64(nm, kelvin) * (x / kelvin) / -(-x).exp_m1()
}

/// Blackbody radiance at a path's wavelengths: Planck's law at each, or in a grey scene with
/// exact colour the proxy of its XYZ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BlackbodyAt<const N: usize> {
    Sampled(PlanckAt<N>),
    Exact(XyzProxy<N>),
}

impl<const N: usize> BlackbodyAt<N> {
    /// `B(λ, kelvin)` at every wavelength (see [`PlanckAt::radiance`]), or its proxy.
    #[inline]
    pub fn radiance(&self, kelvin: f32) -> Spectrum<N> {
        match self {
            BlackbodyAt::Sampled(p) => p.radiance(kelvin),
            BlackbodyAt::Exact(x) => x.of(planck_xyz(kelvin)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::{d65, d65_xyz, rgb_coefficients, rgb_illuminant, Blackbody, Wavelengths};

    /// Every path's proxy, over a fine sweep of hero wavelengths, reads back as its XYZ
    /// (4 and 8 wavelengths); one wavelength has none.
    #[test]
    fn a_proxy_reads_back_as_its_xyz_at_every_hero_wavelength() {
        fn sweep<const N: usize>() {
            for i in 0..2000 {
                let w = Wavelengths::<N>::sample(i as f32 / 2000.0);
                let k = XyzWeights::new(&w);
                let p = XyzProxy::new(&k).expect("four or more wavelengths span XYZ");
                for xyz in [[0.3, 0.5, 0.9], [1.0, 1.0, 1.0], [2.0, 0.1, 0.0]] {
                    let back = k.xyz(&p.of(xyz));
                    for (b, x) in back.iter().zip(xyz) {
                        assert!(
                            (b - x).abs() < 2e-5 * (1.0 + x),
                            "{back:?} for {xyz:?} at {i}"
                        );
                    }
                }
            }
        }
        sweep::<4>();
        sweep::<8>();
        assert!(XyzProxy::new(&XyzWeights::new(&Wavelengths::<1>::sample(0.3))).is_none());
    }

    /// The table of Planck's XYZ against its direct integral, 300 K to beyond its end.
    #[test]
    fn planck_xyz_matches_the_direct_integral() {
        // The worst relative error below and above 1000 K.
        let mut worst = [0.0f64; 2];
        for i in 0..=3000 {
            let t = 300.0 * (1.0f64 / 300.0 * 2e5).powf(f64::from(i) / 3000.0);
            let want = xyz_of(|nm| planck_f64(f64::from(nm), t));
            let got = planck_xyz(t as f32);
            for (g, w) in got.iter().zip(want) {
                let k = usize::from(t >= 1000.0);
                worst[k] = worst[k].max((f64::from(*g) - w).abs() / w);
            }
        }
        assert!(
            worst[0] < 1e-5 && worst[1] < 4e-6,
            "relative errors {worst:?}"
        );
        assert_eq!(planck_xyz(299.0), [0.0; 3]);
        assert_eq!(planck_xyz(f32::NAN), [0.0; 3]);
    }

    /// What exact colour puts in place of each spectrum is what the spectral estimate
    /// converges to: the mean of `XyzWeights::xyz` over random hero wavelengths, for Planck
    /// at flame temperatures, D65, a blackbody light and an RGB illuminant, lies within 4
    /// standard errors of the exact XYZ.
    #[test]
    fn the_spectral_estimate_converges_to_the_exact_xyz() {
        let sun = Blackbody::new(5800.0, 2.0);
        let c = rgb_coefficients([0.2, 0.5, 0.9]);
        let b = crate::spectrum::band_xyz();
        let band = [0, 1, 2].map(|a| (0..3).map(|k| b[a][k] * f64::from(c[k])).sum::<f64>());
        type Case = (&'static str, Box<dyn Fn(f32) -> f32>, [f64; 3]);
        let cases: Vec<Case> = vec![
            (
                "planck 1800 K",
                Box::new(|nm| PlanckAt::new(&[nm]).radiance(1800.0)[0]),
                planck_xyz(1800.0).map(f64::from),
            ),
            (
                "planck 3000 K",
                Box::new(|nm| PlanckAt::new(&[nm]).radiance(3000.0)[0]),
                planck_xyz(3000.0).map(f64::from),
            ),
            (
                "d65",
                Box::new(|nm| d65(nm, 0.7)),
                d65_xyz(0.7).map(f64::from),
            ),
            (
                "sun",
                Box::new(move |nm| sun.at(nm)),
                sun.xyz().map(f64::from),
            ),
            (
                "rgb",
                Box::new(|nm| rgb_illuminant([0.2, 0.5, 0.9], nm)),
                band,
            ),
        ];
        let mut rng = crate::rng::Pcg32::new(7, 3);
        let n = 200_000;
        for (what, f, exact) in &cases {
            let (mut s, mut s2) = ([0.0f64; 3], [0.0f64; 3]);
            for _ in 0..n {
                let w = Wavelengths::<4>::sample(rng.next_f32());
                let est = XyzWeights::new(&w).xyz(&w.nm.map(f));
                for a in 0..3 {
                    s[a] += f64::from(est[a]);
                    s2[a] += f64::from(est[a]).powi(2);
                }
            }
            for a in 0..3 {
                let mean = s[a] / f64::from(n);
                let se = ((s2[a] / f64::from(n) - mean * mean) / f64::from(n)).sqrt();
                assert!(
                    (mean - exact[a]).abs() < 4.0 * se + 1e-6 * exact[a].abs(),
                    "{what}, channel {a}: estimate {mean} ± {se}, exact {}",
                    exact[a]
                );
            }
        }
    }
}
