//! Sparse symmetric positive definite solves with faer.
//!
//! Both iteration matrices of the scheme are symmetric positive definite, so both are factored
//! by sparse Cholesky (faer's supernodal LLᵀ with an AMD fill-reducing ordering):
//! - H_v = M0/Δt + K + K_v (Eq. 28b): mass plus viscous plus bulk stiffness, SPD once the wall
//!   (Dirichlet) velocity rows are removed;
//! - H_p = M1/Δt + L + M_b (Eq. 30b): compressibility mass, FIC Laplacian and free-surface term.
//!
//! An LU fallback exists for a matrix that Cholesky rejects (a pivot that rounding made
//! non-positive on a nearly degenerate element); its use is counted, never silent.
//!
//! Reuse: matrices are built from a fixed list of (row, col) pairs per mesh. When the mesh and
//! the degrees of freedom of a step are those of the previous step, the pattern, its value
//! ordering and the symbolic factorization are reused; otherwise they are rebuilt. Within a step
//! the numeric factorization itself is reused by every iteration (Remark 5: the iteration
//! matrices are evaluated on the geometry at tⁿ).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LdltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};
use faer::{Par, Side};

/// A symmetric matrix given by its lower-triangle entries (row ≥ col), duplicates summed.
#[derive(Debug, Default, Clone)]
pub struct LowerTriplets {
    /// Matrix size.
    pub n: usize,
    /// (row, col) of each entry.
    pub index: Vec<Pair<usize, usize>>,
    /// Value of each entry.
    pub value: Vec<f64>,
}

impl LowerTriplets {
    /// Empties the list for a matrix of size `n`, keeping the allocations.
    pub fn reset(&mut self, n: usize) {
        self.n = n;
        self.index.clear();
        self.value.clear();
    }

    /// Adds `value` at (row, col) if it lies in the lower triangle.
    #[inline]
    pub fn add(&mut self, row: usize, col: usize, value: f64) {
        if row >= col {
            self.index.push(Pair { row, col });
            self.value.push(value);
        }
    }
}

/// A factored matrix ready for repeated solves.
pub enum Factor {
    /// Sparse Cholesky.
    Cholesky(Llt<usize, f64>),
    /// Sparse LDLᵀ (quasi-definite matrices).
    Ldlt(Ldlt),
    /// Sparse LU (fallback).
    Lu(Box<Lu<usize, f64>>),
    /// A 0 × 0 system.
    Empty,
}

impl Factor {
    /// Solves in place.
    pub fn solve_in_place(&self, rhs: &mut [f64]) {
        let col = faer::ColMut::from_slice_mut(rhs);
        match self {
            Factor::Cholesky(f) => f.solve_in_place(col),
            Factor::Lu(f) => f.solve_in_place(col),
            Factor::Ldlt(f) => f.solve_in_place(col),
            Factor::Empty => {}
        }
    }
}

/// Why a factorization failed.
#[derive(Debug)]
pub struct FactorError(pub String);

/// Factors SPD matrices, reusing the pattern and symbolic analysis while they do not change.
#[derive(Default)]
pub struct SpdSolver {
    cached: Option<Cached>,
    /// Number of symbolic analyses done.
    pub symbolic_count: usize,
    /// Number of symbolic analyses skipped because the pattern was unchanged.
    pub symbolic_reused: usize,
    /// Number of LU fallbacks.
    pub lu_fallbacks: usize,
}

struct Cached {
    index: Vec<Pair<usize, usize>>,
    n: usize,
    pattern: SymbolicSparseColMat<usize>,
    argsort: Argsort<usize>,
    symbolic: SymbolicLlt<usize>,
}

