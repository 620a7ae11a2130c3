//! Weighted least-squares allocation with box constraints, by the active-set method of
//! Härkegård, "Efficient active set algorithms for solving constrained least squares
//! problems in aircraft control allocation" (CDC 2002), QCAT's `wls_alloc`:
//!
//! min over −1 ≤ u ≤ 1 of ‖W_u(u − u_p)‖² + γ'·‖W_v(A·u − d)‖²,
//!
//! rewritten as the least-squares problem min ‖A_ls·u − b_ls‖ with
//! A_ls = [√γ'·W_v·A; W_u] and b_ls = [√γ'·W_v·d; W_u·u_p], over the free outputs (failed
//! ones are held and their effect moved into d). W_u = W^(1/2) holds the effector weights,
//! W_v the DOF weights, u_p the preferred command (0 by default).
//!
//! γ is made dimensionless: the rows of A mix units (rad/s² and length/s²) and their scale
//! varies by orders of magnitude between vehicles, so a fixed γ would let effort compete
//! with demand error on a weak vehicle. With γ' = γ / (min_j w_v,j · σ_min(A_F·W_u⁻¹))², the
//! solution of an attainable demand whose commands stay inside the limits differs from the
//! weighted pseudo-inverse's by a relative Tikhonov bias of at most 1/γ (1e-6 by default).
//!
//! Each iteration solves the equality-constrained problem on the free set by Householder
//! QR (never the normal equations, whose condition number would be squared); a step that
//! leaves the box is cut at the first bound, which joins the working set; at a feasible
//! optimum of the working set, the bound with the most negative Lagrange multiplier leaves
//! it, and when none is negative the solution is optimal.

use super::allocator::Progress;
use super::linear_algebra::householder_least_squares;
use super::tolerances::WLS_MULTIPLIER_RELATIVE;
use super::{Allocation, AllocationError, Allocator, Method};
use crate::domain::tolerances::SATURATION_SLACK;

/// Which bound holds an output in the working set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActiveBound {
    /// Not in the working set.
    Free,
    /// Held at u = −1.
    Lower,
    /// Held at u = +1.
    Upper,
}

/// A start for weighted least squares: normally the previous demand's final iterate.
#[derive(Debug, Clone, PartialEq)]
pub struct WlsWarmStart {
    /// u per output (values of failed outputs are ignored); clipped to [−1, 1] and set to
    /// the bound of every active output before use.
    pub normalized: Vec<f64>,
    /// The working set, one entry per output (entries of failed outputs are ignored).
    pub active: Vec<ActiveBound>,
}

