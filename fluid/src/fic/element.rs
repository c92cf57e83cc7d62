//! Element kernels of Box 1 for linear simplices (3-node triangles in 2D, 4-node tetrahedra in
//! 3D), written once for any dimension `D` with `NN = D + 1` nodes.
//!
//! With ∇N_i the (constant) shape-function gradients and V the element volume:
//! - M0_ij = ρ ∫ N_i N_j I = ρ V (1 + δ_ij) / ((D+1)(D+2)) I            (consistent mass)
//! - `K_ij[a][b]` = ∫ B_iᵀ D B_j = μ V (δ_ab ∇N_i·∇N_j + ∂_b N_i ∂_a N_j − ⅔ ∂_a N_i ∂_b N_j)
//!   (the tensor form of Box 1's D = 2μ \[⅔ −⅓ 0; −⅓ ⅔ 0; 0 0 ½\], i.e. 2μ ε(w):ε'(v))
//! - `K_v,ij[a][b]` = θ Δt κ V ∂_a N_i ∂_b N_j                           (Eq. 28c)
//! - `Q_ij[a]` = ∫ ∂_a N_i N_j = V ∂_a N_i / (D+1)
//! - M1_ij = ∫ N_i N_j / κ,  L_ij = τ V ∇N_i·∇N_j
//! - τ = (8μ/(l^e)² + 2ρ/Δt)⁻¹ with l^e = 2 V^(1/D)                    (Eq. 22)

use nalgebra::{SMatrix, SVector};

/// Geometry of one linear simplex: volume, shape-function gradients and the FIC length.
#[derive(Debug, Clone, Copy)]
pub struct Simplex<const D: usize, const NN: usize> {
    /// Volume (area in 2D), positive.
    pub volume: f64,
    /// ∇N_i for each node.
    pub grad: [SVector<f64, D>; NN],
    /// Characteristic length l^e = 2 V^(1/D) (Section 6).
    pub length: f64,
}

impl<const D: usize, const NN: usize> Simplex<D, NN> {
    /// The simplex with vertices `x`; `None` if it is degenerate or inverted.
    pub fn new(x: &[SVector<f64, D>; NN]) -> Option<Self> {
        debug_assert_eq!(
            NN,
            D + 1,
            "a linear simplex in D dimensions has D + 1 nodes"
        );
        let mut j = SMatrix::<f64, D, D>::zeros();
        for k in 0..D {
            j.set_column(k, &(x[k + 1] - x[0]));
        }
        let (det, inv) = determinant_and_inverse(j)?;
        if det <= 0.0 || !det.is_finite() {
            return None;
        }
        let mut grad = [SVector::<f64, D>::zeros(); NN];
        let mut sum = SVector::<f64, D>::zeros();
        for k in 0..D {
            grad[k + 1] = inv.row(k).transpose();
            sum += grad[k + 1];
        }
        grad[0] = -sum;
        let factorial: f64 = (1..=D).map(|i| i as f64).product();
        let volume = det / factorial;
        Some(Self {
            volume,
            grad,
            length: 2.0 * volume.powf(1.0 / D as f64),
        })
    }

    /// Consistent mass coefficient ∫ N_i N_j dV.
    #[inline]
    pub fn mass(&self, i: usize, j: usize) -> f64 {
        let base = self.volume / ((D + 1) * (D + 2)) as f64;
        if i == j {
            2.0 * base
        } else {
            base
        }
    }

    /// FIC stabilization parameter τ of Eq. (22).
    #[inline]
    pub fn tau(&self, density: f64, viscosity: f64, dt: f64) -> f64 {
        1.0 / (8.0 * viscosity / (self.length * self.length) + 2.0 * density / dt)
    }

    /// Viscous block `K_ij[a][b]` (Box 1).
    #[inline]
    pub fn viscous(&self, viscosity: f64, i: usize, j: usize, a: usize, b: usize) -> f64 {
        let (gi, gj) = (&self.grad[i], &self.grad[j]);
        let diag = if a == b { gi.dot(gj) } else { 0.0 };
        viscosity * self.volume * (diag + gi[b] * gj[a] - (2.0 / 3.0) * gi[a] * gj[b])
    }

    /// Bulk tangent block `K_v,ij[a][b]` of Eq. (28c) for a given θ Δt κ.
    #[inline]
    pub fn bulk(&self, theta_dt_kappa: f64, i: usize, j: usize, a: usize, b: usize) -> f64 {
        theta_dt_kappa * self.volume * self.grad[i][a] * self.grad[j][b]
    }

    /// Laplacian coefficient ∫ ∇N_i·∇N_j dV (L = τ × this).
    #[inline]
    pub fn laplacian(&self, i: usize, j: usize) -> f64 {
        self.volume * self.grad[i].dot(&self.grad[j])
    }

    /// ∫ ∇N_i N_j dV = V ∇N_i / (D+1), the same for every j (Q of Box 1).
    #[inline]
    pub fn gradient_moment(&self, i: usize) -> SVector<f64, D> {
        self.grad[i] * (self.volume / (D + 1) as f64)
    }

    /// ∫ ∇·v dV for nodal velocities `v` (the element's contribution to Qᵀ v, per node: this / (D+1)).
    #[inline]
    pub fn divergence_integral(&self, v: &[SVector<f64, D>; NN]) -> f64 {
        self.volume * (0..NN).map(|k| self.grad[k].dot(&v[k])).sum::<f64>()
    }

    /// Velocity gradient ∇v (row a = ∇v_a) of nodal velocities `v`.
    #[inline]
    pub fn velocity_gradient(&self, v: &[SVector<f64, D>; NN]) -> SMatrix<f64, D, D> {
        let mut g = SMatrix::<f64, D, D>::zeros();
        for k in 0..NN {
            g += v[k] * self.grad[k].transpose();
        }
        g
    }
}

