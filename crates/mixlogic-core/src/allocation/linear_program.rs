//! The one linear program of allocation,
//!
//! maximize λ subject to A_S·x = λ·r, l ≤ x ≤ h, λ ≥ 0, with l ≤ 0 ≤ h,
//!
//! over the columns S of A. Its optimum λ* says how far along the direction r admissible
//! commands reach: r is attainable when λ* ≥ 1 (Durham's direct allocation, and the
//! attainable acceleration along an axis for r = e_j). The callers pass x = u − u₀, the
//! command's offset from a reference u₀ inside the box (0, or the previous command under
//! rate limits), so that x = 0 is feasible; λ* does not depend on the units of the rows.
//!
//! Scaling: each equality row j is divided by s_j = max_i |A[j, i]|, and λ is replaced by
//! μ = λ/c with c = 1 / max_j |r_j / s_j|, so that every coefficient of the scaled rows,
//! μ's included, has a magnitude of at most 1 and the tolerances below are relative to 1.
//!
//! # The solver
//!
//! A dense bounded-variable primal simplex written for this problem ([`bounded_simplex`]):
//! a few equality rows (one per DOF, at most 6), a few dozen box-bounded variables, a zero
//! right-hand side so that x = 0 is feasible from the start. It works on one row-major
//! tableau B⁻¹·M of m × (n + 1) entries, allocated once per solve, with no allocation in the
//! pivoting loop, and refines the final basic values by an LU solve of the original rows.
//!
//! Why not a crate: `microlp` (a maintained pure-Rust simplex) builds a general model for
//! every solve; `benches/kernels.rs` of this crate times both on the programs of the
//! shipped fixtures. The other pure-Rust LP crates found, `simplex` (last release 2020) and
//! `rustplex` (0.x, "early development" by its README), are general modeling APIs too, with
//! the same per-model setup. `microlp` stays as a dev-dependency that the tests below
//! compare this solver with on random programs.

use super::AllocationError;
use super::tolerances::{
    LP_COEFFICIENT_FLOOR, LP_OPTIMALITY_TOLERANCE, LP_PIVOTS_PER_VARIABLE, LP_RATIO_TIE,
};
use faer::Mat;

/// The optimum of the linear program.
#[derive(Debug, Clone, PartialEq)]
pub struct LargestMultiple {
    /// λ*, ≥ 0.
    pub scale: f64,
    /// An optimal x, one value per listed column, each within its bounds.
    pub commands: Vec<f64>,
}

/// Solves the linear program for the columns `columns` of `matrix`, direction `direction`
/// (one value per row) and bounds `lower` ≤ x ≤ `upper` (one pair per listed column, with
/// lower ≤ 0 ≤ upper). A zero direction is unbounded in λ; it is answered λ* = +∞ with
/// x = 0, which the callers treat as "attained by doing nothing".
pub fn largest_multiple(
    matrix: &Mat<f64>,
    columns: &[usize],
    direction: &[f64],
    lower: &[f64],
    upper: &[f64],
) -> Result<LargestMultiple, AllocationError> {
    let zero = LargestMultiple {
        scale: 0.0,
        commands: vec![0.0; columns.len()],
    };
    if direction.iter().all(|value| *value == 0.0) {
        return Ok(LargestMultiple {
            scale: f64::INFINITY,
            ..zero
        });
    }
    let rows = matrix.nrows();
    let row_scales: Vec<f64> = (0..rows)
        .map(|row| {
            columns
                .iter()
                .map(|&column| matrix[(row, column)].abs())
                .fold(0.0, f64::max)
        })
        .collect();
    // A row no allocatable column acts on forces λ·r_j = 0: λ* = 0 when r_j ≠ 0.
    if (0..rows).any(|row| row_scales[row] == 0.0 && direction[row] != 0.0) {
        return Ok(zero);
    }
    let reach = (0..rows)
        .filter(|&row| row_scales[row] > 0.0)
        .map(|row| (direction[row] / row_scales[row]).abs())
        .fold(0.0, f64::max);
    if reach == 0.0 {
        return Ok(LargestMultiple {
            scale: f64::INFINITY,
            ..zero
        });
    }
    let multiple_unit = 1.0 / reach;

    // Variables: u (one per listed column), then μ. Rows that nothing acts on (and that the
    // direction does not touch, checked above) are 0 = 0 and left out.
    let k = columns.len();
    let width = k + 1;
    let kept: Vec<usize> = (0..rows).filter(|&row| row_scales[row] > 0.0).collect();
    let mut coefficients = vec![0.0; kept.len() * width];
    for (position, &row) in kept.iter().enumerate() {
        let scale = row_scales[row];
        let line = &mut coefficients[position * width..(position + 1) * width];
        for (entry, &column) in line.iter_mut().zip(columns) {
            *entry = matrix[(row, column)] / scale;
        }
        line[k] = -direction[row] / scale * multiple_unit;
    }
    let mut cost = vec![0.0; width];
    cost[k] = 1.0;
    let mut lower_all = lower[..k].to_vec();
    let mut upper_all = upper[..k].to_vec();
    lower_all.push(0.0);
    upper_all.push(f64::INFINITY);
    let solution = bounded_simplex(
        &BoundedProgram {
            rows: kept.len(),
            coefficients: &coefficients,
            cost: &cost,
            lower: &lower_all,
            upper: &upper_all,
        },
        &mut SimplexWorkspace::default(),
    )
    .map_err(|failure| AllocationError::LinearProgram(failure.to_string()))?;
    Ok(LargestMultiple {
        scale: solution[k].max(0.0) * multiple_unit,
        commands: solution[..k].to_vec(),
    })
}

