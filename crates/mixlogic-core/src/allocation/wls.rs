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
//! Each iteration solves the equality-constrained problem on the free set: with f free
//! outputs it is a least-squares problem of m + f rows and f columns, which
//! the private `regularized_step` turns into the minimum-norm solution of an m × (m + f) system and
//! solves by a Householder QR of m columns (never the normal equations, whose condition
//! number would be squared). On `multi_boost_6dof` (m = 6, f ≤ 24) that is about 2·30·36
//! flops per iteration instead of the 2·30·576 of a QR of the stacked matrix, and with no
//! allocation in the loop; the iterates are those of the stacked QR up to rounding. With the
//! cold start of [`Allocator::wls`] the benchmark's saturating demand takes 14 µs (median of three
//! runs) instead of 70 µs before (one run), on one core without the attainability check. A step that
//! leaves the box is cut at the first bound, which joins the working set; at a feasible
//! optimum of the working set, the bound with the most negative Lagrange multiplier leaves
//! it, and when none is negative the solution is optimal.

use super::allocator::Progress;
use super::linear_algebra::{StepWorkspace, norm, regularized_step};
use super::tolerances::WLS_MULTIPLIER_RELATIVE;
use super::{Allocation, AllocationError, Allocator, Method};
use crate::tolerances::SATURATION_SLACK;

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
    /// [−1, 1]) defaults to 0. `warm_start` defaults to the clipped pseudo-inverse
    /// u = clip(Kn_w·(d − disturbance), −1, 1) with the outputs it saturates (beyond
    /// 1 + [`SATURATION_SLACK`]) in the working set at their bound: any admissible start with a
    /// consistent working set reaches the same optimum (the problem is strictly convex), and
    /// this one is near it (on the saturating `multi_boost_6dof` demand of the benchmark,
    /// 15 instead of 28 iterations from u = 0 with an empty working set). At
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

        // A_ls = [G; D] with G = √γ'·W_v·A_F (m × k, column by column) and D = diag(W_u)
        // on the free outputs; b_ls = [b_d; b_u].
        let root_gamma = self.wls_gamma_effective.sqrt();
        let a = &self.effectiveness.matrix;
        let effort_sqrt = &self.weights.effort_sqrt;
        let dof = &self.weights.dof;
        let mut demand_part = vec![0.0; m * k];
        for (position, &column) in free.iter().enumerate() {
            for j in 0..m {
                demand_part[position * m + j] = root_gamma * dof[j] * a[(j, column)];
            }
        }
        let effort: Vec<f64> = free.iter().map(|&column| effort_sqrt[column]).collect();
        // H's columns G_i / D_i of the step's small-side solve.
        let scaled_part: Vec<f64> = (0..m * k)
            .map(|index| demand_part[index] / effort[index / m])
            .collect();
        let b_demand: Vec<f64> = (0..m).map(|j| root_gamma * dof[j] * remaining[j]).collect();
        let b_effort: Vec<f64> = free
            .iter()
            .zip(&effort)
            .map(|(&column, w)| w * preferred.map_or(0.0, |p| p[column]))
            .collect();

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
        } else {
            // Cold start: the clipped pseudo-inverse, its saturated outputs in the working set.
            let kn = &self.reconfiguration.normalized;
            for (position, &column) in free.iter().enumerate() {
                let linear: f64 = (0..m).map(|j| kn[(column, j)] * remaining[j]).sum();
                (u[position], active[position]) = if linear > 1.0 + SATURATION_SLACK {
                    (1.0, ActiveBound::Upper)
                } else if linear < -1.0 - SATURATION_SLACK {
                    (-1.0, ActiveBound::Lower)
                } else {
                    (linear.clamp(-1.0, 1.0), ActiveBound::Free)
                };
            }
        }
        // Residual r = b_ls − A_ls·u, demand rows and effort rows.
        let mut residual_demand = vec![0.0; m];
        let mut residual_effort = vec![0.0; k];
        let update_residual =
            |u: &[f64], residual_demand: &mut [f64], residual_effort: &mut [f64]| {
                residual_demand.copy_from_slice(&b_demand);
                for (position, value) in u.iter().enumerate() {
                    let column = &demand_part[position * m..(position + 1) * m];
                    for (r, g) in residual_demand.iter_mut().zip(column) {
                        *r -= g * value;
                    }
                    residual_effort[position] = b_effort[position] - effort[position] * value;
                }
            };
        update_residual(&u, &mut residual_demand, &mut residual_effort);
        let largest_column = (0..k)
            .map(|position| {
                (demand_part[position * m..(position + 1) * m]
                    .iter()
                    .map(|x| x * x)
                    .sum::<f64>()
                    + effort[position] * effort[position])
                    .sqrt()
            })
            .fold(0.0, f64::max);
        let b_norm = (norm(&b_demand).powi(2) + norm(&b_effort).powi(2)).sqrt();
        let multiplier_floor = -WLS_MULTIPLIER_RELATIVE * largest_column * b_norm;

        // Buffers of the loop, sized once.
        let mut working: Vec<usize> = Vec::with_capacity(k);
        let mut working_residual: Vec<f64> = Vec::with_capacity(k);
        let mut solved = vec![0.0; k];
        let mut step = vec![0.0; k];
        let mut workspace = StepWorkspace::default();

        let mut iterations = 0;
        let mut converged = false;
        while iterations < self.options.wls_max_iterations {
            iterations += 1;
            working.clear();
            working.extend((0..k).filter(|&position| active[position] == ActiveBound::Free));
            // Step p on the free set: min ‖A_free·p − r‖ over the rows that involve it (the
            // m demand rows and the effort rows of the free columns), that is with z = D·p and
            // H = G_free·D⁻¹: min ‖H·z − r_d‖² + ‖z − r_u‖², solved on the m-row side.
            step.fill(0.0);
            if !working.is_empty() {
                working_residual.clear();
                working_residual.extend(working.iter().map(|&position| residual_effort[position]));
                let f = working.len();
                regularized_step(
                    m,
                    f,
                    |p, j| scaled_part[working[p] * m + j],
                    &residual_demand,
                    &working_residual,
                    &mut workspace,
                    &mut solved[..f],
                )
                .ok_or(AllocationError::NoConvergence)?;
                for (&position, z) in working.iter().zip(&solved) {
                    step[position] = z / effort[position];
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
            update_residual(&u, &mut residual_demand, &mut residual_effort);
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
                    let gradient: f64 = demand_part[position * m..(position + 1) * m]
                        .iter()
                        .zip(&residual_demand)
                        .map(|(g, r)| g * r)
                        .sum::<f64>()
                        + effort[position] * residual_effort[position];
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