/// Determinant and inverse of a small square matrix by Gauss–Jordan elimination with partial
/// pivoting; `None` if singular. (nalgebra's own need dimension bounds that a `const D` generic
/// cannot state simply.)
fn determinant_and_inverse<const D: usize>(
    mut a: SMatrix<f64, D, D>,
) -> Option<(f64, SMatrix<f64, D, D>)> {
    let mut inv = SMatrix::<f64, D, D>::identity();
    let mut det = 1.0;
    for c in 0..D {
        let p = (c..D).max_by(|&i, &j| a[(i, c)].abs().total_cmp(&a[(j, c)].abs()))?;
        if a[(p, c)] == 0.0 {
            return None;
        }
        if p != c {
            a.swap_rows(p, c);
            inv.swap_rows(p, c);
            det = -det;
        }
        let d = a[(c, c)];
        det *= d;
        for k in 0..D {
            a[(c, k)] /= d;
            inv[(c, k)] /= d;
        }
        for r in 0..D {
            if r != c {
                let f = a[(r, c)];
                if f != 0.0 {
                    for k in 0..D {
                        a[(r, k)] -= f * a[(c, k)];
                        inv[(r, k)] -= f * inv[(c, k)];
                    }
                }
            }
        }
    }
    Some((det, inv))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3};

    type Tri = Simplex<2, 3>;

    fn tri() -> Tri {
        Tri::new(&[
            Vector2::new(0.1, 0.2),
            Vector2::new(1.3, 0.1),
            Vector2::new(0.4, 0.9),
        ])
        .unwrap()
    }

    #[test]
    fn p1_reproduces_linear_field_gradient_to_roundoff() {
        let x = [
            Vector2::new(0.1, 0.2),
            Vector2::new(1.3, 0.1),
            Vector2::new(0.4, 0.9),
        ];
        let t = Tri::new(&x).unwrap();
        let f = |p: Vector2<f64>| 3.0 * p.x - 2.0 * p.y + 0.5;
        let g: Vector2<f64> = (0..3).map(|k| t.grad[k] * f(x[k])).sum();
        assert!((g - Vector2::new(3.0, -2.0)).norm() < 1e-13);
        let area = 0.5 * ((x[1] - x[0]).perp(&(x[2] - x[0])));
        assert!((t.volume - area).abs() < 1e-15);
    }

    #[test]
    fn mass_sums_to_volume_and_laplacian_rows_sum_to_zero() {
        let t = tri();
        let m: f64 = (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| t.mass(i, j))
            .sum();
        assert!((m - t.volume).abs() < 1e-15);
        for i in 0..3 {
            let row: f64 = (0..3).map(|j| t.laplacian(i, j)).sum();
            assert!(row.abs() < 1e-13);
        }
    }

    #[test]
    fn viscous_matrix_matches_box1_voigt_form() {
        // Box 1: K_ij = V B_iᵀ D B_j with D = 2μ [2/3 -1/3 0; -1/3 2/3 0; 0 0 1/2].
        let t = tri();
        let mu = 0.7;
        let d = nalgebra::Matrix3::new(2. / 3., -1. / 3., 0., -1. / 3., 2. / 3., 0., 0., 0., 0.5)
            * (2.0 * mu);
        let b = |i: usize| {
            let g = t.grad[i];
            nalgebra::Matrix3x2::new(g.x, 0.0, 0.0, g.y, g.y, g.x)
        };
        for i in 0..3 {
            for j in 0..3 {
                let k = b(i).transpose() * d * b(j) * t.volume;
                for a in 0..2 {
                    for c in 0..2 {
                        assert!((k[(a, c)] - t.viscous(mu, i, j, a, c)).abs() < 1e-12);
                    }
                }
            }
        }
    }

    #[test]
    fn rigid_motion_has_no_viscous_or_volumetric_work() {
        let t = tri();
        let x = [
            Vector2::new(0.1, 0.2),
            Vector2::new(1.3, 0.1),
            Vector2::new(0.4, 0.9),
        ];
        // rotation v = ω × x plus translation
        let v: [Vector2<f64>; 3] = x.map(|p| Vector2::new(-0.3 * p.y + 1.0, 0.3 * p.x - 2.0));
        for i in 0..3 {
            for a in 0..2 {
                let f: f64 = (0..3)
                    .flat_map(|j| (0..2).map(move |b| (j, b)))
                    .map(|(j, b)| t.viscous(1.0, i, j, a, b) * v[j][b])
                    .sum();
                assert!(f.abs() < 1e-12);
            }
        }
        assert!(t.divergence_integral(&v).abs() < 1e-13);
    }

    #[test]
    fn tetrahedron_volume_and_gradients() {
        let x = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 2.0, 0.0),
            Vector3::new(0.0, 0.0, 3.0),
        ];
        let t = Simplex::<3, 4>::new(&x).unwrap();
        assert!((t.volume - 1.0).abs() < 1e-14);
        let f = |p: Vector3<f64>| p.x + 2.0 * p.y - p.z;
        let g: Vector3<f64> = (0..4).map(|k| t.grad[k] * f(x[k])).sum();
        assert!((g - Vector3::new(1.0, 2.0, -1.0)).norm() < 1e-13);
        assert!((t.length - 2.0).abs() < 1e-14);
    }

    #[test]
    fn inverted_triangle_is_rejected() {
        assert!(Tri::new(&[
            Vector2::new(0.0, 0.0),
            Vector2::new(0.0, 1.0),
            Vector2::new(1.0, 0.0)
        ])
        .is_none());
    }
}