/// maximize cᵀx subject to M·x = 0 and l ≤ x ≤ u, with l ≤ 0 ≤ u so that x = 0 is feasible.
/// M is `rows` × `cost.len()`, row-major, with entries of magnitude about 1 or less (the
/// tolerances are absolute).
#[derive(Debug, Clone, Copy)]
pub(crate) struct BoundedProgram<'a> {
    pub(crate) rows: usize,
    pub(crate) coefficients: &'a [f64],
    pub(crate) cost: &'a [f64],
    pub(crate) lower: &'a [f64],
    /// May hold +∞ (and `lower` −∞) for a one-sided or free variable.
    pub(crate) upper: &'a [f64],
}

/// Why [`bounded_simplex`] gave no optimum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub(crate) enum SimplexFailure {
    /// The objective grows without bound along a feasible ray.
    #[error("the linear program is unbounded")]
    Unbounded,
    /// More than [`LP_PIVOTS_PER_VARIABLE`] pivots per variable: not expected with the
    /// anti-cycling rule, kept as a guard against a numerical breakdown.
    #[error("the simplex reached its pivot limit without an optimum")]
    PivotLimit,
}

/// What occupies a row of the basis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Basic {
    /// The structural variable of this index.
    Variable(usize),
    /// The row's artificial variable, fixed at 0 (bounds [0, 0]): it never re-enters, so
    /// its column is not stored.
    Artificial,
}

/// The buffers of one solve, reusable across solves of the same size.
#[derive(Debug, Default)]
pub(crate) struct SimplexWorkspace {
    /// B⁻¹·M, row-major.
    tableau: Vec<f64>,
    /// Reduced costs d = c − c_Bᵀ·B⁻¹·M.
    reduced: Vec<f64>,
    /// Values of every structural variable (basic ones are kept in `basic_values`).
    values: Vec<f64>,
    basic_values: Vec<f64>,
    basis: Vec<Basic>,
    is_basic: Vec<bool>,
}

