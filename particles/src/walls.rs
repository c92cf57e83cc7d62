//! Walls: planes, segments (polylines) and triangles, fixed or translating at a prescribed
//! velocity. A wall touches a particle where its closest point is nearer than the radius; the
//! contact then uses the particle's material pair with the wall's material, R* = r and m* = m.

use crate::space::Space;

/// The geometry of a wall at t = 0.
#[derive(Debug, Clone, Copy)]
pub enum Shape<S: Space> {
    /// An infinite plane (a line in 2D) through `point` with unit `normal` pointing to the side
    /// the particles are on. A particle behind the plane is pushed back out.
    Plane {
        /// A point of the plane.
        point: S::Vector,
        /// Unit normal towards the particles.
        normal: S::Vector,
    },
    /// A segment from `a` to `b`, touched from either side.
    Segment {
        /// First end.
        a: S::Vector,
        /// Second end.
        b: S::Vector,
        /// True if `a` is also the end of the previous segment of a polyline: a particle whose
        /// closest point is `a` is then handled by that segment only, so a convex corner
        /// pushes once.
        shared_start: bool,
    },
    /// A triangle, touched from either side (3D meshes; any dimension works).
    Triangle {
        /// The corners.
        corners: [S::Vector; 3],
    },
}

/// A wall.
#[derive(Debug, Clone, Copy)]
pub struct Wall<S: Space> {
    /// Geometry at t = 0.
    pub shape: Shape<S>,
    /// Translation velocity, m/s.
    pub velocity: S::Vector,
    /// Displacement since t = 0.
    pub offset: S::Vector,
    /// Material index.
    pub material: u32,
    /// Index of the scene entry this wall came from (for messages).
    pub source: usize,
}

/// Where a particle touches a wall.
#[derive(Debug, Clone, Copy)]
pub struct WallTouch<S: Space> {
    /// Unit normal from the wall to the particle centre.
    pub en: S::Vector,
    /// Distance from the centre to the wall (signed for planes).
    pub distance: f64,
}

impl<S: Space> Wall<S> {
    /// The contact of a particle at `x` with radius `r`, or `None` if they do not touch.
    #[inline]
    pub fn touch(&self, x: S::Vector, r: f64) -> Option<WallTouch<S>> {
        let x = x - self.offset;
        let (en, distance) = match self.shape {
            Shape::Plane { point, normal } => (normal, S::dot(x - point, normal)),
            Shape::Segment { a, b, shared_start } => {
                let e = b - a;
                let t = S::dot(x - a, e) / S::norm2(e);
                if t <= 0.0 && shared_start {
                    return None;
                }
                let q = a + e * t.clamp(0.0, 1.0);
                away::<S>(x, q)?
            }
            Shape::Triangle { corners } => away::<S>(x, closest_on_triangle::<S>(x, corners))?,
        };
        (distance < r).then_some(WallTouch { en, distance })
    }

    /// The signed distance from `x` to a plane wall (`None` for other shapes).
    pub fn plane_distance(&self, x: S::Vector) -> Option<f64> {
        match self.shape {
            Shape::Plane { point, normal } => Some(S::dot(x - self.offset - point, normal)),
            _ => None,
        }
    }
}

/// Unit vector from `q` to `x` and the distance; `None` if they coincide.
#[inline]
fn away<S: Space>(x: S::Vector, q: S::Vector) -> Option<(S::Vector, f64)> {
    let d = x - q;
    let dist = S::norm2(d).sqrt();
    (dist > 0.0).then(|| (d * (1.0 / dist), dist))
}

/// The closest point of a triangle to `p` (Ericson, *Real-Time Collision Detection*, 5.1.5);
/// only dot products, so it works in any dimension.
fn closest_on_triangle<S: Space>(p: S::Vector, [a, b, c]: [S::Vector; 3]) -> S::Vector {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (S::dot(ab, ap), S::dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (S::dot(ab, bp), S::dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (S::dot(ab, cp), S::dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::{Plane, Space3};
    use nalgebra::{Vector2, Vector3};

    fn wall<S: Space>(shape: Shape<S>) -> Wall<S> {
        Wall {
            shape,
            velocity: S::zero(),
            offset: S::zero(),
            material: 0,
            source: 0,
        }
    }

    #[test]
    fn plane_segment_and_triangle_distances() {
        let p = wall::<Space3>(Shape::Plane {
            point: Vector3::zeros(),
            normal: Vector3::z(),
        });
        let t = p.touch(Vector3::new(5.0, -3.0, 0.0015), 0.002).unwrap();
        assert_eq!((t.en, t.distance), (Vector3::z(), 0.0015));
        assert!(p.touch(Vector3::new(0.0, 0.0, 0.0021), 0.002).is_none());

        let s = wall::<Plane>(Shape::Segment {
            a: Vector2::new(0.0, 0.0),
            b: Vector2::new(1.0, 0.0),
            shared_start: false,
        });
        let t = s.touch(Vector2::new(1.3, 0.4), 1.0).unwrap();
        assert!((t.distance - 0.5).abs() < 1e-15);
        assert!((t.en - Vector2::new(0.6, 0.8)).norm() < 1e-15);

        let tri = wall::<Space3>(Shape::Triangle {
            corners: [Vector3::zeros(), Vector3::x(), Vector3::y()],
        });
        // Above the interior, beyond the hypotenuse, beyond a corner.
        let t = tri.touch(Vector3::new(0.2, 0.2, -0.1), 1.0).unwrap();
        assert!((t.distance - 0.1).abs() < 1e-15 && (t.en + Vector3::z()).norm() < 1e-15);
        let t = tri.touch(Vector3::new(1.0, 1.0, 0.0), 1.0).unwrap();
        assert!((t.distance - 0.5f64.sqrt()).abs() < 1e-15);
        let t = tri.touch(Vector3::new(-0.3, -0.4, 0.0), 1.0).unwrap();
        assert!((t.distance - 0.5).abs() < 1e-15);
    }

    #[test]
    fn a_convex_polyline_corner_pushes_once() {
        let segs = [
            wall::<Plane>(Shape::Segment {
                a: Vector2::new(-1.0, 0.0),
                b: Vector2::new(0.0, 0.0),
                shared_start: false,
            }),
            wall::<Plane>(Shape::Segment {
                a: Vector2::new(0.0, 0.0),
                b: Vector2::new(0.0, -1.0),
                shared_start: true,
            }),
        ];
        let x = Vector2::new(0.1, 0.1);
        let n = segs.iter().filter(|w| w.touch(x, 0.2).is_some()).count();
        assert_eq!(n, 1);
    }
}
