//! Spaces and conventions: world ↔ index transforms, where a voxel's value sits, and the
//! *walk space* in which structures and trackers step through cells.
//!
//! - **World space**: the scene's units (metres in the shipped caches).
//! - **Index space**: OpenVDB's voxel coordinates, `world = index · M` with M affine.
//! - **Grid space** `g`: index space shifted so that voxel `i`'s value sits exactly at
//!   `g = i`. Under [`VoxelCenter::Index`] (OpenVDB's convention) `g = index`; under
//!   [`VoxelCenter::Cell`] (Mantaflow, Cycles: the value at the cell centre `i + ½`)
//!   `g = index − ½`.
//! - **Walk space** `h`: grid space shifted so that the pieces on which the looked-up
//!   field is simple are the unit cubes `[c, c+1)` of integer cells `c`:
//!   with [`Lookup::Nearest`] `h = g + ½` and cell `c` holds voxel `c` (constant);
//!   with [`Lookup::Trilinear`] `h = g` and cell `c` interpolates voxels `c … c+1`
//!   (a trilinear polynomial, a cubic along a ray).
//!
//! Rays keep their parameter `t` in every space: transforms are affine and directions are
//! transformed without normalising, so a `t` found in walk space is the world `t`.

use glam::{DMat3, DVec3, Vec3};

/// How the renderer reconstructs a field between voxels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Lookup {
    /// The value of the nearest voxel: piecewise constant.
    Nearest,
    /// Trilinear interpolation of the 8 surrounding voxels.
    Trilinear,
}

impl Lookup {
    /// The name shot files and the command line give it: `nearest` or `trilinear`.
    pub fn name(self) -> &'static str {
        match self {
            Lookup::Nearest => "nearest",
            Lookup::Trilinear => "trilinear",
        }
    }

    /// The lookup [`Lookup::name`] names (`None` for any other word, such as `auto`).
    pub fn from_name(name: &str) -> Option<Lookup> {
        match name {
            "nearest" => Some(Lookup::Nearest),
            "trilinear" => Some(Lookup::Trilinear),
            _ => None,
        }
    }
}

/// Where a voxel's value sits inside its index cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VoxelCenter {
    /// At the integer index point `i` (OpenVDB's convention).
    Index,
    /// At `i + ½` (Mantaflow's and Cycles' cell-centred convention; only under it do a
    /// Mantaflow frame's base and noise-upres grids line up).
    Cell,
}

impl VoxelCenter {
    /// The name shot files and `plume convert --center` give it: `index` or `cell`.
    pub fn name(self) -> &'static str {
        match self {
            VoxelCenter::Index => "index",
            VoxelCenter::Cell => "cell",
        }
    }

    /// Where it puts the values, in words: `cell centres` or `index points`.
    pub fn describe(self) -> &'static str {
        match self {
            VoxelCenter::Index => "index points",
            VoxelCenter::Cell => "cell centres",
        }
    }

    /// The centre [`VoxelCenter::name`] names (`None` for any other word, such as `auto`).
    pub fn from_name(name: &str) -> Option<VoxelCenter> {
        match name {
            "index" => Some(VoxelCenter::Index),
            "cell" => Some(VoxelCenter::Cell),
            _ => None,
        }
    }

    /// Index-space position of voxel 0's value along each axis.
    pub fn offset(self) -> f64 {
        match self {
            VoxelCenter::Index => 0.0,
            VoxelCenter::Cell => 0.5,
        }
    }
}

/// Walk-space coordinate minus index-space coordinate, per axis.
pub fn walk_shift(lookup: Lookup, center: VoxelCenter) -> f64 {
    let nearest = match lookup {
        Lookup::Nearest => 0.5,
        Lookup::Trilinear => 0.0,
    };
    nearest - center.offset()
}

/// An error in a transform.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpaceError {
    #[error("transform is not affine: its last column is {0:?}, not (0, 0, 0, 1)")]
    NotAffine([f64; 4]),
    #[error("transform is singular (determinant {0:e})")]
    Singular(f64),
    #[error("transform has a NaN or infinite entry")]
    NotFinite,
}

