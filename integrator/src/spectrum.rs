//! Spectra for hero-wavelength sampling \[WND*14\]: `N` wavelengths per path, the hero drawn
//! uniformly over 360–830 nm and the others by stratified rotation, so each is uniform
//! and together they stratify the range. Radiance is carried per wavelength and turned into
//! CIE 1931 XYZ by the colour-matching functions, then into linear Rec.709 (sRGB) primaries.

use std::sync::OnceLock;

/// Shortest wavelength sampled, nm.
pub const LAMBDA_MIN: f32 = 360.0;
/// Longest wavelength sampled, nm.
pub const LAMBDA_MAX: f32 = 830.0;
const RANGE: f32 = LAMBDA_MAX - LAMBDA_MIN;

/// A value per wavelength.
pub type Spectrum<const N: usize> = [f32; N];

/// `N` wavelengths in nm: the hero and `N − 1` rotations of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wavelengths<const N: usize> {
    pub nm: [f32; N],
    /// Each wavelength's density ([`visible_pdf`]), nm⁻¹.
    pub pdf: [f32; N],
}

impl<const N: usize> Wavelengths<N> {
    /// The hero from `u`, the others `1 / N` apart from it in the sampling density's CDF
    /// (wrapping): Wilkie et al. 2014's stratified rotation, applied where the wavelengths
    /// are drawn. Each wavelength alone follows [`visible_pdf`].
    pub fn sample(u: f32) -> Wavelengths<N> {
        let mut nm = [0.0; N];
        let mut pdf = [0.0; N];
        for i in 0..N {
            // λ = 538 − atanh(z) / 0.0072, so cosh²(0.0072 (λ − 538)) = 1 / (1 − z²): the
            // density needs no transcendental function.
            let v = u + i as f32 / N as f32;
            let z = visible_z(if v >= 1.0 { v - 1.0 } else { v });
            nm[i] = from_visible_z(z);
            pdf[i] = VISIBLE_PDF_PEAK * (1.0 - z * z);
        }
        Wavelengths { nm, pdf }
    }

    /// The density of wavelength `i`, nm⁻¹.
    #[inline]
    pub fn pdf(&self, i: usize) -> f32 {
        self.pdf[i]
    }
}

/// A wavelength density over 360–830 nm shaped like the eye's sensitivity,
/// `0.0039398042 / cosh²(0.0072 (λ − 538))` (Radziszewski et al. 2009's fit, as pbrt-v4 uses):
/// colour noise falls because wavelengths the colour-matching functions weigh little are
/// drawn rarely.
pub fn visible_pdf(nm: f32) -> f32 {
    if !(LAMBDA_MIN..=LAMBDA_MAX).contains(&nm) {
        return 0.0;
    }
    let c = (0.0072 * (nm - 538.0)).cosh();
    VISIBLE_PDF_PEAK / (c * c)
}

/// The peak of [`visible_pdf`] (at 538 nm), nm⁻¹.
const VISIBLE_PDF_PEAK: f32 = 0.003_939_804;

/// Inverts the CDF of [`visible_pdf`] at `u` ∈ [0, 1).
pub fn sample_visible(u: f32) -> f32 {
    from_visible_z(visible_z(u))
}

/// `tanh(0.0072 (538 − λ))` of the wavelength at CDF value `u`.
#[inline]
fn visible_z(u: f32) -> f32 {
    0.856_910_6 - 1.827_502 * u
}

#[inline]
fn from_visible_z(z: f32) -> f32 {
    (538.0 - 138.888_89 * z.atanh()).clamp(LAMBDA_MIN, LAMBDA_MAX)
}

struct Tables {
    /// x̄, ȳ, z̄ at 360 … 830 nm in 1 nm steps.
    cmf: Vec<[f32; 3]>,
    /// D65 at 300 … 780 nm in 5 nm steps.
    d65: Vec<f32>,
    /// ∫ ȳ dλ (nm).
    y_integral: f32,
    /// ∫ D65 · ȳ dλ.
    d65_y: f32,
}