impl SpdSolver {
    /// Factors the matrix; tries Cholesky, then LU.
    pub fn factor(&mut self, m: &LowerTriplets) -> Result<Factor, FactorError> {
        if m.n == 0 {
            return Ok(Factor::Empty);
        }
        let reuse = matches!(&self.cached, Some(c) if c.n == m.n && c.index == m.index);
        if reuse {
            self.symbolic_reused += 1;
        } else {
            let (pattern, argsort) = SymbolicSparseColMat::try_new_from_indices(m.n, m.n, &m.index)
                .map_err(|e| FactorError(format!("{e:?}")))?;
            let symbolic = SymbolicLlt::try_new(pattern.as_ref(), Side::Lower)
                .map_err(|e| FactorError(format!("{e:?}")))?;
            self.symbolic_count += 1;
            self.cached = Some(Cached {
                index: m.index.clone(),
                n: m.n,
                pattern,
                argsort,
                symbolic,
            });
        }
        let c = self.cached.as_ref().unwrap();
        let mat = SparseColMat::new_from_argsort(c.pattern.clone(), &c.argsort, &m.value)
            .map_err(|e| FactorError(format!("{e:?}")))?;
        match Llt::try_new_with_symbolic(c.symbolic.clone(), mat.as_ref(), Side::Lower) {
            Ok(llt) => Ok(Factor::Cholesky(llt)),
            Err(_) => {
                self.lu_fallbacks += 1;
                let mut full = Vec::with_capacity(2 * m.value.len());
                for (p, &v) in m.index.iter().zip(&m.value) {
                    full.push(faer::sparse::Triplet::new(p.row, p.col, v));
                    if p.row != p.col {
                        full.push(faer::sparse::Triplet::new(p.col, p.row, v));
                    }
                }
                let mat = SparseColMat::<usize, f64>::try_new_from_triplets(m.n, m.n, &full)
                    .map_err(|e| FactorError(format!("{e:?}")))?;
                mat.sp_lu()
                    .map(|lu| Factor::Lu(Box::new(lu)))
                    .map_err(|e| FactorError(format!("neither Cholesky nor LU: {e:?}")))
            }
        }
    }
}

/// A general sparse matrix as (row, col, value) entries, duplicates summed.
#[derive(Debug, Default, Clone)]
pub struct Triplets {
    /// Matrix size (square).
    pub n: usize,
    /// (row, col) of each entry.
    pub index: Vec<Pair<usize, usize>>,
    /// Value of each entry.
    pub value: Vec<f64>,
}

impl Triplets {
    /// Empties the list for a matrix of size `n`, keeping the allocations.
    pub fn reset(&mut self, n: usize) {
        self.n = n;
        self.index.clear();
        self.value.clear();
    }

    /// Adds `value` at (row, col).
    #[inline]
    pub fn add(&mut self, row: usize, col: usize, value: f64) {
        self.index.push(Pair { row, col });
        self.value.push(value);
    }
}

/// Factors general (here: symmetric indefinite) matrices by sparse LU, reusing the pattern and
/// the symbolic analysis while the pattern does not change.
#[derive(Default)]
pub struct LuSolver {
    cached: Option<CachedLu>,
    /// Number of symbolic analyses done.
    pub symbolic_count: usize,
    /// Number of symbolic analyses skipped because the pattern was unchanged.
    pub symbolic_reused: usize,
}

struct CachedLu {
    index: Vec<Pair<usize, usize>>,
    n: usize,
    pattern: SymbolicSparseColMat<usize>,
    argsort: Argsort<usize>,
    symbolic: SymbolicLu<usize>,
}

impl LuSolver {
    /// Factors the matrix.
    pub fn factor(&mut self, m: &Triplets) -> Result<Factor, FactorError> {
        if m.n == 0 {
            return Ok(Factor::Empty);
        }
        let reuse = matches!(&self.cached, Some(c) if c.n == m.n && c.index == m.index);
        if reuse {
            self.symbolic_reused += 1;
        } else {
            let (pattern, argsort) = SymbolicSparseColMat::try_new_from_indices(m.n, m.n, &m.index)
                .map_err(|e| FactorError(format!("{e:?}")))?;
            let symbolic =
                SymbolicLu::try_new(pattern.as_ref()).map_err(|e| FactorError(format!("{e:?}")))?;
            self.symbolic_count += 1;
            self.cached = Some(CachedLu {
                index: m.index.clone(),
                n: m.n,
                pattern,
                argsort,
                symbolic,
            });
        }
        let c = self.cached.as_ref().unwrap();
        let mat = SparseColMat::new_from_argsort(c.pattern.clone(), &c.argsort, &m.value)
            .map_err(|e| FactorError(format!("{e:?}")))?;
        Lu::try_new_with_symbolic(c.symbolic.clone(), mat.as_ref())
            .map(|lu| Factor::Lu(Box::new(lu)))
            .map_err(|e| FactorError(format!("{e:?}")))
    }
}

/// A numeric LDLᵀ factorization with its symbolic analysis.
pub struct Ldlt {
    symbolic: std::sync::Arc<SymbolicCholesky<usize>>,
    values: Vec<f64>,
}

impl Ldlt {
    fn solve_in_place(&self, rhs: faer::ColMut<'_, f64>) {
        let req = self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq);
        let mut mem = MemBuffer::new(req);
        LdltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            faer::Conj::No,
            rhs.as_mat_mut(),
            Par::Seq,
            MemStack::new(&mut mem),
        );
    }
}