/// Solves a [`BoundedProgram`] by the bounded-variable primal simplex (Dantzig's upper-bounding
/// technique, 1955), returning an optimal x.
///
/// 1. Start: x = 0, the basis made of one artificial variable per row (fixed at 0). A crash
///    pivots into the basis, row by row, the structural column of largest |entry| among
///    those whose bounds strictly contain 0 (Gauss–Jordan with complete pivoting), as long
///    as that entry exceeds [`LP_COEFFICIENT_FLOOR`]. Since the right-hand side is 0, every
///    basic value stays 0: no phase 1 is needed. An artificial left in a row keeps it.
/// 2. Pricing: a nonbasic variable j may enter upwards when d_j > [`LP_OPTIMALITY_TOLERANCE`]
///    and x_j < u_j, downwards when d_j < −that and x_j > l_j (a nonbasic variable may sit
///    strictly between its bounds, at its start value 0). Dantzig's rule takes the largest
///    |d_j|; after a degenerate step (length ≤ [`LP_RATIO_TIE`]) Bland's rule takes the
///    smallest eligible index instead, until a step makes progress. A cycle is a sequence of
///    degenerate steps only, each then chosen by Bland's rule, which cannot cycle (Bland
///    1977): the method terminates.
/// 3. Ratio test: the entering variable moves until a basic variable reaches a bound or it
///    reaches its own other bound (a bound flip, no pivot). Among ratios within
///    [`LP_RATIO_TIE`] of the least, Bland's rule takes the smallest variable index, Dantzig's
///    the largest |pivot| for stability. Entries below [`LP_COEFFICIENT_FLOOR`] never block.
/// 4. At the optimum the basic values are recomputed from the original rows, B·x_B = −N·x_N,
///    by an LU solve with partial pivoting (removing the drift of the tableau updates), and
///    every value is clamped into its bounds.
pub(crate) fn bounded_simplex(
    program: &BoundedProgram<'_>,
    workspace: &mut SimplexWorkspace,
) -> Result<Vec<f64>, SimplexFailure> {
    let m = program.rows;
    let width = program.cost.len();
    let BoundedProgram {
        coefficients,
        cost,
        lower,
        upper,
        ..
    } = *program;
    let SimplexWorkspace {
        tableau,
        reduced,
        values,
        basic_values,
        basis,
        is_basic,
    } = workspace;
    tableau.clear();
    tableau.extend_from_slice(&coefficients[..m * width]);
    values.clear();
    values.resize(width, 0.0);
    basic_values.clear();
    basic_values.resize(m, 0.0);
    basis.clear();
    basis.resize(m, Basic::Artificial);
    is_basic.clear();
    is_basic.resize(width, false);

    // 1. Crash.
    for _ in 0..m {
        let mut best: Option<(usize, usize, f64)> = None;
        for row in 0..m {
            if basis[row] != Basic::Artificial {
                continue;
            }
            for column in 0..width {
                if is_basic[column] || lower[column] >= 0.0 || upper[column] <= 0.0 {
                    continue;
                }
                let size = tableau[row * width + column].abs();
                if size > LP_COEFFICIENT_FLOOR && best.is_none_or(|(_, _, top)| size > top) {
                    best = Some((row, column, size));
                }
            }
        }
        let Some((row, column, _)) = best else {
            break;
        };
        pivot(tableau, None, m, width, row, column);
        basis[row] = Basic::Variable(column);
        is_basic[column] = true;
    }
    // Reduced costs of the crashed basis.
    reduced.clear();
    reduced.extend_from_slice(cost);
    for row in 0..m {
        if let Basic::Variable(variable) = basis[row] {
            let weight = cost[variable];
            if weight != 0.0 {
                for column in 0..width {
                    reduced[column] -= weight * tableau[row * width + column];
                }
            }
        }
    }

    // 2–3. Pivoting.
    let pivot_limit = LP_PIVOTS_PER_VARIABLE * (width + m);
    let mut bland = false;
    let mut optimal = false;
    for _ in 0..pivot_limit {
        // Pricing.
        let mut entering: Option<(usize, f64)> = None;
        for column in 0..width {
            if is_basic[column] {
                continue;
            }
            let d = reduced[column];
            let eligible = (d > LP_OPTIMALITY_TOLERANCE && values[column] < upper[column])
                || (d < -LP_OPTIMALITY_TOLERANCE && values[column] > lower[column]);
            if !eligible {
                continue;
            }
            if bland {
                entering = Some((column, d));
                break;
            }
            if entering.is_none_or(|(_, top)| d.abs() > top.abs()) {
                entering = Some((column, d));
            }
        }
        let Some((column, d)) = entering else {
            optimal = true;
            break;
        };
        let direction = d.signum();

        // Ratio test. Basic value i moves at rate α_i = −direction·T[i, column].
        let own_range = if direction > 0.0 {
            upper[column] - values[column]
        } else {
            values[column] - lower[column]
        };
        let mut least = f64::INFINITY;
        for row in 0..m {
            let rate = -direction * tableau[row * width + column];
            if let Some(ratio) = ratio(basis[row], rate, basic_values[row], lower, upper) {
                least = least.min(ratio);
            }
        }
        let step;
        let mut leaving: Option<usize> = None;
        if own_range <= least + LP_RATIO_TIE {
            step = own_range;
        } else {
            step = least;
            let mut chosen: Option<(usize, f64, usize)> = None;
            for row in 0..m {
                let rate = -direction * tableau[row * width + column];
                let Some(ratio) = ratio(basis[row], rate, basic_values[row], lower, upper) else {
                    continue;
                };
                if ratio > least + LP_RATIO_TIE {
                    continue;
                }
                let index = match basis[row] {
                    Basic::Variable(variable) => variable,
                    Basic::Artificial => width + row,
                };
                let better = match chosen {
                    None => true,
                    Some((_, top, smallest)) => {
                        if bland {
                            index < smallest
                        } else {
                            rate.abs() > top
                        }
                    }
                };
                if better {
                    chosen = Some((row, rate.abs(), index));
                }
            }
            leaving = chosen.map(|(row, _, _)| row);
        }
        if !step.is_finite() {
            return Err(SimplexFailure::Unbounded);
        }
        bland = step <= LP_RATIO_TIE;

        // Move.
        for row in 0..m {
            basic_values[row] -= direction * tableau[row * width + column] * step;
        }
        match leaving {
            None => {
                values[column] = if direction > 0.0 {
                    upper[column]
                } else {
                    lower[column]
                };
            }
            Some(row) => {
                let rate = -direction * tableau[row * width + column];
                if let Basic::Variable(variable) = basis[row] {
                    values[variable] = if rate > 0.0 {
                        upper[variable]
                    } else {
                        lower[variable]
                    };
                    is_basic[variable] = false;
                }
                let entered = values[column] + direction * step;
                pivot(tableau, Some(reduced), m, width, row, column);
                basis[row] = Basic::Variable(column);
                is_basic[column] = true;
                basic_values[row] = entered;
            }
        }
    }
    if !optimal {
        return Err(SimplexFailure::PivotLimit);
    }

    // 4. Values and refinement.
    for row in 0..m {
        if let Basic::Variable(variable) = basis[row] {
            values[variable] = basic_values[row];
        }
    }
    if basis.iter().all(|basic| *basic != Basic::Artificial) {
        refine(program, basis, values);
    }
    for column in 0..width {
        values[column] = values[column].clamp(lower[column], upper[column]);
    }
    Ok(values.clone())
}