fn parse(csv: &str, cols: usize) -> Vec<Vec<f32>> {
    csv.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .take(cols)
                .map(|x| x.trim().parse::<f32>().unwrap_or(0.0))
                .collect()
        })
        .collect()
}

fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(|| {
        // CIE 1931 2° observer and D65, as tabulated by the CIE (integrator/data/PROVENANCE.md).
        let cmf: Vec<[f32; 3]> = parse(include_str!("../data/cie1931_2deg_xyz_cmf.csv"), 4)
            .iter()
            .map(|r| [r[1], r[2], r[3]])
            .collect();
        let d65: Vec<f32> = parse(include_str!("../data/cie_d65_spd.csv"), 2)
            .iter()
            .map(|r| r[1])
            .collect();
        let y_integral = cmf.iter().map(|c| c[1]).sum();
        let mut t = Tables {
            cmf,
            d65,
            y_integral,
            d65_y: 1.0,
        };
        t.d65_y = (0..=470)
            .map(|i| d65_at(&t, 360.0 + i as f32) * t.cmf[i][1])
            .sum();
        t
    })
}

fn d65_at(t: &Tables, nm: f32) -> f32 {
    let x = (nm - 300.0) / 5.0;
    let i = (x.max(0.0) as usize).min(t.d65.len() - 2);
    let f = (x - i as f32).clamp(0.0, 1.0);
    t.d65[i] * (1.0 - f) + t.d65[i + 1] * f
}

/// CIE 1931 x̄, ȳ, z̄ at `nm` (linear interpolation; 0 outside 360–830 nm).
pub fn cmf(nm: f32) -> [f32; 3] {
    let t = tables();
    let x = nm - LAMBDA_MIN;
    if !(0.0..=RANGE).contains(&x) {
        return [0.0; 3];
    }
    let i = (x as usize).min(t.cmf.len() - 2);
    let f = x - i as f32;
    let (a, b) = (t.cmf[i], t.cmf[i + 1]);
    [
        a[0] + f * (b[0] - a[0]),
        a[1] + f * (b[1] - a[1]),
        a[2] + f * (b[2] - a[2]),
    ]
}

/// `∫ f(λ) c̄(λ) dλ / ∫ ȳ dλ` over 360–830 nm on the tables' 1 nm grid (the sums that
/// normalise D65 and the blackbodies): the XYZ whose Monte Carlo estimate
/// [`XyzWeights::xyz`] makes from `f` at a path's wavelengths.
pub fn xyz_of(f: impl Fn(f32) -> f64) -> [f64; 3] {
    let t = tables();
    let mut s = [0.0f64; 3];
    for (i, c) in t.cmf.iter().enumerate() {
        let v = f(LAMBDA_MIN + i as f32);
        for (a, c) in s.iter_mut().zip(c) {
            *a += v * f64::from(*c);
        }
    }
    s.map(|x| x / f64::from(t.y_integral))
}

/// The RGB illuminant bands times D65 ([`rgb_illuminant`]) as XYZ: column `b` is band `b`'s.
pub(crate) fn band_xyz() -> &'static [[f64; 3]; 3] {
    static B: OnceLock<[[f64; 3]; 3]> = OnceLock::new();
    B.get_or_init(|| {
        let col = |b: usize| xyz_of(|nm| f64::from(d65(nm, 1.0) * rgb_bands(nm)[b]));
        let (r, g, bl) = (col(0), col(1), col(2));
        [0, 1, 2].map(|a| [r[a], g[a], bl[a]])
    })
}

/// The XYZ of [`d65`] at luminance `y` ([`xyz_of`]; Y = y).
pub fn d65_xyz(y: f32) -> [f32; 3] {
    static D: OnceLock<[f64; 3]> = OnceLock::new();
    let d = D.get_or_init(|| xyz_of(|nm| f64::from(d65(nm, 1.0))));
    d.map(|v| (v * f64::from(y)) as f32)
}

