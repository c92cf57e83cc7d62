//! Sparse solves with faer, each with an AMD fill-reducing ordering:
//! - the coupled velocity–pressure matrix of the default monolithic scheme, symmetric
//!   quasi-definite, by sparse LDLᵀ without pivoting ([`LdltSolver`]); by LU ([`LuSolver`]) when
//!   the free-surface terms of f_p make it non-symmetric;
//! - the two matrices of the paper's staggered scheme, both symmetric positive definite, by
//!   sparse Cholesky (faer's supernodal LLᵀ, [`SpdSolver`]): H_v = M0/Δt + K + K_v (Eq. 28b),
//!   mass plus viscous plus bulk stiffness, SPD once the wall (Dirichlet) velocity rows are
//!   removed, and H_p = M1/Δt + L + M_b (Eq. 30b), compressibility mass, FIC Laplacian and
//!   free-surface term.
//!
//! An LU fallback exists for a matrix that Cholesky or LDLᵀ rejects (a pivot that rounding made
//! non-positive, or zero, on a nearly degenerate element); its use is counted, never silent.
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
use faer::sparse::{
    Argsort, Pair, SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef,
};
use faer::{Par, Side};

/// A symmetric matrix assembled from its lower-triangle entries (row ≥ col), duplicates summed.
///
/// Entries go into one bucket per column; `LowerTriplets::compress` sorts each bucket (a few
/// dozen entries) and merges duplicates into compressed-column form. This avoids a global sort of
/// all element contributions, which dominated the pattern construction.
#[derive(Debug, Default, Clone)]
pub struct LowerTriplets {
    /// Matrix size.
    pub n: usize,
    columns: Vec<Vec<(u32, f64)>>,
    /// Compressed form, filled by [`LowerTriplets::compress`]: column pointers.
    col_ptr: Vec<usize>,
    /// Row indices, sorted within each column.
    row_idx: Vec<usize>,
    /// Values in the same order.
    values: Vec<f64>,
}

impl LowerTriplets {
    /// Empties the matrix and sets its size to `n`, keeping the allocations.
    pub fn reset(&mut self, n: usize) {
        self.n = n;
        if self.columns.len() < n {
            self.columns.resize_with(n, Vec::new);
        }
        for c in &mut self.columns[..n] {
            c.clear();
        }
    }

    /// Adds `value` at (row, col) if it lies in the lower triangle.
    #[inline]
    pub fn add(&mut self, row: usize, col: usize, value: f64) {
        if row >= col {
            self.columns[col].push((row as u32, value));
        }
    }

    /// Builds the compressed-column form (lower triangle).
    fn compress(&mut self) {
        self.col_ptr.clear();
        self.row_idx.clear();
        self.values.clear();
        self.col_ptr.push(0);
        for c in &mut self.columns[..self.n] {
            c.sort_unstable_by_key(|e| e.0);
            let mut last = u32::MAX;
            for &(r, v) in c.iter() {
                if r == last {
                    *self.values.last_mut().unwrap() += v;
                } else {
                    self.row_idx.push(r as usize);
                    self.values.push(v);
                    last = r;
                }
            }
            self.col_ptr.push(self.row_idx.len());
        }
    }

    /// The matrix as a faer view (after [`LowerTriplets::compress`]).
    fn view(&self) -> SparseColMatRef<'_, usize, f64> {
        SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(
                self.n,
                self.n,
                &self.col_ptr,
                None,
                &self.row_idx,
            ),
            &self.values,
        )
    }

    /// Both triangles as triplets (for the LU fallback).
    fn full_triplets(&self) -> Vec<faer::sparse::Triplet<usize, usize, f64>> {
        let mut full = Vec::with_capacity(2 * self.values.len());
        for c in 0..self.n {
            for k in self.col_ptr[c]..self.col_ptr[c + 1] {
                let (r, v) = (self.row_idx[k], self.values[k]);
                full.push(faer::sparse::Triplet::new(r, c, v));
                if r != c {
                    full.push(faer::sparse::Triplet::new(c, r, v));
                }
            }
        }
        full
    }

    /// Is the compressed pattern the one in `cache`?
    fn same_pattern(&self, col_ptr: &[usize], row_idx: &[usize]) -> bool {
        self.col_ptr == col_ptr && self.row_idx == row_idx
    }
}

/// Something a matrix can be assembled into: entries at (row, col), duplicates summed.
pub trait MatrixBuilder {
    /// Empties the matrix and sets its size to `n`.
    fn reset(&mut self, n: usize);
    /// Adds `value` at (row, col).
    fn add(&mut self, row: usize, col: usize, value: f64);
}

impl MatrixBuilder for LowerTriplets {
    fn reset(&mut self, n: usize) {
        LowerTriplets::reset(self, n)
    }
    fn add(&mut self, row: usize, col: usize, value: f64) {
        LowerTriplets::add(self, row, col, value)
    }
}

impl MatrixBuilder for Triplets {
    fn reset(&mut self, n: usize) {
        Triplets::reset(self, n)
    }
    fn add(&mut self, row: usize, col: usize, value: f64) {
        Triplets::add(self, row, col, value)
    }
}

/// Counts of a solver's work, for `summary.json`.
#[derive(Debug, Clone, Copy, Default)]
pub struct FactorStats {
    /// Symbolic analyses done.
    pub symbolic_count: usize,
    /// Symbolic analyses skipped because the pattern was unchanged.
    pub symbolic_reused: usize,
    /// Factorizations that fell back to LU.
    pub lu_fallbacks: usize,
}