/// The step after which a basic value at `value`, moving at `rate` per unit step, reaches a
/// bound of `basic`; `None` when it does not move (|rate| ≤ [`LP_COEFFICIENT_FLOOR`]) or has
/// no bound that way.
fn ratio(basic: Basic, rate: f64, value: f64, lower: &[f64], upper: &[f64]) -> Option<f64> {
    if rate.abs() <= LP_COEFFICIENT_FLOOR {
        return None;
    }
    let (low, high) = match basic {
        Basic::Variable(variable) => (lower[variable], upper[variable]),
        Basic::Artificial => (0.0, 0.0),
    };
    let bound = if rate > 0.0 { high } else { low };
    bound.is_finite().then(|| ((bound - value) / rate).max(0.0))
}

/// Gauss–Jordan pivot of the tableau (and the reduced costs) on entry (row, column).
fn pivot(
    tableau: &mut [f64],
    reduced: Option<&mut Vec<f64>>,
    m: usize,
    width: usize,
    row: usize,
    column: usize,
) {
    let (before, rest) = tableau.split_at_mut(row * width);
    let (pivot_row, after) = rest.split_at_mut(width);
    let inverse = 1.0 / pivot_row[column];
    for entry in pivot_row.iter_mut() {
        *entry *= inverse;
    }
    pivot_row[column] = 1.0;
    let eliminate = |line: &mut [f64]| {
        let factor = line[column];
        if factor != 0.0 {
            for (entry, p) in line.iter_mut().zip(pivot_row.iter()) {
                *entry -= factor * p;
            }
            line[column] = 0.0;
        }
    };
    for line in before.chunks_exact_mut(width) {
        eliminate(line);
    }
    for line in after.chunks_exact_mut(width).take(m - row - 1) {
        eliminate(line);
    }
    if let Some(reduced) = reduced {
        eliminate(reduced);
    }
}

