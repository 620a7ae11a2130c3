//! The dense kernels of allocation beyond [`crate::linalg`]: matrix–vector products over a
//! column subset, the weighted pseudo-inverse of a column subset and the regularized
//! least-squares step of weighted least squares (on the Householder reflector of
//! [`crate::linalg`]).

use crate::linalg::{make_reflector, reflect};
use crate::tolerances::{MIN_INVERTIBLE_SINGULAR_VALUE, default_rank_tolerance};
use faer::Mat;

/// y = M·x over the columns listed in `columns` (x holds one value per listed column).
pub(crate) fn times_columns(matrix: &Mat<f64>, columns: &[usize], x: &[f64]) -> Vec<f64> {
    (0..matrix.nrows())
        .map(|row| {
            columns
                .iter()
                .zip(x)
                .map(|(&column, value)| matrix[(row, column)] * value)
                .sum()
        })
        .collect()
}

/// The command x = W_u⁻¹·pinv(W_v·A_S·W_u⁻¹)·W_v·r on the columns S of A: among the
/// commands of least weighted demand error ‖W_v(A_S·x − r)‖₂ the one of least effort
/// ‖W_u·x‖₂. `effort_sqrt` is diag(W_u) per column of A (all columns, indexed by column),
/// `dof_weights` diag(W_v) per row. A rank-deficient A_S is handled by truncating singular
/// values at or below `rank_tolerance` (relative; `None`: max(m, |S|)·ε) times the largest,
/// and those below [`MIN_INVERTIBLE_SINGULAR_VALUE`].
/// With A_S of full row rank the result does not depend on W_v and equals
/// W⁻¹A_Sᵀ(A_S W⁻¹A_Sᵀ)⁻¹·r, W = W_u². `None` when the SVD does not converge.
pub(crate) fn weighted_least_squares_solve(
    matrix: &Mat<f64>,
    columns: &[usize],
    effort_sqrt: &[f64],
    dof_weights: &[f64],
    rank_tolerance: Option<f64>,
    remaining: &[f64],
) -> Option<Vec<f64>> {
    let m = matrix.nrows();
    let k = columns.len();
    if k == 0 {
        return Some(Vec::new());
    }
    let scaled = Mat::from_fn(m, k, |row, position| {
        let column = columns[position];
        dof_weights[row] * matrix[(row, column)] / effort_sqrt[column]
    });
    let svd = scaled.thin_svd().ok()?;
    let count = m.min(k);
    let singular = svd.S().column_vector();
    let largest = (0..count).map(|i| singular[i]).fold(0.0, f64::max);
    // As in the mixing's rank, a singular value below MIN_INVERTIBLE_SINGULAR_VALUE never
    // counts: its 1/σ would overflow (and 0 · ∞ make NaN) for a demand of ordinary size.
    let threshold = (rank_tolerance.unwrap_or_else(|| default_rank_tolerance(m, k)) * largest)
        .max(MIN_INVERTIBLE_SINGULAR_VALUE);
    let u = svd.U();
    let v = svd.V();
    let weighted: Vec<f64> = (0..m)
        .map(|row| dof_weights[row] * remaining[row])
        .collect();
    let mut solution = vec![0.0; k];
    for index in 0..count {
        let sigma = singular[index];
        if sigma <= threshold || sigma <= 0.0 {
            continue;
        }
        let coefficient = (0..m)
            .map(|row| u[(row, index)] * weighted[row])
            .sum::<f64>()
            / sigma;
        for (position, value) in solution.iter_mut().enumerate() {
            *value += v[(position, index)] * coefficient;
        }
    }
    for (position, value) in solution.iter_mut().enumerate() {
        *value /= effort_sqrt[columns[position]];
    }
    Some(solution)
}

/// Buffers of [`regularized_step`], reusable across calls so that an active-set loop does
/// not allocate.
#[derive(Debug, Default)]
pub(crate) struct StepWorkspace {
    /// Kᵀ = [Hᵀ; I_m], (f + m) × m column-major, overwritten by R and the reflectors.
    factor: Vec<f64>,
    /// τ of each reflector.
    tau: Vec<f64>,
    /// The right-hand side e, then t = R⁻ᵀ·e.
    rhs: Vec<f64>,
    /// v = Q·[t; 0], (f + m) values.
    solution: Vec<f64>,
}