/// Factors symmetric quasi-definite matrices, `[A  B; Bᵀ −C]` with A and C positive definite,
/// by sparse LDLᵀ without pivoting. Such matrices are strongly factorizable: LDLᵀ exists for every
/// symmetric permutation (Vanderbei, SIAM J. Optim. 5, 1995), so the fill-reducing AMD ordering
/// of the Cholesky analysis can be used as is. An LU fallback covers a matrix that turns out
/// not to be quasi-definite (counted).
#[derive(Default)]
pub struct LdltSolver {
    cached: Option<CachedLdlt>,
    /// Number of symbolic analyses done.
    pub symbolic_count: usize,
    /// Number of symbolic analyses skipped because the pattern was unchanged.
    pub symbolic_reused: usize,
    /// Number of LU fallbacks.
    pub lu_fallbacks: usize,
}

struct CachedLdlt {
    index: Vec<Pair<usize, usize>>,
    n: usize,
    pattern: SymbolicSparseColMat<usize>,
    argsort: Argsort<usize>,
    symbolic: std::sync::Arc<SymbolicCholesky<usize>>,
}

impl LdltSolver {
    /// Factors the matrix given by its lower triangle.
    pub fn factor(&mut self, m: &LowerTriplets) -> Result<Factor, FactorError> {
        if m.n == 0 {
            return Ok(Factor::Empty);
        }
        let reuse = matches!(&self.cached, Some(c) if c.n == m.n && c.index == m.index);
        if reuse {
            self.symbolic_reused += 1;
        } else {
            let (pattern, argsort) = SymbolicSparseColMat::try_new_from_indices(m.n, m.n, &m.index)
                .map_err(|e| FactorError(format!("{e:?}")))?;
            let symbolic = factorize_symbolic_cholesky(
                pattern.as_ref(),
                Side::Lower,
                SymmetricOrdering::Amd,
                Default::default(),
            )
            .map_err(|e| FactorError(format!("{e:?}")))?;
            self.symbolic_count += 1;
            self.cached = Some(CachedLdlt {
                index: m.index.clone(),
                n: m.n,
                pattern,
                argsort,
                symbolic: std::sync::Arc::new(symbolic),
            });
        }
        let c = self.cached.as_ref().unwrap();
        let mat = SparseColMat::new_from_argsort(c.pattern.clone(), &c.argsort, &m.value)
            .map_err(|e| FactorError(format!("{e:?}")))?;
        let mut values = vec![0.0; c.symbolic.len_val()];
        let req = c
            .symbolic
            .factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default());
        let mut mem = MemBuffer::new(req);
        let ok = c
            .symbolic
            .factorize_numeric_ldlt(
                &mut values,
                mat.as_ref(),
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .is_ok()
            && values.iter().all(|v| v.is_finite());
        if ok {
            return Ok(Factor::Ldlt(Ldlt {
                symbolic: c.symbolic.clone(),
                values,
            }));
        }
        self.lu_fallbacks += 1;
        let mut full = Vec::with_capacity(2 * m.value.len());
        for (p, &v) in m.index.iter().zip(&m.value) {
            full.push(faer::sparse::Triplet::new(p.row, p.col, v));
            if p.row != p.col {
                full.push(faer::sparse::Triplet::new(p.col, p.row, v));
            }
        }
        let mat = SparseColMat::<usize, f64>::try_new_from_triplets(m.n, m.n, &full)
            .map_err(|e| FactorError(format!("{e:?}")))?;
        mat.sp_lu()
            .map(|lu| Factor::Lu(Box::new(lu)))
            .map_err(|e| FactorError(format!("neither LDLt nor LU: {e:?}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_1d_laplacian_and_reuses_symbolic() {
        let n = 50;
        let mut m = LowerTriplets::default();
        let mut solver = SpdSolver::default();
        for pass in 0..2 {
            m.reset(n);
            for i in 0..n {
                m.add(i, i, 2.0 + pass as f64);
                if i > 0 {
                    m.add(i, i - 1, -1.0);
                    m.add(i - 1, i, -1.0); // upper: ignored
                }
            }
            let f = solver.factor(&m).unwrap();
            let x_true: Vec<f64> = (0..n).map(|i| (i as f64 * 0.1).sin()).collect();
            let mut b: Vec<f64> = (0..n)
                .map(|i| {
                    let mut s = (2.0 + pass as f64) * x_true[i];
                    if i > 0 {
                        s -= x_true[i - 1];
                    }
                    if i + 1 < n {
                        s -= x_true[i + 1];
                    }
                    s
                })
                .collect();
            f.solve_in_place(&mut b);
            for i in 0..n {
                assert!((b[i] - x_true[i]).abs() < 1e-12);
            }
        }
        assert_eq!(solver.symbolic_count, 1);
        assert_eq!(solver.symbolic_reused, 1);
        assert_eq!(solver.lu_fallbacks, 0);
    }
}
