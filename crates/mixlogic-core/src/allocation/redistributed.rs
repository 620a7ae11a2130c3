//! The redistributed pseudo-inverse (Virnig and Bodden's redistributed pseudo-inverse, as in
//! QCAT's `rpi`): solve with the pseudo-inverse about the preferred command, fix every
//! effector that passes a bound at that bound, and solve the demand still unmet with the
//! others.
//!
//! # What it guarantees, and what it does not
//!
//! - The answer is always admissible: every pass ends with no free command past its bound
//!   (outputs fixed at a bound stay there).
//! - When the minimum-effort exact command u_p + Kn_w·(r − A_F·u_p) lies inside the box, it is
//!   the answer after one pass: the demand is met exactly, as by Kmix.
//! - Each further pass fixes at least one output, so it stops after at most |F| + 1 passes.
//! - It meets the demand exactly when the outputs left free in its last pass still span the
//!   demand left to them inside their bounds; it then reaches demands beyond Kmix's
//!   linear limit.
//! - It does **not** reach every attainable demand: an output fixed at a bound in an early
//!   pass is never released, even when the optimum needs it back inside its range, so the
//!   last pass may leave part of the demand unmet although some admissible command meets
//!   it. On the `shuttle_ascent_3rot` fixture the demand (0.0696, −0.0908, 0.0900) rad/s²
//!   (roll, pitch, yaw) is attainable (`attainable: true`, λ* > 1), yet redistribution
//!   misses it on one axis by several per cent; `wls` and `direct` meet it. The answer's
//!   `attainable` and `demand_scale` say when this happened.

use super::allocator::SolverOutcome;
use super::limits::Setting;
use super::linear_algebra::{times_columns, weighted_least_squares_solve};
use super::tolerances::BOUND_TOLERANCE;
use super::{Allocation, AllocationError, Allocator, Method};

impl Allocator {
    /// Iterates u_F = u_p,F + W_u⁻¹·pinv(W_v·A_F·W_u⁻¹)·W_v·(r_F − A_F·u_p,F) over the free
    /// set F, starting from every free output, r_F = d − disturbance and u_p the preferred
    /// command of `setting`. Each pass fixes the outputs beyond a bound of the box by more than
    /// [`BOUND_TOLERANCE`] at that bound, subtracts their contribution from r_F and drops them
    /// from F; it stops when no output passes a bound or F is empty. Once F no longer spans
    /// the DOFs the pseudo-inverse is the (DOF-weighted) least-squares one. Iterations: the
    /// pseudo-inverse solves.
    pub fn redistributed(
        &self,
        demand: &[f64],
        setting: &Setting,
    ) -> Result<Allocation, AllocationError> {
        let mut remaining = self.remaining_demand(demand)?;
        let a = &self.effectiveness.matrix;
        let (lower, upper) = (&setting.limits.lower, &setting.limits.upper);
        let mut free = self.free.clone();
        let mut fixed: Vec<(usize, f64)> = Vec::new();
        let mut iterations = 0;
        let mut solution: Vec<f64> = Vec::new();
        while !free.is_empty() {
            iterations += 1;
            let preferred: Vec<f64> = free.iter().map(|&i| setting.preferred[i]).collect();
            let produced = times_columns(a, &free, &preferred);
            let rest: Vec<f64> = remaining
                .iter()
                .zip(&produced)
                .map(|(r, p)| r - p)
                .collect();
            solution = weighted_least_squares_solve(
                a,
                &free,
                &self.weights.effort_sqrt,
                &self.weights.dof,
                self.options.mixing.rank_tolerance,
                &rest,
            )
            .ok_or(AllocationError::NoConvergence)?;
            for (value, p) in solution.iter_mut().zip(&preferred) {
                *value += p;
            }
            let newly: Vec<(usize, f64)> = free
                .iter()
                .zip(&solution)
                .filter_map(|(&column, &u)| {
                    if u > upper[column] + BOUND_TOLERANCE {
                        Some((column, upper[column]))
                    } else if u < lower[column] - BOUND_TOLERANCE {
                        Some((column, lower[column]))
                    } else {
                        None
                    }
                })
                .collect();
            if newly.is_empty() {
                break;
            }
            let columns: Vec<usize> = newly.iter().map(|(column, _)| *column).collect();
            let limits: Vec<f64> = newly.iter().map(|(_, limit)| *limit).collect();
            let produced = times_columns(a, &columns, &limits);
            for (r, p) in remaining.iter_mut().zip(&produced) {
                *r -= p;
            }
            free.retain(|column| !columns.contains(column));
            fixed.extend(newly);
            solution.clear();
        }
        let mut by_output = vec![0.0; self.effectiveness.outputs.len()];
        for (&column, value) in free.iter().zip(&solution) {
            by_output[column] = *value;
        }
        for (column, limit) in fixed {
            by_output[column] = limit;
        }
        let commands: Vec<f64> = self.free.iter().map(|&i| by_output[i]).collect();
        self.answer(
            Method::Redistributed,
            demand,
            setting,
            &commands,
            SolverOutcome::converged(iterations),
        )
    }
}
