//! One bound over the whole volume: the baseline every benchmark compares against
//! (Mitsuba 3's choice). Its one interval is the ray's overlap with the box of cells where
//! the field can be non-zero.

use crate::bounds::{mixed, mixed_mean, Bounds, CellBounds};
use crate::space::{CellBox, WalkRay};
use crate::volume::Mix;

use super::{Interval, MajorantWalk};

/// The global majorant and minorant over the occupied box.
#[derive(Debug, Clone, PartialEq)]
pub struct GlobalBound {
    pub(crate) extent: CellBox,
    pub(crate) bounds: Bounds,
}

impl GlobalBound {
    /// Builds from the cell bounds of a volume.
    pub fn build(cells: &CellBounds) -> GlobalBound {
        let extent = cells.tight_box(Mix::SUM);
        GlobalBound {
            extent,
            bounds: cells.reduce_stored(extent),
        }
    }

    /// The occupied box in walk space.
    pub fn extent(&self) -> CellBox {
        self.extent
    }

    /// Per-channel bounds.
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// The same bound over its box grown by `cells` on every side, with minorants 0: it
    /// still bounds any field whose values come from within `cells` of a point (a field
    /// advected by at most that far, as Eulerian motion blur looks it up).
    pub fn dilated(&self, cells: i32) -> GlobalBound {
        let mut bounds = self.bounds;
        for b in &mut bounds {
            b.min = 0.0;
            b.mean = b.max;
        }
        GlobalBound {
            extent: CellBox {
                min: self.extent.min - glam::IVec3::splat(cells),
                max: self.extent.max + glam::IVec3::splat(cells),
            },
            bounds,
        }
    }
}

impl MajorantWalk for GlobalBound {
    type Walk<'a> = std::option::IntoIter<Interval>;

    fn walk(&self, ray: &WalkRay, t_min: f32, t_max: f32, mix: Mix) -> Self::Walk<'_> {
        let (majorant, minorant) = mixed(&self.bounds, mix);
        let mean = mixed_mean(&self.bounds, mix);
        if self.extent.is_empty() || majorant <= 0.0 {
            return None.into_iter();
        }
        self.extent
            .clip(ray, t_min, t_max)
            .map(|(t0, t1)| Interval {
                t0,
                t1,
                majorant,
                minorant,
                mean,
            })
            .into_iter()
    }
}
