//! Direct sparse solves through faer: LU with partial pivoting (any non-singular matrix) and
//! Cholesky `LLᵀ` (SPD). The symbolic analysis (fill-reducing ordering, elimination
//! structure) is computed once and reused while the sparsity pattern is unchanged; only the
//! numeric factorisation is redone for new values.
//!
//! Our [`CsrMatrix`] arrays read as a CSC matrix are `Aᵀ`; we factor `Aᵀ` and solve with its
//! transpose, so no copy of the values is needed.

use super::csr::CsrMatrix;
use super::{LinearSolver, ReuseStats, SolveError, SolveInfo};
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{MatMut, Side};

/// Pattern of the last factorised matrix, in faer's index type.
#[derive(Debug, Clone, Default, PartialEq)]
struct Pattern {
    n: usize,
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
}

impl Pattern {
    fn of(a: &CsrMatrix) -> Result<Self, SolveError> {
        if a.nnz() > u32::MAX as usize {
            return Err(SolveError::Dimension {
                rows: a.nrows(),
                cols: a.ncols(),
                rhs: 0,
                x: 0,
            });
        }
        Ok(Self {
            n: a.nrows(),
            col_ptr: a.indptr.iter().map(|&p| p as u32).collect(),
            row_idx: a.indices.clone(),
        })
    }
    fn matches(&self, a: &CsrMatrix) -> bool {
        self.n == a.nrows()
            && self.row_idx == a.indices
            && self
                .col_ptr
                .iter()
                .zip(&a.indptr)
                .all(|(&p, &q)| p as usize == q)
    }
    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, u32> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }
}

fn square(a: &CsrMatrix) -> Result<(), SolveError> {
    if a.nrows() != a.ncols() {
        return Err(SolveError::Dimension {
            rows: a.nrows(),
            cols: a.ncols(),
            rhs: 0,
            x: 0,
        });
    }
    Ok(())
}

/// After a direct solve: reject non-finite answers and answers whose residual shows a
/// numerically singular matrix.
fn check_solution(a: &CsrMatrix, b: &[f64], x: &mut [f64], what: &str) -> Result<f64, SolveError> {
    let res = super::relative_residual(a, b, x);
    if !x.iter().all(|v| v.is_finite()) || !res.is_finite() || res > 1e-6 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Err(SolveError::Singular {
            detail: format!(
                "{what} gave relative residual {res:.3e}: the matrix is numerically singular"
            ),
        });
    }
    Ok(res)
}

/// Sparse LU (faer, partial pivoting, COLAMD ordering).
#[derive(Debug, Default)]
pub struct DirectLu {
    pattern: Option<Pattern>,
    symbolic: Option<SymbolicLu<u32>>,
    numeric: Option<Lu<u32, f64>>,
    /// Number of symbolic analyses done (for tests of reuse).
    pub symbolic_count: usize,
    reuse: ReuseStats,
}