/// Recomputes the basic values from the original rows: B·x_B = −N·x_N, by Gaussian elimination
/// with partial pivoting on the m × m basis matrix. Leaves `values` as they are when B is
/// numerically singular (a zero pivot), which a basis the simplex reached never is.
fn refine(program: &BoundedProgram<'_>, basis: &[Basic], values: &mut [f64]) {
    let m = program.rows;
    let width = program.cost.len();
    let columns: Vec<usize> = basis
        .iter()
        .filter_map(|basic| match basic {
            Basic::Variable(variable) => Some(*variable),
            Basic::Artificial => None,
        })
        .collect();
    // Augmented [B | −N·x_N], row-major m × (m + 1).
    let stride = m + 1;
    let mut system = vec![0.0; m * stride];
    for row in 0..m {
        let line = &program.coefficients[row * width..(row + 1) * width];
        let mut rhs = 0.0;
        for column in 0..width {
            if !columns.contains(&column) {
                rhs -= line[column] * values[column];
            }
        }
        for (position, &column) in columns.iter().enumerate() {
            system[row * stride + position] = line[column];
        }
        system[row * stride + m] = rhs;
    }
    for pivot_column in 0..m {
        let pivot_row = (pivot_column..m)
            .max_by(|&a, &b| {
                system[a * stride + pivot_column]
                    .abs()
                    .total_cmp(&system[b * stride + pivot_column].abs())
            })
            .unwrap_or(pivot_column);
        let pivot = system[pivot_row * stride + pivot_column];
        if pivot == 0.0 {
            return;
        }
        if pivot_row != pivot_column {
            for entry in 0..stride {
                system.swap(pivot_row * stride + entry, pivot_column * stride + entry);
            }
        }
        for row in pivot_column + 1..m {
            let factor = system[row * stride + pivot_column] / pivot;
            if factor != 0.0 {
                for entry in pivot_column..stride {
                    system[row * stride + entry] -= factor * system[pivot_column * stride + entry];
                }
            }
        }
    }
    let mut solved = vec![0.0; m];
    for row in (0..m).rev() {
        let mut value = system[row * stride + m];
        for later in row + 1..m {
            value -= system[row * stride + later] * solved[later];
        }
        solved[row] = value / system[row * stride + row];
    }
    for (position, &column) in columns.iter().enumerate() {
        values[column] = solved[position];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use microlp::{ComparisonOp, OptimizationDirection, Problem};
    use proptest::prelude::*;

    /// Agreement of λ* with `microlp`'s, relative: `microlp` meets its rows and bounds only
    /// to 1e-7 absolute (seen: u = −1.0000001), which lets its λ* exceed the exact one by
    /// several times that where a one-sided column's bound decides it.
    const SOLVER_AGREEMENT: f64 = 1e-5;

    #[test]
    fn two_unit_columns_reach_two_along_their_sum() {
        // A = [[1, 1]]: u₁ + u₂ = λ with |u| ≤ 1 gives λ* = 2.
        let matrix = Mat::from_fn(1, 2, |_, _| 1.0);
        let optimum = largest_multiple(&matrix, &[0, 1], &[1.0], &[-1.0; 2], &[1.0; 2]).unwrap();
        assert!((optimum.scale - 2.0).abs() < 1e-9, "{optimum:?}");
    }

    #[test]
    fn an_axis_nothing_acts_on_is_not_reached() {
        let matrix = Mat::from_fn(2, 1, |row, _| if row == 0 { 1.0 } else { 0.0 });
        let optimum = largest_multiple(&matrix, &[0], &[0.0, 1.0], &[-1.0], &[1.0]).unwrap();
        assert_eq!(optimum.commands, vec![0.0]);
        assert!(optimum.scale.abs() < 1e-15);
    }

    #[test]
    fn tiny_demands_are_scaled_not_lost() {
        // A = diag(1, 2), r = (1e-9, 0): u₁ = λ·1e-9 ≤ 1 gives λ* = 1e9.
        let matrix = Mat::from_fn(
            2,
            2,
            |row, column| {
                if row == column { (row + 1) as f64 } else { 0.0 }
            },
        );
        let optimum =
            largest_multiple(&matrix, &[0, 1], &[1e-9, 0.0], &[-1.0; 2], &[1.0; 2]).unwrap();
        assert!((optimum.scale / 1e9 - 1.0).abs() < 1e-9, "{optimum:?}");
    }

    #[test]
    fn a_direction_outside_the_span_is_not_reached() {
        // Two equal columns (1, 1): only multiples of (1, 1) are reached, so (1, 0) gets 0.
        let matrix = Mat::from_fn(2, 2, |_, _| 1.0);
        let optimum =
            largest_multiple(&matrix, &[0, 1], &[1.0, 0.0], &[-1.0; 2], &[1.0; 2]).unwrap();
        assert!(optimum.scale.abs() < 1e-12, "{optimum:?}");
        let along = largest_multiple(&matrix, &[0, 1], &[1.0, 1.0], &[-1.0; 2], &[1.0; 2]).unwrap();
        assert!((along.scale - 2.0).abs() < 1e-12, "{along:?}");
    }

    #[test]
    fn a_free_ray_is_unbounded() {
        // maximize x₀ with x₀ − x₁ = 0, x₀ ∈ [−1, ∞), x₁ ∈ (−∞, ∞).
        let program = BoundedProgram {
            rows: 1,
            coefficients: &[1.0, -1.0],
            cost: &[1.0, 0.0],
            lower: &[-1.0, f64::NEG_INFINITY],
            upper: &[f64::INFINITY, f64::INFINITY],
        };
        assert_eq!(
            bounded_simplex(&program, &mut SimplexWorkspace::default()),
            Err(SimplexFailure::Unbounded)
        );
    }

    #[test]
    fn a_degenerate_program_terminates_at_its_optimum() {
        // Many identical columns make every step after the first degenerate: maximize
        // x₀ + … + x₅ subject to (x₀ + x₁ + x₂) − (x₃ + x₄ + x₅) = 0, |x| ≤ 1: optimum 6.
        let program = BoundedProgram {
            rows: 1,
            coefficients: &[1.0, 1.0, 1.0, -1.0, -1.0, -1.0],
            cost: &[1.0; 6],
            lower: &[-1.0; 6],
            upper: &[1.0; 6],
        };
        let x = bounded_simplex(&program, &mut SimplexWorkspace::default()).unwrap();
        assert!((x.iter().sum::<f64>() - 6.0).abs() < 1e-12, "{x:?}");
    }

    /// λ* by `microlp` on the same scaled program, the solver used before this one.
    fn microlp_scale(matrix: &Mat<f64>, direction: &[f64], lower: &[f64], upper: &[f64]) -> f64 {
        let (rows, columns) = matrix.shape();
        let mut problem = Problem::new(OptimizationDirection::Maximize);
        let variables: Vec<_> = (0..columns)
            .map(|column| problem.add_var(0.0, (lower[column], upper[column])))
            .collect();
        let multiple = problem.add_var(1.0, (0.0, f64::INFINITY));
        for row in 0..rows {
            let mut terms: Vec<(microlp::Variable, f64)> = variables
                .iter()
                .enumerate()
                .map(|(column, &variable)| (variable, matrix[(row, column)]))
                .collect();
            terms.push((multiple, -direction[row]));
            problem.add_constraint(terms.as_slice(), ComparisonOp::Eq, 0.0);
        }
        problem
            .solve()
            .unwrap()
            .into_solution()
            .unwrap()
            .var_value(multiple)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// On random programs of 1 to 6 rows and up to 24 columns with bounds that contain 0
        /// (some one-sided, as a jet's), λ* agrees with `microlp`'s and the command meets
        /// A·x = λ*·r inside the box.
        #[test]
        fn agrees_with_microlp_on_random_programs(
            rows in 1usize..=6,
            extra in 0usize..=18,
            entries in proptest::collection::vec(-1.0f64..1.0, 6 * 24),
            direction in proptest::collection::vec(-2.0f64..2.0, 6),
            lows in proptest::collection::vec(-1.0f64..0.0, 24),
            highs in proptest::collection::vec(0.0f64..1.0, 24),
            one_sided in proptest::collection::vec(0u8..4, 24),
        ) {
            let columns = rows + extra;
            let matrix = Mat::from_fn(rows, columns, |row, column| entries[row * 24 + column]);
            let direction = &direction[..rows];
            prop_assume!(direction.iter().any(|value| value.abs() > 1e-3));
            // A quarter of the columns push only (lower bound 0).
            let lower: Vec<f64> = (0..columns)
                .map(|column| if one_sided[column] == 0 { 0.0 } else { lows[column] })
                .collect();
            let upper: Vec<f64> = (0..columns).map(|column| highs[column] + 1e-3).collect();
            let all: Vec<usize> = (0..columns).collect();
            let optimum = largest_multiple(&matrix, &all, direction, &lower, &upper).unwrap();
            let expected = microlp_scale(&matrix, direction, &lower, &upper);
            prop_assert!(
                (optimum.scale - expected).abs() <= SOLVER_AGREEMENT * expected.max(1.0),
                "λ* {} vs microlp {}", optimum.scale, expected
            );
            prop_assert!(
                (0..columns).all(|column| optimum.commands[column] >= lower[column]
                    && optimum.commands[column] <= upper[column])
            );
            for row in 0..rows {
                let achieved: f64 = (0..columns)
                    .map(|column| matrix[(row, column)] * optimum.commands[column])
                    .sum();
                prop_assert!(
                    (achieved - optimum.scale * direction[row]).abs() <= 1e-9 * columns as f64,
                    "row {row}: {achieved} vs {}", optimum.scale * direction[row]
                );
            }
        }
    }
}