/// Solves the regularized least-squares problem
///
/// min over z ∈ R^f of ‖H·z − r_d‖₂² + ‖z − r_u‖₂²
///
/// on the small side: with w = z − r_u and e = r_d − H·r_u it is min ‖H·w − e‖² + ‖w‖², whose
/// solution is the first f entries of the minimum-norm solution v of the m × (f + m) system
/// K·v = e, K = [H I_m] (the last m entries are the residual H·w − e, negated). K has full
/// row rank (σ_min(K) ≥ 1) and the condition number of the stacked problem [H; I]
/// (√(1 + σ_max(H)²)), never squared: v = Q·R⁻ᵀ·e from the Householder QR Kᵀ = Q·R, an
/// (f + m) × m factorization of about 2·(f + m)·m² flops instead of the 2·(f + m)·f² of the
/// stacked one.
///
/// `h_column(p, j)` gives H[j, p]; `r_d` has m values, `r_u` f values; the solution z is
/// written to `z` (f values). `None` when a diagonal entry of R is zero, which full row rank
/// rules out.
pub(crate) fn regularized_step(
    m: usize,
    f: usize,
    h_column: impl Fn(usize, usize) -> f64,
    r_d: &[f64],
    r_u: &[f64],
    workspace: &mut StepWorkspace,
    z: &mut [f64],
) -> Option<()> {
    let rows = f + m;
    let StepWorkspace {
        factor,
        tau,
        rhs,
        solution,
    } = workspace;
    factor.clear();
    factor.resize(rows * m, 0.0);
    rhs.clear();
    rhs.extend_from_slice(&r_d[..m]);
    for j in 0..m {
        let column = &mut factor[j * rows..(j + 1) * rows];
        for p in 0..f {
            let entry = h_column(p, j);
            column[p] = entry;
            rhs[j] -= entry * r_u[p];
        }
        column[f + j] = 1.0;
    }
    tau.clear();
    tau.resize(m, 0.0);
    for pivot in 0..m {
        let (done, later_columns) = factor.split_at_mut((pivot + 1) * rows);
        let column = &mut done[pivot * rows + pivot..];
        tau[pivot] = make_reflector(column);
        if column[0] == 0.0 {
            return None;
        }
        for target in later_columns.chunks_exact_mut(rows) {
            reflect(column, tau[pivot], &mut target[pivot..]);
        }
    }
    // Rᵀ·t = e by forward substitution; R[i, j] (i ≤ j) sits at factor[j·rows + i].
    for j in 0..m {
        let mut value = rhs[j];
        for i in 0..j {
            value -= factor[j * rows + i] * rhs[i];
        }
        rhs[j] = value / factor[j * rows + j];
    }
    // v = Q·[t; 0] = H₀·H₁·…·H_(m−1)·[t; 0].
    solution.clear();
    solution.resize(rows, 0.0);
    solution[..m].copy_from_slice(&rhs[..m]);
    for pivot in (0..m).rev() {
        let reflector = &factor[pivot * rows + pivot..(pivot + 1) * rows];
        reflect(reflector, tau[pivot], &mut solution[pivot..]);
    }
    for p in 0..f {
        z[p] = r_u[p] + solution[p];
    }
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// z of min ‖H·z − r_d‖² + ‖z − r_u‖² by the normal equations (I + HᵀH)·z = Hᵀ·r_d + r_u,
    /// solved by faer's LU: an independent reference on well-conditioned problems.
    fn normal_equations(h: &Mat<f64>, r_d: &[f64], r_u: &[f64]) -> Vec<f64> {
        use faer::linalg::solvers::Solve;
        let f = h.ncols();
        let normal = Mat::from_fn(f, f, |a, b| {
            (0..h.nrows()).map(|j| h[(j, a)] * h[(j, b)]).sum::<f64>()
                + if a == b { 1.0 } else { 0.0 }
        });
        let rhs = Mat::from_fn(f, 1, |a, _| {
            (0..h.nrows()).map(|j| h[(j, a)] * r_d[j]).sum::<f64>() + r_u[a]
        });
        let z = normal.partial_piv_lu().solve(&rhs);
        (0..f).map(|a| z[(a, 0)]).collect()
    }

    #[test]
    fn regularized_step_of_one_column() {
        // H = [[1], [1]], r_d = (1, 2), r_u = (0): (1 + 2)·z = 3, z = 1.
        let h = [1.0, 1.0];
        let mut z = [0.0];
        regularized_step(
            2,
            1,
            |_, j| h[j],
            &[1.0, 2.0],
            &[0.0],
            &mut StepWorkspace::default(),
            &mut z,
        )
        .unwrap();
        assert!((z[0] - 1.0).abs() < 1e-15, "{z:?}");
    }

    #[test]
    fn regularized_step_matches_the_normal_equations() {
        // Deterministic pseudo-random H of 3 × f for f = 0..7 (fewer and more columns than
        // rows), one workspace reused across sizes.
        let mut workspace = StepWorkspace::default();
        for f in 0..7 {
            let h = Mat::from_fn(3, f, |j, p| ((7 * j + 3 * p + 1) as f64 * 0.37).sin() * 4.0);
            let r_d = [0.5, -1.5, 2.0];
            let r_u: Vec<f64> = (0..f).map(|p| (p as f64 * 0.9).cos()).collect();
            let mut z = vec![0.0; f];
            regularized_step(3, f, |p, j| h[(j, p)], &r_d, &r_u, &mut workspace, &mut z).unwrap();
            let expected = normal_equations(&h, &r_d, &r_u);
            for (a, b) in z.iter().zip(&expected) {
                assert!((a - b).abs() < 1e-12, "f = {f}: {z:?} vs {expected:?}");
            }
        }
    }

    #[test]
    fn weighted_solve_moves_effort_to_the_cheap_column() {
        // Two columns with the same effect: the minimum of w₁x₁² + w₂x₂² with x₁ + x₂ = 1 is
        // x_i ∝ 1/w_i.
        let matrix = Mat::from_fn(1, 2, |_, _| 1.0);
        let effort_sqrt = [1.0, 3.0_f64.sqrt()];
        let x = weighted_least_squares_solve(&matrix, &[0, 1], &effort_sqrt, &[1.0], None, &[1.0])
            .unwrap();
        assert!(
            (x[0] - 0.75).abs() < 1e-14 && (x[1] - 0.25).abs() < 1e-14,
            "{x:?}"
        );
    }

    #[test]
    fn weighted_solve_of_a_deficient_subset_is_least_squares() {
        // One column (1, 1) cannot give (1, 0): the least-squares answer is x = 1/2.
        let matrix = Mat::from_fn(2, 1, |_, _| 1.0);
        let x = weighted_least_squares_solve(&matrix, &[0], &[1.0], &[1.0, 1.0], None, &[1.0, 0.0])
            .unwrap();
        assert!((x[0] - 0.5).abs() < 1e-14, "{x:?}");
    }
}