/// An affine index ↔ world map: `world = linear · index + translation` (column vectors).
/// Rotations, shears and non-uniform scales are allowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndexTransform {
    linear: DMat3,
    translation: DVec3,
    inverse: DMat3,
}

impl IndexTransform {
    /// A uniform scale by `voxel_size` (world units per voxel), no translation.
    ///
    /// # Panics
    /// When `voxel_size` is not a positive finite number (use [`IndexTransform::new`] for
    /// sizes that come from input).
    pub fn uniform(voxel_size: f64) -> IndexTransform {
        IndexTransform::new(DMat3::from_diagonal(DVec3::splat(voxel_size)), DVec3::ZERO)
            .expect("a positive uniform scale is invertible")
    }

    /// From a linear part and a translation.
    pub fn new(linear: DMat3, translation: DVec3) -> Result<IndexTransform, SpaceError> {
        if !linear.is_finite() || !translation.is_finite() {
            return Err(SpaceError::NotFinite);
        }
        let det = linear.determinant();
        if det.abs() < 1e-300 || !det.is_finite() {
            return Err(SpaceError::Singular(det));
        }
        Ok(IndexTransform {
            linear,
            translation,
            inverse: linear.inverse(),
        })
    }

    /// From OpenVDB's index-to-world `Mat4d`: row-major, row-vector convention
    /// (`world = [i j k 1] · M`), translation in the last row.
    pub fn from_vdb_mat4(m: &[f64; 16]) -> Result<IndexTransform, SpaceError> {
        if m.iter().any(|x| !x.is_finite()) {
            return Err(SpaceError::NotFinite);
        }
        let last = [m[3], m[7], m[11], m[15]];
        if last != [0.0, 0.0, 0.0, 1.0] {
            return Err(SpaceError::NotAffine(last));
        }
        // Row r of M is the world image of index axis r: column r of the linear part.
        let col = |r: usize| DVec3::new(m[4 * r], m[4 * r + 1], m[4 * r + 2]);
        IndexTransform::new(DMat3::from_cols(col(0), col(1), col(2)), col(3))
    }

    /// Back to OpenVDB's `Mat4d` layout (see [`IndexTransform::from_vdb_mat4`]).
    pub fn to_vdb_mat4(&self) -> [f64; 16] {
        let mut m = [0.0; 16];
        for r in 0..3 {
            let c = self.linear.col(r);
            m[4 * r..4 * r + 3].copy_from_slice(&[c.x, c.y, c.z]);
        }
        m[12..15].copy_from_slice(&[self.translation.x, self.translation.y, self.translation.z]);
        m[15] = 1.0;
        m
    }

    /// Linear part (index axis → world vector, as columns).
    pub fn linear(&self) -> DMat3 {
        self.linear
    }

    /// World position of index point 0.
    pub fn translation(&self) -> DVec3 {
        self.translation
    }

    /// World position of an index-space point.
    pub fn index_to_world(&self, p: DVec3) -> DVec3 {
        self.linear * p + self.translation
    }

    /// Index-space position of a world point.
    pub fn world_to_index(&self, p: DVec3) -> DVec3 {
        self.inverse * (p - self.translation)
    }

    /// Index-space image of a world direction (not normalised, so `t` is preserved).
    pub fn world_dir_to_index(&self, d: DVec3) -> DVec3 {
        self.inverse * d
    }

    /// World length of each index axis (the voxel size).
    pub fn voxel_size(&self) -> DVec3 {
        DVec3::new(
            self.linear.col(0).length(),
            self.linear.col(1).length(),
            self.linear.col(2).length(),
        )
    }

    /// The shortest voxel edge (world units): how far one voxel of motion reaches.
    pub fn min_voxel_edge(&self) -> f64 {
        let s = self.voxel_size();
        s.x.min(s.y).min(s.z)
    }

    /// Equal within `tol` in every entry (same grid up to rounding).
    pub fn approx_eq(&self, other: &IndexTransform, tol: f64) -> bool {
        self.to_vdb_mat4()
            .iter()
            .zip(other.to_vdb_mat4())
            .all(|(a, b)| (a - b).abs() <= tol)
    }
}