/// CIE D65 scaled to luminance `y` (Y = y): the colour of daylight, white in sRGB.
pub fn d65(nm: f32, y: f32) -> f32 {
    let t = tables();
    y * d65_at(t, nm) * t.y_integral / t.d65_y
}

/// Planck's law: spectral radiance of a blackbody at `kelvin`, W·sr⁻¹·m⁻²·nm⁻¹:
/// `c1 / λ⁵ / (exp(c2 / (λ T)) − 1)` with λ in nm, so that every term stays inside f32's
/// range over 360–830 nm (λ⁵ ≤ 4e14): the emission estimators call it at every
/// tentative collision in a flame, where f64 arithmetic and `exp` cost several per cent of
/// a fire render. See [`PlanckAt`] for a path's fixed wavelengths.
pub fn planck(nm: f32, kelvin: f32) -> f32 {
    PlanckAt::new(&[nm]).radiance(kelvin)[0]
}

/// Planck's law at `N` fixed wavelengths (a path's): the factors that depend on λ alone,
/// `c1 / λ⁵` and `c2 / λ`, computed once, so that each temperature costs one division and
/// then one `exp` and one division per wavelength.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanckAt<const N: usize> {
    c1_l5: [f32; N],
    c2_l: [f32; N],
}

impl<const N: usize> PlanckAt<N> {
    /// The factors at wavelengths `nm`.
    pub fn new(nm: &[f32; N]) -> PlanckAt<N> {
        // 2hc² (W·m²·sr⁻¹) × 10⁴⁵ (m⁵ → nm⁵) × 10⁻⁹ (per m → per nm).
        const C1: f32 = 1.191_042_9e20;
        // hc/k in nm·K.
        const C2: f32 = 1.438_776_9e7;
        PlanckAt {
            c1_l5: nm.map(|l| C1 / (l * l * l * l * l)),
            c2_l: nm.map(|l| C2 / l),
        }
    }

    /// The blackbody radiance at `kelvin` at every wavelength (0 below 1 K).
    #[inline]
    pub fn radiance(&self, kelvin: f32) -> Spectrum<N> {
        let inv_t = 1.0 / kelvin.max(1.0);
        // exp − 1 cancels where x = c2/(λT) is small, by f32's ε/x relative: under 1e-5
        // down to x = 0.017 (10⁶ K at 830 nm), far beyond any flame. Where exp(x) overflows
        // the radiance is 0.
        std::array::from_fn(|j| self.c1_l5[j] / ((self.c2_l[j] * inv_t).exp() - 1.0))
    }
}

/// A blackbody at a temperature, scaled to a luminance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blackbody {
    pub kelvin: f32,
    scale: f32,
    /// Its XYZ ([`xyz_of`]): Y is its luminance.
    xyz: [f32; 3],
}

impl Blackbody {
    /// The blackbody at `kelvin` whose luminance (Y) is `y`.
    pub fn new(kelvin: f32, y: f32) -> Blackbody {
        // Planck's XYZ at `kelvin`, scaled so that Y = y.
        let raw = xyz_of(|nm| f64::from(planck(nm, kelvin)));
        let scale = f64::from(y) / raw[1].max(f64::from(f32::MIN_POSITIVE));
        Blackbody {
            kelvin,
            scale: scale as f32,
            xyz: raw.map(|v| (v * scale) as f32),
        }
    }

    /// Its XYZ, integrated over the spectrum ([`xyz_of`]).
    pub fn xyz(&self) -> [f32; 3] {
        self.xyz
    }

    /// Its value at `nm`.
    #[inline]
    pub fn at(&self, nm: f32) -> f32 {
        self.scale * planck(nm, self.kelvin)
    }
}

/// The Monte Carlo estimate of XYZ from radiance `l` at wavelengths `w` (each of density
/// [`Wavelengths::pdf`]), normalised so that a constant spectrum of 1 has Y = 1.
pub fn to_xyz<const N: usize>(l: &Spectrum<N>, w: &Wavelengths<N>) -> [f32; 3] {
    XyzWeights::new(w).xyz(l)
}

