//! The dimension: discs in the plane (2D, per unit thickness) or spheres in space (3D).
//!
//! Everything else in the crate is written once, generic over [`Space`]. The two spaces differ
//! only in what this file says: the vector types, the type of an angular velocity (a scalar about
//! the out-of-plane axis in 2D, a vector in 3D), the cross products between them, and the
//! volume, moment of inertia and projected area of a particle of radius r. In 2D a "volume" is
//! an area and a mass is per metre of thickness.

use nalgebra::{Vector2, Vector3};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Index, IndexMut, Mul, MulAssign, Neg, Sub, SubAssign};

/// Arithmetic shared by positions and angular velocities.
pub trait Linear:
    Copy
    + Debug
    + Send
    + Sync
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign<f64>
    + 'static
{
}
impl<T> Linear for T where
    T: Copy
        + Debug
        + Send
        + Sync
        + PartialEq
        + Add<Output = T>
        + Sub<Output = T>
        + Neg<Output = T>
        + Mul<f64, Output = T>
        + AddAssign
        + SubAssign
        + MulAssign<f64>
        + 'static
{
}

/// A space dimension.
pub trait Space: Copy + Debug + Send + Sync + Default + 'static {
    /// 2 or 3.
    const DIM: usize;
    /// Name used in messages.
    const NAME: &'static str;
    /// Moment of inertia prefactor k in I = k m r² (disc ½, sphere ⅖).
    const INERTIA_FACTOR: f64;
    /// Positions, velocities, forces.
    type Vector: Linear + Index<usize, Output = f64> + IndexMut<usize>;
    /// Angular velocities and torques.
    type Angular: Linear;

    /// The zero vector.
    fn zero() -> Self::Vector;
    /// The zero angular velocity.
    fn angular_zero() -> Self::Angular;
    /// a · b.
    fn dot(a: Self::Vector, b: Self::Vector) -> f64;
    /// ω × r: the velocity of a point at r from the centre of a body spinning at ω.
    fn spin(w: Self::Angular, r: Self::Vector) -> Self::Vector;
    /// r × f: the moment of a force f applied at r.
    fn moment(r: Self::Vector, f: Self::Vector) -> Self::Angular;
    /// |ω|².
    fn angular_norm2(w: Self::Angular) -> f64;
    /// Particle volume (area per unit thickness in 2D).
    fn volume(r: f64) -> f64;
    /// Projected area normal to a flow (length 2r per unit thickness in 2D).
    fn projected_area(r: f64) -> f64;
    /// Share of a particle of radius `r` below a flat surface when its centre lies `depth`
    /// below it (negative: above): 1 from `depth ≥ r`, 0 up to `depth ≤ −r`, in between the
    /// area of a disc's segment (2D) or the volume of a sphere's cap (3D) over the whole.
    fn submerged_fraction(depth: f64, r: f64) -> f64;
    /// A vector from its components; `None` if the slice has the wrong length.
    fn from_slice(c: &[f64]) -> Option<Self::Vector>;
    /// Components padded to three (z = 0 in 2D), for VTK.
    fn to_xyz(v: Self::Vector) -> [f64; 3];
    /// Angular velocity padded to three (about z in 2D), for VTK.
    fn angular_to_xyz(w: Self::Angular) -> [f64; 3];
    /// Angular velocity from three components (the z component in 2D).
    fn angular_from_xyz(w: [f64; 3]) -> Self::Angular;

    /// |a|².
    #[inline]
    fn norm2(a: Self::Vector) -> f64 {
        Self::dot(a, a)
    }
}

/// Discs in the plane, per unit thickness.
#[derive(Debug, Clone, Copy, Default)]
pub struct Plane;

/// Spheres in space.
#[derive(Debug, Clone, Copy, Default)]
pub struct Space3;

impl Space for Plane {
    const DIM: usize = 2;
    const NAME: &'static str = "2D";
    const INERTIA_FACTOR: f64 = 0.5;
    type Vector = Vector2<f64>;
    type Angular = f64;

    #[inline]
    fn zero() -> Vector2<f64> {
        Vector2::zeros()
    }
    #[inline]
    fn angular_zero() -> f64 {
        0.0
    }
    #[inline]
    fn dot(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
        a.x * b.x + a.y * b.y
    }
    #[inline]
    fn spin(w: f64, r: Vector2<f64>) -> Vector2<f64> {
        Vector2::new(-w * r.y, w * r.x)
    }
    #[inline]
    fn moment(r: Vector2<f64>, f: Vector2<f64>) -> f64 {
        r.x * f.y - r.y * f.x
    }
    #[inline]
    fn angular_norm2(w: f64) -> f64 {
        w * w
    }
    #[inline]
    fn volume(r: f64) -> f64 {
        std::f64::consts::PI * r * r
    }
    #[inline]
    fn projected_area(r: f64) -> f64 {
        2.0 * r
    }
    fn submerged_fraction(depth: f64, r: f64) -> f64 {
        if depth >= r {
            return 1.0;
        }
        if depth <= -r {
            return 0.0;
        }
        // The segment beyond a chord at |depth| from the centre, over π r². The fluid's
        // `fluid::coupling::disc_submerged_fraction` is the same formula for the particle volume
        // it counts in n_f (the two crates do not depend on each other); both are tested on
        // the same segment.
        let d = depth.abs();
        let segment =
            (r * r * (d / r).acos() - d * (r * r - d * d).sqrt()) / (std::f64::consts::PI * r * r);
        if depth >= 0.0 {
            1.0 - segment
        } else {
            segment
        }
    }
    #[inline]
    fn from_slice(c: &[f64]) -> Option<Vector2<f64>> {
        (c.len() == 2).then(|| Vector2::new(c[0], c[1]))
    }
    #[inline]
    fn to_xyz(v: Vector2<f64>) -> [f64; 3] {
        [v.x, v.y, 0.0]
    }
    #[inline]
    fn angular_to_xyz(w: f64) -> [f64; 3] {
        [0.0, 0.0, w]
    }
    #[inline]
    fn angular_from_xyz(w: [f64; 3]) -> f64 {
        w[2]
    }
}

