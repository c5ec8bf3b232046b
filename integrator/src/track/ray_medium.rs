//! The extinction along one world ray through the scene's volumes, as the null-collision
//! trackers see it: majorant intervals in extinction units (per unit `t`) front to back, and
//! the extinction at a `t`. One volume: its walk scaled by σ. Several volume instances that
//! may overlap: their walks merged front to back, the bounds of the instances an interval
//! overlaps summed (a sum of majorants bounds the sum of fields), the extinction summed.
//! `t` is world distance along the ray for every instance (walk rays share the world ray's
//! parameter, see volume-core `space.rs`).

use volume_core::space::WalkRay;
use volume_core::walk::{Interval, MajorantWalk};

use super::Extinction;

/// Majorant intervals and extinction along one ray.
pub trait RayMedium {
    type Intervals<'b>: Iterator<Item = Interval>
    where
        Self: 'b;
    /// Intervals within `[t_min, t_max]` whose majorant, minorant and mean are extinctions
    /// per unit `t`, front to back, skipping empty space.
    fn intervals(&self, t_min: f32, t_max: f32) -> Self::Intervals<'_>;
    /// The extinction at `t`.
    fn mu(&self, t: f32) -> f32;
}

/// One volume's walk of a ray, with its extinction scale, up to where the ray ends. Copy
/// whatever the walk is (it holds the walk by reference).
pub struct SingleRay<'a, W> {
    pub walk: &'a W,
    pub ext: Extinction<'a>,
    pub ray: WalkRay,
    /// Where the ray ends (a camera ray's holdout; infinite otherwise): its intervals stop
    /// there whatever `t_max` a tracker asks for, so every tracker sees the medium end.
    pub far: f32,
}

impl<W> Clone for SingleRay<'_, W> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<W> Copy for SingleRay<'_, W> {}

impl<'a, W> SingleRay<'a, W> {
    /// `walk`'s intervals of `ray` under `ext`, the whole ray.
    pub fn new(walk: &'a W, ext: &Extinction<'a>, ray: &WalkRay) -> SingleRay<'a, W> {
        SingleRay {
            walk,
            ext: *ext,
            ray: *ray,
            far: f32::INFINITY,
        }
    }
}

/// A walk's intervals with their bounds scaled by σ.
pub struct Scaled<I> {
    inner: I,
    sigma: f32,
}

impl<I> Scaled<I> {
    /// `inner`'s intervals with bounds times `sigma`.
    pub fn new(inner: I, sigma: f32) -> Scaled<I> {
        Scaled { inner, sigma }
    }
}

impl<I: Iterator<Item = Interval>> Iterator for Scaled<I> {
    type Item = Interval;
    #[inline(always)]
    fn next(&mut self) -> Option<Interval> {
        let iv = self.inner.next()?;
        Some(Interval {
            majorant: iv.majorant * self.sigma,
            minorant: iv.minorant * self.sigma,
            mean: iv.mean * self.sigma,
            ..iv
        })
    }
}

impl<W: MajorantWalk> RayMedium for SingleRay<'_, W> {
    type Intervals<'b>
        = Scaled<W::Walk<'b>>
    where
        Self: 'b;
    #[inline]
    fn intervals(&self, t_min: f32, t_max: f32) -> Self::Intervals<'_> {
        Scaled {
            inner: self
                .walk
                .walk(&self.ray, t_min, t_max.min(self.far), self.ext.mix),
            sigma: self.ext.sigma,
        }
    }
    #[inline(always)]
    fn mu(&self, t: f32) -> f32 {
        self.ext.at(self.ray.at(t))
    }
}

/// Several volumes' walks of one world ray, merged.
pub struct MergedRay<'a, W> {
    pub parts: Vec<SingleRay<'a, W>>,
}

impl<W: MajorantWalk> RayMedium for MergedRay<'_, W> {
    type Intervals<'b>
        = Merge<Scaled<W::Walk<'b>>>
    where
        Self: 'b;
    fn intervals(&self, t_min: f32, t_max: f32) -> Self::Intervals<'_> {
        Merge::new(
            self.parts
                .iter()
                .map(|p| p.intervals(t_min, t_max))
                .collect(),
            t_min,
        )
    }
    fn mu(&self, t: f32) -> f32 {
        self.parts.iter().map(|p| p.mu(t)).sum()
    }
}

/// Front-to-back merge of interval streams: each output interval lies between consecutive
/// end points of the inputs, with the bounds of the inputs that cover it summed.
pub struct Merge<I> {
    parts: Vec<(I, Option<Interval>)>,
    t: f32,
}

impl<I: Iterator<Item = Interval>> Merge<I> {
    pub fn new(iters: Vec<I>, t_min: f32) -> Merge<I> {
        Merge {
            parts: iters
                .into_iter()
                .map(|mut it| {
                    let first = it.next();
                    (it, first)
                })
                .collect(),
            t: t_min,
        }
    }
}

impl<I: Iterator<Item = Interval>> Iterator for Merge<I> {
    type Item = Interval;
    fn next(&mut self) -> Option<Interval> {
        loop {
            // Drop the intervals that end at or before t.
            let mut next_start = f32::INFINITY;
            for (it, cur) in &mut self.parts {
                while cur.is_some_and(|c| c.t1 <= self.t) {
                    *cur = it.next();
                }
                if let Some(c) = cur {
                    next_start = next_start.min(c.t0);
                }
            }
            if next_start == f32::INFINITY {
                return None;
            }
            // Skip a gap no input covers.
            let t0 = self.t.max(next_start);
            let mut t1 = f32::INFINITY;
            let mut sum = Interval {
                t0,
                t1,
                majorant: 0.0,
                minorant: 0.0,
                mean: 0.0,
            };
            for c in self.parts.iter().filter_map(|(_, c)| c.as_ref()) {
                if c.t0 <= t0 {
                    t1 = t1.min(c.t1);
                    sum.majorant += c.majorant;
                    sum.minorant += c.minorant;
                    sum.mean += c.mean;
                } else {
                    t1 = t1.min(c.t0);
                }
            }
            self.t = t1;
            if t1 > t0 {
                sum.t1 = t1;
                return Some(sum);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(t0: f32, t1: f32, m: f32) -> Interval {
        Interval {
            t0,
            t1,
            majorant: m,
            minorant: m / 2.0,
            mean: m * 0.75,
        }
    }

    #[test]
    fn merged_intervals_cover_each_input_once_with_summed_bounds() {
        let a = vec![iv(0.0, 2.0, 1.0), iv(3.0, 5.0, 2.0)];
        let b = vec![iv(1.0, 4.0, 10.0), iv(6.0, 7.0, 20.0)];
        let got: Vec<Interval> = Merge::new(vec![a.into_iter(), b.into_iter()], 0.0).collect();
        let want = [
            (0.0, 1.0, 1.0),
            (1.0, 2.0, 11.0),
            (2.0, 3.0, 10.0),
            (3.0, 4.0, 12.0),
            (4.0, 5.0, 2.0),
            (6.0, 7.0, 20.0),
        ];
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, (t0, t1, m)) in got.iter().zip(want) {
            assert_eq!((g.t0, g.t1, g.majorant), (t0, t1, m), "{got:?}");
            assert_eq!(g.minorant, m / 2.0);
        }
        // One input passes through unchanged.
        let one: Vec<Interval> =
            Merge::new(vec![vec![iv(0.5, 1.0, 3.0)].into_iter()], 0.0).collect();
        assert_eq!(one, vec![iv(0.5, 1.0, 3.0)]);
    }
}
