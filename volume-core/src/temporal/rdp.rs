//! Ramer–Douglas–Peucker simplification of one voxel's curve `(time, value)` to a
//! tolerance, as Wrenninge 2016 compresses temporally unstructured voxels: keep the first and
//! last samples, and recursively the sample farthest (in value, at its time) from the line
//! between the kept ends of its span while that distance exceeds the tolerance.
//!
//! It never invents density: a zero sample next to a non-zero one is always kept (Open VKL's
//! compressor does the same), so every dropped zero lies in a chain of zeros between two kept
//! zeros, where linear interpolation stays 0.

/// How far a compressed curve may stray from a sample: `max(absolute, relative · |value|)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    pub absolute: f32,
    pub relative: f32,
}

impl Tolerance {
    /// The error allowed at a sample of value `v`.
    #[inline]
    pub fn at(&self, v: f32) -> f32 {
        self.absolute.max(self.relative * v.abs())
    }
}

/// The kept samples of `curve` (sorted by time, at least one sample), in time order.
pub fn compress(curve: &[(f32, f32)], tol: Tolerance) -> Vec<(f32, f32)> {
    let n = curve.len();
    if n <= 2 {
        return curve.to_vec();
    }
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    for i in 0..n {
        let zero = curve[i].1 == 0.0;
        let next_to_nonzero =
            (i > 0 && curve[i - 1].1 != 0.0) || (i + 1 < n && curve[i + 1].1 != 0.0);
        if zero && next_to_nonzero {
            keep[i] = true;
        }
    }
    // RDP between consecutive kept samples, with an explicit stack.
    let anchors: Vec<usize> = (0..n).filter(|&i| keep[i]).collect();
    let mut stack: Vec<(usize, usize)> = anchors.windows(2).map(|w| (w[0], w[1])).collect();
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let ((ta, va), (tb, vb)) = (curve[a], curve[b]);
        let mut worst = (0usize, 0.0f32);
        for (i, &(t, v)) in curve.iter().enumerate().take(b).skip(a + 1) {
            let line = if tb > ta {
                va + (vb - va) * (t - ta) / (tb - ta)
            } else {
                va
            };
            // Excess over this sample's own tolerance: > 0 means the line is too far.
            let excess = (v - line).abs() - tol.at(v);
            if excess > worst.1 {
                worst = (i, excess);
            }
        }
        if worst.1 > 0.0 {
            keep[worst.0] = true;
            stack.push((a, worst.0));
            stack.push((worst.0, b));
        }
    }
    (0..n).filter(|&i| keep[i]).map(|i| curve[i]).collect()
}

/// The compressed curve's value at `t`: linear between kept samples, constant beyond the
/// ends.
pub fn interpolate(kept: &[(f32, f32)], t: f32) -> f32 {
    let i = kept.partition_point(|&(ti, _)| ti <= t);
    if i == 0 {
        return kept.first().map_or(0.0, |s| s.1);
    }
    if i == kept.len() {
        return kept[kept.len() - 1].1;
    }
    let ((t0, v0), (t1, v1)) = (kept[i - 1], kept[i]);
    if t1 > t0 {
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    } else {
        v0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn curve() -> impl Strategy<Value = Vec<(f32, f32)>> {
        // Up to 64 samples over [0, 1): runs of zeros and of smooth or noisy density.
        prop::collection::vec((0u8..4, 0.0f32..5.0), 1..64).prop_map(|v| {
            let n = v.len();
            v.into_iter()
                .enumerate()
                .map(|(i, (kind, x))| {
                    let t = i as f32 / n as f32;
                    let value = match kind {
                        0 => 0.0,
                        1 => x,
                        _ => (t * 6.0).sin().abs() * x,
                    };
                    (t, value)
                })
                .collect()
        })
    }

    proptest! {
        #[test]
        fn the_error_bound_holds_at_every_sample_and_zeros_stay_zero(
            c in curve(),
            abs in 0.0f32..0.5,
            rel in 0.0f32..0.2,
        ) {
            let tol = Tolerance { absolute: abs, relative: rel };
            let kept = compress(&c, tol);
            prop_assert_eq!(kept.first(), c.first());
            prop_assert_eq!(kept.last(), c.last());
            prop_assert!(kept.len() <= c.len());
            for &(t, v) in &c {
                let got = interpolate(&kept, t);
                prop_assert!((got - v).abs() <= tol.at(v) + 1e-5, "t {} v {} got {}", t, v, got);
                if v == 0.0 {
                    prop_assert!(got == 0.0, "invented density {} at t {}", got, t);
                }
            }
        }
    }

    #[test]
    fn a_linear_ramp_compresses_to_its_ends_and_a_chain_of_zeros_to_its_edges() {
        let ramp: Vec<(f32, f32)> = (0..11).map(|i| (i as f32 / 10.0, i as f32)).collect();
        let tol = Tolerance {
            absolute: 1e-4,
            relative: 0.0,
        };
        assert_eq!(compress(&ramp, tol), vec![(0.0, 0.0), (1.0, 10.0)]);
        let zeros = [
            (0.0, 0.0),
            (0.1, 0.0),
            (0.2, 0.0),
            (0.3, 2.0),
            (0.4, 0.0),
            (0.5, 0.0),
        ];
        let kept = compress(
            &zeros,
            Tolerance {
                absolute: 1.0,
                relative: 0.0,
            },
        );
        // The zeros beside the 2 stay, the chain's interior goes; the 2 exceeds the tolerance.
        assert_eq!(
            kept,
            vec![(0.0, 0.0), (0.2, 0.0), (0.3, 2.0), (0.4, 0.0), (0.5, 0.0)]
        );
        // Within a wide tolerance the peak may go, but the zeros around it stay zero.
        let wide = compress(
            &zeros,
            Tolerance {
                absolute: 10.0,
                relative: 0.0,
            },
        );
        assert!(zeros.iter().all(|&(t, _)| interpolate(&wide, t) == 0.0));
    }
}