/// The factors that turn radiance at a path's wavelengths into XYZ (see [`to_xyz`]),
/// computed once per path for all the spectra it estimates.
pub struct XyzWeights<const N: usize> {
    pub(crate) k: [[f32; 3]; N],
}

impl<const N: usize> XyzWeights<N> {
    pub fn new(w: &Wavelengths<N>) -> XyzWeights<N> {
        let y = tables().y_integral;
        XyzWeights {
            k: std::array::from_fn(|i| {
                let k = 1.0 / (w.pdf(i) * y * N as f32);
                cmf(w.nm[i]).map(|c| c * k)
            }),
        }
    }

    /// The XYZ estimate of radiance `l`.
    #[inline]
    pub fn xyz(&self, l: &Spectrum<N>) -> [f32; 3] {
        let mut xyz = [0.0f32; 3];
        for (v, k) in l.iter().zip(&self.k) {
            for a in 0..3 {
                xyz[a] += v * k[a];
            }
        }
        xyz
    }
}

/// Linear Rec.709 RGB illuminants as spectra: three smooth bands (blue below ~490 nm, red
/// above ~590 nm, green between, summing to 1) times D65, mixed with coefficients chosen so
/// the spectrum's sRGB is exactly the RGB asked for. White is D65. Saturated colours may ask
/// for negative coefficients, so the spectrum can dip below 0 at some wavelengths; its
/// colour is still right. (Jakob & Hanika 2019 is the bounded choice for reflectances.)
pub fn rgb_illuminant(rgb: [f32; 3], nm: f32) -> f32 {
    rgb_illuminant_from_coefficients(rgb_coefficients(rgb), nm)
}

/// [`rgb_illuminant`] from precomputed [`rgb_coefficients`].
#[inline]
pub fn rgb_illuminant_from_coefficients(c: [f32; 3], nm: f32) -> f32 {
    let b = rgb_bands(nm);
    d65(nm, 1.0) * (c[0] * b[0] + c[1] * b[1] + c[2] * b[2])
}

/// The band weights (red, green, blue) at `nm`.
fn rgb_bands(nm: f32) -> [f32; 3] {
    let s = |x: f32| 1.0 / (1.0 + (-x).exp());
    let r = s((nm - 590.0) / 20.0);
    let b = 1.0 - s((nm - 490.0) / 20.0);
    [r, (1.0 - r - b).max(0.0), b]
}

/// Coefficients of the bands that reproduce `rgb` (see [`rgb_illuminant`]).
pub fn rgb_coefficients(rgb: [f32; 3]) -> [f32; 3] {
    static INV: OnceLock<[[f32; 3]; 3]> = OnceLock::new();
    let inv = INV.get_or_init(band_matrix_inverse);
    let mut c = [0.0f32; 3];
    for (i, ci) in c.iter_mut().enumerate() {
        *ci = inv[i][0] * rgb[0] + inv[i][1] * rgb[1] + inv[i][2] * rgb[2];
    }
    c
}

/// The inverse of the matrix whose column j is the sRGB of band j times D65.
// Index loops mirror the matrix algebra.
#[allow(clippy::needless_range_loop)]
fn band_matrix_inverse() -> [[f32; 3]; 3] {
    let t = tables();
    // Column j: the sRGB of band j times D65.
    let mut m = [[0.0f64; 3]; 3];
    for j in 0..3 {
        let mut xyz = [0.0f32; 3];
        for i in 0..=470 {
            let nm = 360.0 + i as f32;
            let v = d65(nm, 1.0) * rgb_bands(nm)[j] / t.y_integral;
            for a in 0..3 {
                xyz[a] += v * t.cmf[i][a];
            }
        }
        let c = xyz_to_linear_srgb(xyz);
        for i in 0..3 {
            m[i][j] = f64::from(c[i]);
        }
    }
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let mut inv = [[0.0f32; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let (a, b) = ((j + 1) % 3, (j + 2) % 3);
            let (c, d) = ((i + 1) % 3, (i + 2) % 3);
            inv[i][j] = ((m[a][c] * m[b][d] - m[a][d] * m[b][c]) / det) as f32;
        }
    }
    inv
}