impl Space for Space3 {
    const DIM: usize = 3;
    const NAME: &'static str = "3D";
    const INERTIA_FACTOR: f64 = 0.4;
    type Vector = Vector3<f64>;
    type Angular = Vector3<f64>;

    #[inline]
    fn zero() -> Vector3<f64> {
        Vector3::zeros()
    }
    #[inline]
    fn angular_zero() -> Vector3<f64> {
        Vector3::zeros()
    }
    #[inline]
    fn dot(a: Vector3<f64>, b: Vector3<f64>) -> f64 {
        a.x * b.x + a.y * b.y + a.z * b.z
    }
    #[inline]
    fn spin(w: Vector3<f64>, r: Vector3<f64>) -> Vector3<f64> {
        cross(w, r)
    }
    #[inline]
    fn moment(r: Vector3<f64>, f: Vector3<f64>) -> Vector3<f64> {
        cross(r, f)
    }
    #[inline]
    fn angular_norm2(w: Vector3<f64>) -> f64 {
        w.x * w.x + w.y * w.y + w.z * w.z
    }
    #[inline]
    fn volume(r: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * r * r * r
    }
    #[inline]
    fn projected_area(r: f64) -> f64 {
        std::f64::consts::PI * r * r
    }
    fn submerged_fraction(depth: f64, r: f64) -> f64 {
        // The cap below the surface has height h = r + depth: π h² (3r − h)/3 over 4π r³/3.
        let h = (r + depth).clamp(0.0, 2.0 * r);
        h * h * (3.0 * r - h) / (4.0 * r * r * r)
    }
    #[inline]
    fn from_slice(c: &[f64]) -> Option<Vector3<f64>> {
        (c.len() == 3).then(|| Vector3::new(c[0], c[1], c[2]))
    }
    #[inline]
    fn to_xyz(v: Vector3<f64>) -> [f64; 3] {
        [v.x, v.y, v.z]
    }
    #[inline]
    fn angular_from_xyz(w: [f64; 3]) -> Vector3<f64> {
        Vector3::new(w[0], w[1], w[2])
    }
    #[inline]
    fn angular_to_xyz(w: Vector3<f64>) -> [f64; 3] {
        [w.x, w.y, w.z]
    }
}

/// a × b written out (nalgebra's `cross` is generic over storage and slower in hot loops).
#[inline]
fn cross(a: Vector3<f64>, b: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        a.y * b.z - a.z * b.y,
        a.z * b.x - a.x * b.z,
        a.x * b.y - a.y * b.x,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Half in at the surface, all in a radius below, nothing a radius above, and the
    /// segment and cap areas at half a radius: (acos ½ − ½ √¾)/π below the chord for a disc,
    /// h²(3r − h)/4r³ with h = 3r/2 for a sphere.
    #[test]
    fn submerged_fractions_are_segment_and_cap_shares() {
        let r = 0.002;
        for f in [Plane::submerged_fraction, Space3::submerged_fraction] {
            assert!((f(0.0, r) - 0.5).abs() < 1e-15);
            assert_eq!(
                (f(r, r), f(-r, r), f(2.0 * r, r), f(-2.0 * r, r)),
                (1.0, 0.0, 1.0, 0.0)
            );
            for d in [0.1, 0.37, 0.8] {
                assert!((f(d * r, r) + f(-d * r, r) - 1.0).abs() < 1e-14);
            }
        }
        let segment = ((0.5f64).acos() - 0.5 * 0.75f64.sqrt()) / std::f64::consts::PI;
        assert!((Plane::submerged_fraction(0.5 * r, r) - (1.0 - segment)).abs() < 1e-14);
        assert!((Space3::submerged_fraction(0.5 * r, r) - 0.84375).abs() < 1e-14);
    }

    #[test]
    fn plane_cross_products_are_the_z_components_of_3d() {
        let (w, r, f) = (0.7, Vector2::new(0.3, -1.1), Vector2::new(2.0, 0.5));
        let w3 = Vector3::new(0.0, 0.0, w);
        let r3 = Vector3::new(r.x, r.y, 0.0);
        let f3 = Vector3::new(f.x, f.y, 0.0);
        let s = Plane::spin(w, r);
        let s3 = Space3::spin(w3, r3);
        assert_eq!([s.x, s.y, 0.0], [s3.x, s3.y, s3.z]);
        assert_eq!(Plane::moment(r, f), Space3::moment(r3, f3).z);
    }
}
