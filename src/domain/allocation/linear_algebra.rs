//! Small dense kernels of allocation: matrix–vector products, norms, the weighted
//! pseudo-inverse of a column subset and a Householder least-squares solve.

use crate::domain::tolerances::default_rank_tolerance;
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

/// ‖x‖₂.
pub(crate) fn norm(x: &[f64]) -> f64 {
    x.iter().map(|value| value * value).sum::<f64>().sqrt()
}

/// The command x = W_u⁻¹·pinv(W_v·A_S·W_u⁻¹)·W_v·r on the columns S of A: among the
/// commands of least weighted demand error ‖W_v(A_S·x − r)‖₂ the one of least effort
/// ‖W_u·x‖₂. `effort_sqrt` is diag(W_u) per column of A (all columns, indexed by column),
/// `dof_weights` diag(W_v) per row. A rank-deficient A_S is handled by truncating singular
/// values at or below `rank_tolerance` (relative; `None`: max(m, |S|)·ε) times the largest.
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
    let threshold = rank_tolerance.unwrap_or_else(|| default_rank_tolerance(m, k)) * largest;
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

/// Solves min ‖M·x − b‖₂ for a tall M (`rows` ≥ `columns`, stored column-major in `matrix`,
/// overwritten) by Householder QR; `b` is overwritten too. `None` when M lacks full column
/// rank (a zero pivot of R), which weighted least squares never meets because its stacked
/// matrix holds the positive diagonal W_u.
pub(crate) fn householder_least_squares(
    rows: usize,
    columns: usize,
    matrix: &mut [f64],
    b: &mut [f64],
) -> Option<Vec<f64>> {
    for pivot in 0..columns {
        let (done, later_columns) = matrix.split_at_mut((pivot + 1) * rows);
        let column = &mut done[pivot * rows..];
        let length = norm(&column[pivot..]);
        if length == 0.0 {
            return None;
        }
        let alpha = if column[pivot] > 0.0 { -length } else { length };
        // Householder vector v = x − α·e₁, kept in place of x until the later columns and b
        // are reflected; R's diagonal entry is α.
        column[pivot] -= alpha;
        let reflector = &column[pivot..];
        let v_norm_squared: f64 = reflector.iter().map(|x| x * x).sum();
        let reflect = |target: &mut [f64]| {
            let dot: f64 = reflector
                .iter()
                .zip(target.iter())
                .map(|(v, t)| v * t)
                .sum();
            let factor = 2.0 * dot / v_norm_squared;
            for (t, v) in target.iter_mut().zip(reflector) {
                *t -= factor * v;
            }
        };
        for target in later_columns.chunks_exact_mut(rows) {
            reflect(&mut target[pivot..]);
        }
        reflect(&mut b[pivot..]);
        column[pivot] = alpha;
    }
    let mut solution = vec![0.0; columns];
    for row in (0..columns).rev() {
        let mut value = b[row];
        for later in row + 1..columns {
            value -= matrix[later * rows + row] * solution[later];
        }
        solution[row] = value / matrix[row * rows + row];
    }
    Some(solution)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn householder_matches_the_normal_equations_on_a_small_problem() {
        // M = [[1, 0], [0, 1], [1, 1]], b = (1, 2, 4): MᵀM = [[2, 1], [1, 2]], Mᵀb = (5, 6),
        // so x = (4/3, 7/3).
        let mut matrix = vec![1.0, 0.0, 1.0, 0.0, 1.0, 1.0];
        let mut b = vec![1.0, 2.0, 4.0];
        let x = householder_least_squares(3, 2, &mut matrix, &mut b).unwrap();
        assert!((x[0] - 4.0 / 3.0).abs() < 1e-14, "{x:?}");
        assert!((x[1] - 7.0 / 3.0).abs() < 1e-14, "{x:?}");
    }

    #[test]
    fn householder_refuses_a_zero_column() {
        let mut matrix = vec![1.0, 0.0, 0.0, 0.0];
        let mut b = vec![1.0, 1.0];
        assert!(householder_least_squares(2, 2, &mut matrix, &mut b).is_none());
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