impl Allocator {
    /// Weighted least-squares allocation of `demand`. `preferred` (u_p per output, within
    /// [−1, 1]) defaults to 0; `warm_start` defaults to u = 0 with an empty working set. At
    /// most `options.wls_max_iterations` iterations; when they run out the last iterate,
    /// always admissible, is answered with `converged: false`.
    pub fn wls(
        &self,
        demand: &[f64],
        preferred: Option<&[f64]>,
        warm_start: Option<&WlsWarmStart>,
    ) -> Result<Allocation, AllocationError> {
        let remaining = self.remaining_demand(demand)?;
        let n = self.effectiveness.outputs.len();
        let free = &self.free;
        let k = free.len();
        let m = remaining.len();
        if let Some(preferred) = preferred
            && (preferred.len() != n || preferred.iter().any(|u| !u.is_finite() || u.abs() > 1.0))
        {
            return Err(AllocationError::BadStart {
                what: "preferred command",
            });
        }
        if let Some(start) = warm_start
            && (start.normalized.len() != n
                || start.active.len() != n
                || start.normalized.iter().any(|u| !u.is_finite()))
        {
            return Err(AllocationError::BadStart { what: "warm start" });
        }

        // A_ls (m + k rows, k columns, column-major) and b_ls.
        let rows = m + k;
        let root_gamma = self.wls_gamma_effective.sqrt();
        let a = &self.effectiveness.matrix;
        let effort = &self.weights.effort_sqrt;
        let dof = &self.weights.dof;
        let mut stacked = vec![0.0; rows * k];
        for (position, &column) in free.iter().enumerate() {
            for j in 0..m {
                stacked[position * rows + j] = root_gamma * dof[j] * a[(j, column)];
            }
            stacked[position * rows + m + position] = effort[column];
        }
        let mut b = vec![0.0; rows];
        for j in 0..m {
            b[j] = root_gamma * dof[j] * remaining[j];
        }
        for (position, &column) in free.iter().enumerate() {
            b[m + position] = effort[column] * preferred.map_or(0.0, |p| p[column]);
        }

        let mut u = vec![0.0; k];
        let mut active = vec![ActiveBound::Free; k];
        if let Some(start) = warm_start {
            for (position, &column) in free.iter().enumerate() {
                active[position] = start.active[column];
                u[position] = match active[position] {
                    ActiveBound::Free => start.normalized[column].clamp(-1.0, 1.0),
                    ActiveBound::Lower => -1.0,
                    ActiveBound::Upper => 1.0,
                };
            }
        }
        // Residual r = b − A_ls·u.
        let mut residual = b.clone();
        for (position, value) in u.iter().enumerate() {
            for row in 0..rows {
                residual[row] -= stacked[position * rows + row] * value;
            }
        }
        let largest_column = (0..k)
            .map(|position| {
                stacked[position * rows..(position + 1) * rows]
                    .iter()
                    .map(|x| x * x)
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        let multiplier_floor =
            -WLS_MULTIPLIER_RELATIVE * largest_column * b.iter().map(|x| x * x).sum::<f64>().sqrt();

        let mut iterations = 0;
        let mut converged = false;
        while iterations < self.options.wls_max_iterations {
            iterations += 1;
            let working: Vec<usize> = (0..k)
                .filter(|&position| active[position] == ActiveBound::Free)
                .collect();
            // Step p on the free set: min ‖A_free·p − r‖ over the rows that involve it (the
            // m demand rows and the effort rows of the free columns).
            let involved: Vec<usize> = (0..m)
                .chain(working.iter().map(|position| m + position))
                .collect();
            let mut step = vec![0.0; k];
            if !working.is_empty() {
                let height = involved.len();
                let mut matrix = Vec::with_capacity(height * working.len());
                for &position in &working {
                    matrix.extend(involved.iter().map(|&row| stacked[position * rows + row]));
                }
                let mut rhs: Vec<f64> = involved.iter().map(|&row| residual[row]).collect();
                let solved =
                    householder_least_squares(height, working.len(), &mut matrix, &mut rhs)
                        .ok_or(AllocationError::NoConvergence)?;
                for (&position, value) in working.iter().zip(solved) {
                    step[position] = value;
                }
            }
            let leaves = working
                .iter()
                .any(|&position| (u[position] + step[position]).abs() > 1.0 + SATURATION_SLACK);
            let fraction = if leaves {
                // Cut the step at the first bound it meets; that bound joins the working set.
                let (blocking, fraction) = working
                    .iter()
                    .filter(|&&position| step[position] != 0.0)
                    .map(|&position| {
                        let bound = step[position].signum();
                        (position, ((bound - u[position]) / step[position]).max(0.0))
                    })
                    .fold((working[0], f64::INFINITY), |best, candidate| {
                        if candidate.1 < best.1 {
                            candidate
                        } else {
                            best
                        }
                    });
                active[blocking] = if step[blocking] > 0.0 {
                    ActiveBound::Upper
                } else {
                    ActiveBound::Lower
                };
                fraction.min(1.0)
            } else {
                1.0
            };
            for &position in &working {
                u[position] = (u[position] + fraction * step[position]).clamp(-1.0, 1.0);
            }
            for (position, bound) in active.iter().enumerate() {
                match bound {
                    ActiveBound::Lower => u[position] = -1.0,
                    ActiveBound::Upper => u[position] = 1.0,
                    ActiveBound::Free => {}
                }
            }
            residual.clone_from(&b);
            for (position, value) in u.iter().enumerate() {
                for row in 0..rows {
                    residual[row] -= stacked[position * rows + row] * value;
                }
            }
            if leaves {
                continue;
            }
            // Multipliers μ_i = ±(A_lsᵀ·r)_i, + at an upper bound and − at a lower one.
            let most_negative = (0..k)
                .filter_map(|position| {
                    let sign = match active[position] {
                        ActiveBound::Free => return None,
                        ActiveBound::Upper => 1.0,
                        ActiveBound::Lower => -1.0,
                    };
                    let gradient: f64 = (0..rows)
                        .map(|row| stacked[position * rows + row] * residual[row])
                        .sum();
                    Some((position, sign * gradient))
                })
                .fold(None, |best: Option<(usize, f64)>, candidate| match best {
                    Some(best) if best.1 <= candidate.1 => Some(best),
                    _ => Some(candidate),
                });
            match most_negative {
                Some((position, multiplier)) if multiplier < multiplier_floor => {
                    active[position] = ActiveBound::Free;
                }
                _ => {
                    converged = true;
                    break;
                }
            }
        }

        let mut start = WlsWarmStart {
            normalized: vec![0.0; n],
            active: vec![ActiveBound::Free; n],
        };
        for (position, &column) in free.iter().enumerate() {
            start.normalized[column] = u[position];
            start.active[column] = active[position];
        }
        self.answer(
            Method::Wls,
            demand,
            &u,
            Progress {
                iterations,
                converged,
                attainable: None,
                demand_scale: None,
                warm_start: Some(start),
            },
        )
    }
}