impl LinearSolver for DirectLu {
    fn name(&self) -> String {
        "direct-lu".into()
    }
    fn setup(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        square(a)?;
        let reused = self.pattern.as_ref().is_some_and(|p| p.matches(a)) && self.symbolic.is_some();
        if !reused {
            let pat = Pattern::of(a)?;
            let sym = SymbolicLu::try_new(pat.symbolic()).map_err(|e| SolveError::Singular {
                detail: format!("LU symbolic analysis failed: {e:?}"),
            })?;
            self.symbolic = Some(sym);
            self.pattern = Some(pat);
            self.symbolic_count += 1;
        }
        let (pat, sym) = (
            self.pattern.as_ref().expect("set"),
            self.symbolic.clone().expect("set"),
        );
        let mat = SparseColMatRef::new(pat.symbolic(), &a.values);
        let lu = Lu::try_new_with_symbolic(sym, mat).map_err(|e| SolveError::Singular {
            detail: format!("LU factorisation failed: {e:?}"),
        })?;
        self.numeric = Some(lu);
        self.reuse.record(reused);
        Ok(())
    }
    fn solve_prepared(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError> {
        super::check_dims(a, b, x)?;
        if self.numeric.is_none() {
            self.setup(a)?;
        }
        let lu = self.numeric.as_ref().expect("set up above");
        x.copy_from_slice(b);
        lu.solve_transpose_in_place(MatMut::from_column_major_slice_mut(x, b.len(), 1));
        let residual = check_solution(a, b, x, "direct LU")?;
        Ok(SolveInfo {
            solver: self.name(),
            residual,
            ..SolveInfo::default()
        })
    }
    fn reuse(&self) -> ReuseStats {
        self.reuse
    }
    fn fresh(&self) -> Box<dyn LinearSolver> {
        Box::new(Self::default())
    }
    fn is_direct(&self) -> bool {
        true
    }
}

impl DirectCholesky {
    /// `x ← A⁻¹ x` with the factor of the last [`LinearSolver::setup`] (a no-op before one),
    /// without the residual check of a solve: for a caller that applies the factor many
    /// times, as multigrid does on its coarsest level.
    pub(crate) fn solve_in_place(&self, x: &mut [f64]) {
        if let Some(llt) = self.numeric.as_ref() {
            let n = x.len();
            llt.solve_in_place(MatMut::from_column_major_slice_mut(x, n, 1));
        }
    }
}

/// Sparse Cholesky `LLᵀ` (faer, AMD ordering) for SPD matrices.
#[derive(Debug, Default)]
pub struct DirectCholesky {
    pattern: Option<Pattern>,
    symbolic: Option<SymbolicLlt<u32>>,
    numeric: Option<Llt<u32, f64>>,
    /// Number of symbolic analyses done (for tests of reuse).
    pub symbolic_count: usize,
    reuse: ReuseStats,
}

impl LinearSolver for DirectCholesky {
    fn name(&self) -> String {
        "direct-cholesky".into()
    }
    fn setup(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        square(a)?;
        if !a.is_symmetric(1e-12) {
            return Err(SolveError::NotSpd {
                solver: self.name(),
                detail: "the matrix is not symmetric".into(),
            });
        }
        let reused = self.pattern.as_ref().is_some_and(|p| p.matches(a)) && self.symbolic.is_some();
        if !reused {
            let pat = Pattern::of(a)?;
            let sym = SymbolicLlt::try_new(pat.symbolic(), Side::Lower).map_err(|e| {
                SolveError::Singular {
                    detail: format!("Cholesky symbolic analysis failed: {e:?}"),
                }
            })?;
            self.symbolic = Some(sym);
            self.pattern = Some(pat);
            self.symbolic_count += 1;
        }
        let (pat, sym) = (
            self.pattern.as_ref().expect("set"),
            self.symbolic.clone().expect("set"),
        );
        let mat = SparseColMatRef::new(pat.symbolic(), &a.values);
        let llt =
            Llt::try_new_with_symbolic(sym, mat, Side::Lower).map_err(|e| SolveError::NotSpd {
                solver: "direct-cholesky".into(),
                detail: format!("factorisation failed ({e:?})"),
            })?;
        self.numeric = Some(llt);
        self.reuse.record(reused);
        Ok(())
    }
    fn solve_prepared(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError> {
        super::check_dims(a, b, x)?;
        if self.numeric.is_none() {
            self.setup(a)?;
        }
        let llt = self.numeric.as_ref().expect("set up above");
        x.copy_from_slice(b);
        llt.solve_in_place(MatMut::from_column_major_slice_mut(x, b.len(), 1));
        let residual = check_solution(a, b, x, "direct Cholesky")?;
        Ok(SolveInfo {
            solver: self.name(),
            residual,
            ..SolveInfo::default()
        })
    }
    fn reuse(&self) -> ReuseStats {
        self.reuse
    }
    fn fresh(&self) -> Box<dyn LinearSolver> {
        Box::new(Self::default())
    }
    fn is_direct(&self) -> bool {
        true
    }
}