impl std::ops::Add for FactorStats {
    type Output = FactorStats;
    fn add(self, o: FactorStats) -> FactorStats {
        FactorStats {
            symbolic_count: self.symbolic_count + o.symbolic_count,
            symbolic_reused: self.symbolic_reused + o.symbolic_reused,
            lu_fallbacks: self.lu_fallbacks + o.lu_fallbacks,
        }
    }
}

/// A symbolic analysis kept with the pattern it was made for.
struct PatternCache<S> {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: S,
}

/// The symbolic analysis of `m`'s pattern (compressed), from `cache` when the pattern is the
/// cached one, else from `analyse` (and then cached). Counts analyses and reuses.
fn symbolic_for<S: Clone>(
    cache: &mut Option<PatternCache<S>>,
    m: &LowerTriplets,
    stats: &mut FactorStats,
    analyse: impl FnOnce(SymbolicSparseColMatRef<'_, usize>) -> Result<S, FactorError>,
) -> Result<S, FactorError> {
    if let Some(c) = cache
        .as_ref()
        .filter(|c| m.same_pattern(&c.col_ptr, &c.row_idx))
    {
        stats.symbolic_reused += 1;
        return Ok(c.symbolic.clone());
    }
    let symbolic = analyse(m.view().symbolic())?;
    stats.symbolic_count += 1;
    *cache = Some(PatternCache {
        col_ptr: m.col_ptr.clone(),
        row_idx: m.row_idx.clone(),
        symbolic: symbolic.clone(),
    });
    Ok(symbolic)
}

/// LU of a symmetric matrix given by its lower triangle (after compression).
fn lu_of_lower(m: &LowerTriplets) -> Result<Factor, FactorError> {
    let mat = SparseColMat::<usize, f64>::try_new_from_triplets(m.n, m.n, &m.full_triplets())
        .map_err(|e| FactorError(format!("{e:?}")))?;
    mat.sp_lu()
        .map(|lu| Factor::Lu(Box::new(lu)))
        .map_err(|e| FactorError(format!("LU: {e:?}")))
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
    cached: Option<PatternCache<SymbolicLlt<usize>>>,
    /// What the solver did so far.
    pub stats: FactorStats,
}

impl SpdSolver {
    /// Factors the matrix; tries Cholesky, then LU.
    pub fn factor(&mut self, m: &mut LowerTriplets) -> Result<Factor, FactorError> {
        if m.n == 0 {
            return Ok(Factor::Empty);
        }
        m.compress();
        let symbolic = symbolic_for(&mut self.cached, m, &mut self.stats, |p| {
            SymbolicLlt::try_new(p, Side::Lower).map_err(|e| FactorError(format!("{e:?}")))
        })?;
        match Llt::try_new_with_symbolic(symbolic, m.view(), Side::Lower) {
            Ok(llt) => Ok(Factor::Cholesky(llt)),
            Err(_) => {
                self.stats.lu_fallbacks += 1;
                lu_of_lower(m)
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
    /// What the solver did so far.
    pub stats: FactorStats,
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
            self.stats.symbolic_reused += 1;
        } else {
            let (pattern, argsort) = SymbolicSparseColMat::try_new_from_indices(m.n, m.n, &m.index)
                .map_err(|e| FactorError(format!("{e:?}")))?;
            let symbolic =
                SymbolicLu::try_new(pattern.as_ref()).map_err(|e| FactorError(format!("{e:?}")))?;
            self.stats.symbolic_count += 1;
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
    /// Solve scratch, allocated once per factorization and reused by every iteration's solve.
    scratch: std::cell::RefCell<MemBuffer>,
}

impl Ldlt {
    fn new(symbolic: std::sync::Arc<SymbolicCholesky<usize>>, values: Vec<f64>) -> Self {
        let req = symbolic.solve_in_place_scratch::<f64>(1, Par::Seq);
        Self {
            symbolic,
            values,
            scratch: std::cell::RefCell::new(MemBuffer::new(req)),
        }
    }

    fn solve_in_place(&self, rhs: faer::ColMut<'_, f64>) {
        let mut mem = self.scratch.borrow_mut();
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
    cached: Option<PatternCache<std::sync::Arc<SymbolicCholesky<usize>>>>,
    /// What the solver did so far.
    pub stats: FactorStats,
}

impl LdltSolver {
    /// Factors the matrix given by its lower triangle.
    pub fn factor(&mut self, m: &mut LowerTriplets) -> Result<Factor, FactorError> {
        if m.n == 0 {
            return Ok(Factor::Empty);
        }
        m.compress();
        let symbolic = symbolic_for(&mut self.cached, m, &mut self.stats, |p| {
            factorize_symbolic_cholesky(p, Side::Lower, SymmetricOrdering::Amd, Default::default())
                .map(std::sync::Arc::new)
                .map_err(|e| FactorError(format!("{e:?}")))
        })?;
        let mut values = vec![0.0; symbolic.len_val()];
        let req = symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default());
        let mut mem = MemBuffer::new(req);
        let ok = symbolic
            .factorize_numeric_ldlt(
                &mut values,
                m.view(),
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .is_ok()
            && values.iter().all(|v| v.is_finite());
        if ok {
            return Ok(Factor::Ldlt(Ldlt::new(symbolic, values)));
        }
        self.stats.lu_fallbacks += 1;
        lu_of_lower(m)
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
            let f = solver.factor(&mut m).unwrap();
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
        assert_eq!(solver.stats.symbolic_count, 1);
        assert_eq!(solver.stats.symbolic_reused, 1);
        assert_eq!(solver.stats.lu_fallbacks, 0);
    }
}
