//! The scene's volumes along one world ray: one instance's majorant walk, several merged,
//! or one under Eulerian blur, behind the one [`RayMedium`] the trackers take.

use volume_core::walk::{Interval, MajorantWalk};
use volume_core::WorldRay;

use crate::motion::{EulerianRay, Motion};
use crate::render::Instance;
use crate::track::ray_medium::{Merge, Scaled};
use crate::track::{Extinction, MergedRay, RayMedium, SingleRay};

/// The scene's volumes along one world ray: one walk, or several merged.
pub(super) enum Rays<'a, W> {
    One(SingleRay<'a, W>),
    Many(MergedRay<'a, W>),
    /// One volume under Eulerian blur, at the path's time (time-resolved volumes are
    /// `One`: their extinction reads the curves).
    Eulerian(EulerianRay<'a, W>, SingleRay<'a, W>),
}

/// [`Rays`]' intervals.
pub(super) enum RaysIter<A, B, C> {
    One(A),
    Many(B),
    Eulerian(C),
}

impl<A, B, C> Iterator for RaysIter<A, B, C>
where
    A: Iterator<Item = Interval>,
    B: Iterator<Item = Interval>,
    C: Iterator<Item = Interval>,
{
    type Item = Interval;
    #[inline]
    fn next(&mut self) -> Option<Interval> {
        match self {
            RaysIter::One(a) => a.next(),
            RaysIter::Many(b) => b.next(),
            RaysIter::Eulerian(c) => c.next(),
        }
    }
}

impl<W: MajorantWalk> RayMedium for Rays<'_, W> {
    type Intervals<'b>
        = RaysIter<
        Scaled<W::Walk<'b>>,
        Merge<Scaled<W::Walk<'b>>>,
        Scaled<std::option::IntoIter<Interval>>,
    >
    where
        Self: 'b;
    #[inline]
    fn intervals(&self, t_min: f32, t_max: f32) -> Self::Intervals<'_> {
        match self {
            Rays::One(r) => RaysIter::One(r.intervals(t_min, t_max)),
            Rays::Many(m) => RaysIter::Many(m.intervals(t_min, t_max)),
            Rays::Eulerian(e, _) => RaysIter::Eulerian(e.intervals(t_min, t_max)),
        }
    }
    #[inline]
    fn mu(&self, t: f32) -> f32 {
        match self {
            Rays::One(r) => r.mu(t),
            Rays::Many(m) => m.mu(t),
            Rays::Eulerian(e, _) => e.mu(t),
        }
    }
}

impl<'a, W> Rays<'a, W> {
    /// The instances' walks of `ray` up to `far` (a camera ray's holdout; infinite
    /// otherwise), each with the extinction `ext(k, instance)`.
    pub(super) fn new(
        instances: &[Instance<'a, W>],
        ray: &WorldRay,
        far: f32,
        time: f32,
        ext: impl Fn(usize, &Instance<'a, W>) -> Extinction<'a>,
    ) -> Option<Rays<'a, W>> {
        let mut parts = instances.iter().enumerate().filter_map(|(k, i)| {
            Some(SingleRay {
                walk: i.walk,
                ext: ext(k, i),
                ray: i.volume.walk_ray(ray)?,
                far,
            })
        });
        if instances.len() == 1 {
            return Some(Rays::single(&instances[0], parts.next()?, ray, time));
        }
        let parts: Vec<_> = parts.collect();
        (parts.len() == instances.len()).then_some(Rays::Many(MergedRay { parts }))
    }

    /// One instance's walk `one` of world ray `world`, at the path's `time` when it moves.
    pub(super) fn single(
        instance: &Instance<'a, W>,
        one: SingleRay<'a, W>,
        world: &WorldRay,
        time: f32,
    ) -> Rays<'a, W> {
        match instance.motion {
            Some(Motion::Eulerian(motion)) => Rays::Eulerian(
                EulerianRay {
                    motion,
                    single: one,
                    world: *world,
                    dt: time,
                },
                one,
            ),
            _ => Rays::One(one),
        }
    }

    /// Each instance's walk of the ray.
    pub(super) fn parts(&self) -> &[SingleRay<'a, W>] {
        match self {
            Rays::One(r) | Rays::Eulerian(_, r) => std::slice::from_ref(r),
            Rays::Many(m) => &m.parts,
        }
    }
}

/// The rays a flight that gathers emission runs along: the world ray, what its tentative collisions
/// are drawn against (`sampling`: extinction plus the emission-sampling rate,
/// [`PathMedia::sampling_rays`](super::media::PathMedia::sampling_rays)) and the real extinction
/// they are tested against.
pub(super) struct EmissiveRays<'r, 'a, W> {
    pub(super) world: &'r WorldRay,
    pub(super) sampling: &'r Rays<'a, W>,
    pub(super) real: &'r Rays<'a, W>,
}
