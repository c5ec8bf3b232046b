//! PCG32 (O'Neill 2014, "PCG: a family of simple fast space-efficient statistically good
//! algorithms for random number generation"): 64-bit LCG state, XSH-RR output. Streams are
//! selected by the increment, so each pixel or path gets an independent, reproducible one.

/// A source of uniform random numbers in [0, 1): what the null-collision trackers draw from.
/// [`Pcg32`] in the renderer; a host's own generator through the C ABI.
pub trait Random {
    /// Uniform in [0, 1).
    fn next_f32(&mut self) -> f32;
}

impl Random for Pcg32 {
    #[inline(always)]
    fn next_f32(&mut self) -> f32 {
        Pcg32::next_f32(self)
    }
}

/// 2⁶⁴ over the golden ratio, odd: Weyl-sequence increment of SplitMix64.
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function (Steele, Lea & Flood 2014, "Fast splittable pseudorandom
/// number generators", with Stafford's Mix13 constants): a bijection of 64-bit words in
/// which every input bit changes every output bit with probability about ½.
fn mix64(v: u64) -> u64 {
    let mut z = v.wrapping_add(GOLDEN);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A PCG32 generator.
#[derive(Debug, Clone)]
pub struct Pcg32 {
    state: u64,
    inc: u64,
}

impl Pcg32 {
    const MUL: u64 = 6364136223846793005;

    /// A generator seeded by `seed` on stream `stream`.
    ///
    /// PCG's own initialisation (`pcg32_srandom_r`) puts the first state at a linear
    /// function of the seed and the increment, `(2 stream + 1 + seed) · M + 2 stream + 1`, so
    /// streams whose numbers are near (neighbouring pixels) or seeds that are near start
    /// from related states, and their first outputs correlate: up to 0.1 between streams 22
    /// apart in the third draw, far beyond chance. Both are therefore put through a 64-bit
    /// mixer first ([`mix64`]), so that every pair starts from unrelated states and
    /// increments; the test below measures what neighbouring pixels and seeds draw.
    pub fn new(seed: u64, stream: u64) -> Pcg32 {
        let key = mix64(seed);
        let mut r = Pcg32 {
            state: 0,
            inc: (mix64(stream ^ key) << 1) | 1,
        };
        r.next_u32();
        r.state = r
            .state
            .wrapping_add(mix64(key ^ stream.wrapping_mul(GOLDEN)));
        r.next_u32();
        r
    }

    /// The generator with raw state `state` and increment `inc` (as [`Pcg32::parts`] gives
    /// them; the increment is forced odd), for state kept outside Rust.
    pub fn from_parts(state: u64, inc: u64) -> Pcg32 {
        Pcg32 {
            state,
            inc: inc | 1,
        }
    }

    /// The raw `(state, increment)`.
    pub fn parts(&self) -> (u64, u64) {
        (self.state, self.inc)
    }

    /// 32 uniformly random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(Self::MUL).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1), 24 bits of precision.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_mean_and_variance() {
        let mut r = Pcg32::new(42, 7);
        let n = 200_000;
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let x = r.next_f32() as f64;
            assert!((0.0..1.0).contains(&x));
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // σ of the mean is sqrt(1/12 / n) ≈ 6.5e-4.
        assert!(
            (mean - 0.5).abs() < 4.0 * (1.0 / 12.0 / n as f64).sqrt(),
            "mean {mean}"
        );
        assert!((var - 1.0 / 12.0).abs() < 2e-3, "variance {var}");
        let mut a = Pcg32::new(1, 1);
        let mut b = Pcg32::new(1, 2);
        assert_ne!(a.next_u32(), b.next_u32(), "streams differ");
    }

    /// The correlation over `n` streams `s` of draw `k` of `a(s)` and of `b(s)`.
    fn correlation(n: u64, k: usize, a: impl Fn(u64) -> Pcg32, b: impl Fn(u64) -> Pcg32) -> f64 {
        let draw = |mut r: Pcg32| {
            (0..=k)
                .map(|_| f64::from(r.next_f32()))
                .last()
                .unwrap_or(0.0)
        };
        let (mut sx, mut sy, mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for s in 0..n {
            let (x, y) = (draw(a(s)), draw(b(s)));
            (sx, sy, sxy, sxx, syy) = (sx + x, sy + y, sxy + x * y, sxx + x * x, syy + y * y);
        }
        let m = n as f64;
        let cov = sxy / m - sx / m * (sy / m);
        cov / ((sxx / m - (sx / m).powi(2)) * (syy / m - (sy / m).powi(2))).sqrt()
    }

    /// A render draws each pixel's filter jitter, lens point and time first, from the stream
    /// of its index under the pass's seed (the shot's seed plus the pass times 2⁶⁴/φ). Over
    /// 40 000 pixels, those first four draws of pixels 1, 2, 3, 4, 8, 13, 22, 29, 85, 320 and
    /// 1024 apart (horizontal neighbours, vertical ones in a 320-pixel frame, …), and of one
    /// pixel under seeds 1 apart (two renders merged) or one pass apart, correlate no more
    /// than chance allows: under 5 standard errors (1/√n) each, of 96 pairs. PCG's own
    /// seeding fails it, with 0.097 between pixels 22 apart (draw 2); over distances 1 to 256
    /// and draws 0 to 2 it put 82 of 768 pairs beyond 4.5 standard errors (100 000 pixels),
    /// the mixed seeding none (the worst 3.7).
    #[test]
    fn neighbouring_pixels_seeds_and_passes_draw_uncorrelated_numbers() {
        let n = 40_000;
        let limit = 5.0 / (n as f64).sqrt();
        let mut worst = (0.0f64, String::new());
        let mut check = |what: String, corr: f64| {
            if corr.abs() > worst.0 {
                worst = (corr.abs(), what);
            }
        };
        for k in 0..4 {
            for seed in [1u64, 3] {
                for lag in [1u64, 2, 3, 4, 8, 13, 22, 29, 85, 320, 1024] {
                    let c =
                        correlation(n, k, |s| Pcg32::new(seed, s), |s| Pcg32::new(seed, s + lag));
                    check(format!("seed {seed}, pixels {lag} apart, draw {k}"), c);
                }
            }
            let c = correlation(n, k, |s| Pcg32::new(1, s), |s| Pcg32::new(2, s));
            check(format!("seeds 1 and 2, draw {k}"), c);
            let c = correlation(
                n,
                k,
                |s| Pcg32::new(1, s),
                |s| Pcg32::new(1u64.wrapping_add(GOLDEN), s),
            );
            check(format!("passes 0 and 1, draw {k}"), c);
        }
        assert!(
            worst.0 < limit,
            "{}: correlation {:.4} (limit {limit:.4})",
            worst.1,
            worst.0
        );
    }
}