/// A ray in world space: `x(t) = origin + t · dir`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldRay {
    pub origin: DVec3,
    pub dir: DVec3,
}

/// A ray in a structure's walk space, with the same `t` as the world ray it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkRay {
    pub origin: Vec3,
    pub dir: Vec3,
}

impl WalkRay {
    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.dir
    }
}

/// An axis-aligned box of walk-space cells `[min, max)` (integer corners).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellBox {
    pub min: glam::IVec3,
    pub max: glam::IVec3,
}

impl CellBox {
    /// Whether the box holds no cell.
    pub fn is_empty(&self) -> bool {
        self.max.cmple(self.min).any()
    }

    /// Cells per axis.
    pub fn dims(&self) -> glam::IVec3 {
        (self.max - self.min).max(glam::IVec3::ZERO)
    }

    /// Number of cells.
    pub fn cell_count(&self) -> u64 {
        let d = self.dims();
        d.x as u64 * d.y as u64 * d.z as u64
    }

    /// The `t` range in which `ray` is inside the box, clipped to `[t_min, t_max]`.
    #[inline]
    pub fn clip(&self, ray: &WalkRay, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
        clip_box(self.min.as_vec3(), self.max.as_vec3(), ray, t_min, t_max)
    }
}

/// Slab test: the `t` range of `ray` inside `[lo, hi]`, clipped to `[t_min, t_max]`.
#[inline]
pub fn clip_box(lo: Vec3, hi: Vec3, ray: &WalkRay, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
    let (mut t0, mut t1) = (t_min, t_max);
    for a in 0..3 {
        let (o, d) = (ray.origin[a], ray.dir[a]);
        if d == 0.0 {
            if o < lo[a] || o > hi[a] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d;
        let (mut near, mut far) = ((lo[a] - o) * inv, (hi[a] - o) * inv);
        if near > far {
            std::mem::swap(&mut near, &mut far);
        }
        t0 = t0.max(near);
        t1 = t1.min(far);
    }
    (t0 < t1).then_some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vdb_matrix_round_trips_and_maps_points() {
        // Row-vector: index x axis → world (0.5, 0.1, 0), y → (0, 2, 0), z → (0, 0, 0.25), then +(1, 2, 3).
        let m = [
            0.5, 0.1, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.25, 0.0, 1.0, 2.0, 3.0, 1.0,
        ];
        let t = IndexTransform::from_vdb_mat4(&m).expect("affine");
        assert_eq!(t.to_vdb_mat4(), m);
        let w = t.index_to_world(DVec3::new(2.0, 1.0, 4.0));
        assert!((w - DVec3::new(1.0 + 1.0, 2.0 + 0.2 + 2.0, 3.0 + 1.0)).length() < 1e-12);
        assert!((t.world_to_index(w) - DVec3::new(2.0, 1.0, 4.0)).length() < 1e-12);
    }

    #[test]
    fn projective_and_singular_matrices_are_refused() {
        let mut m = IndexTransform::uniform(1.0).to_vdb_mat4();
        m[3] = 0.1;
        assert!(matches!(
            IndexTransform::from_vdb_mat4(&m),
            Err(SpaceError::NotAffine(_))
        ));
        let z = [0.0; 16];
        assert!(IndexTransform::from_vdb_mat4(&{
            let mut z = z;
            z[15] = 1.0;
            z
        })
        .is_err());
    }

    #[test]
    fn walk_shift_puts_cells_on_integers() {
        // Cell-centred voxel 3 has its value at index 3.5; nearest cell 3 is [3, 4) in walk space.
        assert_eq!(walk_shift(Lookup::Nearest, VoxelCenter::Cell), 0.0);
        assert_eq!(walk_shift(Lookup::Nearest, VoxelCenter::Index), 0.5);
        assert_eq!(walk_shift(Lookup::Trilinear, VoxelCenter::Index), 0.0);
        assert_eq!(walk_shift(Lookup::Trilinear, VoxelCenter::Cell), -0.5);
    }
}
