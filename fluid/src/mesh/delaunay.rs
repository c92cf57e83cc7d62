//! Delaunay triangulation of the whole cloud (fluid and wall nodes) with spade.
//!
//! spade's `bulk_load` does not keep the input order, so each vertex carries its node index.
//! Nodes at the same position are merged by spade; the merged-away node is then in no element
//! and moves ballistically until node management removes or re-meshes it.

use crate::nodes::Vec2;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

struct Vertex {
    position: Point2<f64>,
    index: u32,
}

impl HasPosition for Vertex {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.position
    }
}

/// All Delaunay triangles of the points, counter-clockwise, as node indices.
/// Fewer than three points (or all collinear) give no triangle.
pub fn triangulate(points: &[Vec2]) -> Vec<[u32; 3]> {
    let vertices: Vec<Vertex> = points
        .iter()
        .enumerate()
        .map(|(i, p)| Vertex {
            position: Point2::new(p.x, p.y),
            index: i as u32,
        })
        .collect();
    let Ok(tri) = DelaunayTriangulation::<Vertex>::bulk_load(vertices) else {
        return Vec::new();
    };
    let mut out: Vec<[u32; 3]> = tri
        .inner_faces()
        .map(|f| {
            let [a, b, c] = f.vertices();
            [a.data().index, b.data().index, c.data().index]
        })
        .collect();
    // Deterministic order independent of spade's internal layout: rotate each triangle so that
    // its smallest index comes first (keeping orientation), then sort.
    for t in &mut out {
        let m = (0..3).min_by_key(|&k| t[k]).unwrap();
        t.rotate_left(m);
    }
    out.sort_unstable();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_square_gives_two_ccw_triangles_covering_it() {
        let p = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.2),
        ];
        let t = triangulate(&p);
        assert_eq!(t.len(), 2);
        let area: f64 = t
            .iter()
            .map(|e| crate::mesh::signed_area(&p, e))
            .inspect(|a| assert!(*a > 0.0))
            .sum();
        assert!((area - 1.1).abs() < 1e-12);
    }
}
