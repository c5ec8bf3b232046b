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

/// A PCG32 generator.
#[derive(Debug, Clone)]
pub struct Pcg32 {
    state: u64,
    inc: u64,
}

impl Pcg32 {
    const MUL: u64 = 6364136223846793005;

    /// A generator seeded by `seed` on stream `stream`.
    pub fn new(seed: u64, stream: u64) -> Pcg32 {
        let mut r = Pcg32 {
            state: 0,
            inc: (stream << 1) | 1,
        };
        r.next_u32();
        r.state = r.state.wrapping_add(seed);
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
}