/// CIE XYZ (D65 white) to linear ACEScg (AP1 primaries, ACES white): Bradford adaptation
/// D65 → D60 followed by XYZ → AP1 (SMPTE ST 2065-1 / Academy S-2014-004).
pub fn xyz_to_acescg(c: [f32; 3]) -> [f32; 3] {
    const M: [[f32; 3]; 3] = [
        [1.660_577_3, -0.315_296, -0.241_509_6],
        [-0.659_922_8, 1.608_394_1, 0.017_298_66],
        [0.009_002_519, -0.003_566_886, 0.913_644_2],
    ];
    [0, 1, 2].map(|i| M[i][0] * c[0] + M[i][1] * c[1] + M[i][2] * c[2])
}

/// CIE XYZ to linear Rec.709 / sRGB primaries (D65 white).
pub fn xyz_to_linear_srgb(c: [f32; 3]) -> [f32; 3] {
    let [x, y, z] = c;
    [
        3.240_454_2 * x - 1.537_138_5 * y - 0.498_531_4 * z,
        -0.969_266 * x + 1.876_010_8 * y + 0.041_556 * z,
        0.055_643_4 * x - 0.204_025_9 * y + 1.057_225_2 * z,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn d65_is_white_in_srgb_and_tables_load() {
        // Integrate D65 (Y = 1) exactly over 1 nm steps: sRGB (1, 1, 1).
        let t = tables();
        assert_eq!(t.cmf.len(), 471);
        let mut xyz = [0.0f32; 3];
        for i in 0..=470 {
            let nm = 360.0 + i as f32;
            let c = cmf(nm);
            for a in 0..3 {
                xyz[a] += d65(nm, 1.0) * c[a] / t.y_integral;
            }
        }
        let rgb = xyz_to_linear_srgb(xyz);
        for c in rgb {
            assert!((c - 1.0).abs() < 0.01, "D65 → sRGB {rgb:?}");
        }
    }

    #[test]
    fn hero_wavelengths_estimate_luminance_without_bias() {
        // A constant spectrum of 1 has Y = 1; the estimator's mean over u must be 1.
        let n = 20_000;
        let mut sum = 0.0f64;
        for k in 0..n {
            let w = Wavelengths::<4>::sample((k as f32 + 0.5) / n as f32);
            sum += f64::from(to_xyz(&[1.0; 4], &w)[1]);
            for l in w.nm {
                assert!((LAMBDA_MIN..LAMBDA_MAX).contains(&l));
            }
        }
        assert!(
            (sum / n as f64 - 1.0).abs() < 2e-3,
            "mean Y {}",
            sum / n as f64
        );
    }

    #[test]
    fn the_visible_density_integrates_to_one_and_sampling_follows_it() {
        let integral: f64 = (0..47_000)
            .map(|k| f64::from(visible_pdf(360.0 + (k as f32 + 0.5) * 0.01)) * 0.01)
            .sum();
        assert!((integral - 1.0).abs() < 2e-3, "∫pdf = {integral}");
        // The CDF at the sample of u is u.
        for k in 1..20 {
            let u = k as f32 / 20.0;
            let l = sample_visible(u);
            let cdf: f64 = (0..((l - 360.0) * 100.0) as usize)
                .map(|j| f64::from(visible_pdf(360.0 + (j as f32 + 0.5) * 0.01)) * 0.01)
                .sum();
            assert!((cdf - f64::from(u)).abs() < 3e-3, "u {u}: λ {l}, cdf {cdf}");
        }
    }

    #[test]
    fn rgb_illuminants_round_trip_to_their_rgb() {
        let t = tables();
        for rgb in [
            [1.0f32, 1.0, 1.0],
            [0.8, 0.3, 0.1],
            [0.05, 0.2, 0.9],
            [2.0, 0.0, 0.0],
        ] {
            let mut xyz = [0.0f32; 3];
            for i in 0..=470 {
                let nm = 360.0 + i as f32;
                let v = rgb_illuminant(rgb, nm) / t.y_integral;
                for (x, c) in xyz.iter_mut().zip(t.cmf[i]) {
                    *x += v * c;
                }
            }
            let back = xyz_to_linear_srgb(xyz);
            for c in 0..3 {
                assert!(
                    (back[c] - rgb[c]).abs() < 2e-3 * rgb[c].abs().max(1.0),
                    "{rgb:?} → {back:?}"
                );
            }
        }
    }

    #[test]
    fn d65_white_is_acescg_white() {
        let [x, y, z] = [0.950_47f32, 1.0, 1.088_83];
        for c in xyz_to_acescg([x, y, z]) {
            assert!((c - 1.0).abs() < 1e-3, "{c}");
        }
    }

    #[test]
    fn planck_in_f32_matches_the_f64_formula() {
        // Planck's law in SI units and f64, against the f32 form, over the visible range
        // and the temperatures shots use (a cold 1 K body radiates nothing visible).
        let exact = |nm: f64, t: f64| {
            let (h, c, k) = (6.626_070_15e-34, 2.997_924_58e8, 1.380_649e-23);
            let l = nm * 1e-9;
            2.0 * h * c * c / (l.powi(5) * ((h * c / (l * k * t)).exp() - 1.0)) * 1e-9
        };
        for t in [500.0f32, 800.0, 1500.0, 3000.0, 6500.0, 20000.0, 1e6] {
            // f32's rounding of x = c2/λT moves exp(x) by about x · 6e-8 (x ≤ 80 here); where
            // exp(x) leaves f32's range the radiance is 0 instead of under 1e-35 of the peak.
            let peak = exact(2.898e6 / f64::from(t), f64::from(t));
            for nm in (360..=830).step_by(10) {
                let (a, b) = (planck(nm as f32, t), exact(f64::from(nm), f64::from(t)));
                let err = (f64::from(a) - b).abs();
                assert!(err <= 1e-5 * b + 1e-35 * peak, "{nm} nm {t} K: {a} vs {b}");
            }
        }
        assert_eq!(planck(550.0, 1.0), 0.0);
        assert_eq!(planck(550.0, 0.0), 0.0);
        // A path's wavelengths at once: each within the same bound.
        let w = Wavelengths::<4>::sample(0.37);
        for t in [800.0f32, 1500.0, 3000.0] {
            let peak = exact(2.898e6 / f64::from(t), f64::from(t));
            for (a, nm) in PlanckAt::new(&w.nm).radiance(t).into_iter().zip(w.nm) {
                let b = exact(f64::from(nm), f64::from(t));
                let err = (f64::from(a) - b).abs();
                assert!(err <= 1e-5 * b + 1e-35 * peak, "{nm} nm {t} K: {a} vs {b}");
            }
        }
    }

    #[test]
    fn planck_peaks_where_wien_says() {
        // Wien: λ_max = 2.898e6 nm·K / T.
        let t = 5800.0;
        let peak = (300..1000)
            .map(|nm| (nm, planck(nm as f32, t)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|p| p.0)
            .unwrap_or(0);
        assert!((peak as f32 - 2.898e6 / t).abs() < 3.0, "peak at {peak} nm");
        // Normalised blackbody has the asked luminance.
        let tb = tables();
        let b = Blackbody::new(3000.0, 2.0);
        let y: f32 = (0..=470)
            .map(|i| b.at(360.0 + i as f32) * tb.cmf[i][1])
            .sum::<f32>()
            / tb.y_integral;
        assert!((y - 2.0).abs() < 1e-3, "Y {y}");
    }
}
