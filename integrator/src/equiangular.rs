//! Equi-angular sampling (Kulla & Fajardo 2012, "Importance Sampling Techniques for Path
//! Tracing in Participating Media", §3, eqs. 4–6): a distance along a ray drawn with density
//! proportional to `1 / r²` towards a point, which cancels a point light's inverse-square
//! falloff. Along the ray `x(t) = o + t·d` (unit `d`) and a light at `c`: with `Δ` the `t` of
//! the point closest to `c` and `D` its distance, `t = Δ + D tan θ` for `θ` uniform between
//! the angles of the range's ends, and `pdf(t) = D / ((θ_b − θ_a)(D² + (t − Δ)²))`.

use glam::DVec3;

/// Equi-angular sampling of `t ∈ [a, b]` on one ray towards one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquiAngular {
    delta: f64,
    dist: f64,
    theta_a: f64,
    theta_b: f64,
}

impl EquiAngular {
    /// For the ray `origin + t·dir` (unit `dir`) over `[a, b]` towards `light`; `None` when
    /// the range is empty or the light lies on the ray's line (the density is then a spike).
    pub fn new(origin: DVec3, dir: DVec3, a: f64, b: f64, light: DVec3) -> Option<EquiAngular> {
        let delta = (light - origin).dot(dir);
        let dist = (light - origin - delta * dir).length();
        // NaN fails both tests too.
        if b.partial_cmp(&a) != Some(std::cmp::Ordering::Greater) || dist.is_nan() || dist <= 1e-9 {
            return None;
        }
        let theta_a = ((a - delta) / dist).atan();
        let theta_b = ((b - delta) / dist).atan();
        (theta_b > theta_a).then_some(EquiAngular {
            delta,
            dist,
            theta_a,
            theta_b,
        })
    }

    /// The distance at `u ∈ [0, 1)`.
    pub fn sample(&self, u: f32) -> f64 {
        let theta = self.theta_a + f64::from(u) * (self.theta_b - self.theta_a);
        self.delta + self.dist * theta.tan()
    }

    /// The density of distance `t` (0 outside the range).
    pub fn pdf(&self, t: f64) -> f64 {
        let theta = ((t - self.delta) / self.dist).atan();
        if theta < self.theta_a - 1e-9 || theta > self.theta_b + 1e-9 {
            return 0.0;
        }
        let x = t - self.delta;
        self.dist / ((self.theta_b - self.theta_a) * (self.dist * self.dist + x * x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_follow_the_density_and_it_integrates_to_one() {
        let ea = EquiAngular::new(DVec3::ZERO, DVec3::X, 0.2, 3.0, DVec3::new(1.0, 0.3, 0.0))
            .expect("sampler");
        // ∫ pdf = 1 by the midpoint rule.
        let n = 200_000;
        let h = 2.8 / n as f64;
        let total: f64 = (0..n).map(|i| ea.pdf(0.2 + (i as f64 + 0.5) * h) * h).sum();
        assert!((total - 1.0).abs() < 1e-6, "∫ pdf = {total}");
        // The sampled distances' histogram against the density's integral over each bin.
        let bins = 14;
        let mut counts = vec![0u32; bins];
        let m = 140_000;
        for k in 0..m {
            let t = ea.sample((k as f32 + 0.5) / m as f32);
            assert!((0.2..=3.0).contains(&t), "t {t}");
            counts[(((t - 0.2) / 2.8 * bins as f64) as usize).min(bins - 1)] += 1;
        }
        for (b, &c) in counts.iter().enumerate() {
            let (lo, hi) = (0.2 + 0.2 * b as f64, 0.4 + 0.2 * b as f64);
            let p: f64 = (0..1000)
                .map(|i| ea.pdf(lo + (i as f64 + 0.5) * (hi - lo) / 1000.0) * (hi - lo) / 1000.0)
                .sum();
            let got = f64::from(c) / m as f64;
            assert!((got - p).abs() < 1e-3, "bin {b}: {got} vs {p}");
        }
        assert_eq!(ea.pdf(3.5), 0.0);
        assert!(EquiAngular::new(DVec3::ZERO, DVec3::X, 0.0, 1.0, DVec3::X * 2.0).is_none());
    }
}
