//! The redistributed pseudo-inverse (Virnig and Bodden's redistributed pseudo-inverse, as in
//! QCAT's `rpi`): solve with the pseudo-inverse, fix every effector that exceeds a limit at
//! that limit, and solve the demand still unmet with the others.

use super::allocator::Progress;
use super::linear_algebra::{times_columns, weighted_least_squares_solve};
use super::{Allocation, AllocationError, Allocator, Method};
use crate::tolerances::SATURATION_SLACK;

impl Allocator {
    /// Iterates u_F = W_u⁻¹·pinv(W_v·A_F·W_u⁻¹)·W_v·r_F over the free set F, starting from
    /// every free output and r_F = d − disturbance. Each pass fixes the outputs with
    /// |u_i| > 1 + [`SATURATION_SLACK`] at sign(u_i), subtracts A_i·sign(u_i) from r_F and
    /// drops them from F; it stops when no output newly saturates or F is empty. Once F no
    /// longer spans the DOFs the pseudo-inverse is the (DOF-weighted) least-squares one.
    /// Iterations: the pseudo-inverse solves.
    pub fn redistributed(&self, demand: &[f64]) -> Result<Allocation, AllocationError> {
        let mut remaining = self.remaining_demand(demand)?;
        let a = &self.effectiveness.matrix;
        let mut free = self.free.clone();
        let mut fixed: Vec<(usize, f64)> = Vec::new();
        let mut iterations = 0;
        let mut solution: Vec<f64> = Vec::new();
        while !free.is_empty() {
            iterations += 1;
            solution = weighted_least_squares_solve(
                a,
                &free,
                &self.weights.effort_sqrt,
                &self.weights.dof,
                self.options.mixing.rank_tolerance,
                &remaining,
            )
            .ok_or(AllocationError::NoConvergence)?;
            let newly: Vec<(usize, f64)> = free
                .iter()
                .zip(&solution)
                .filter(|(_, u)| u.abs() > 1.0 + SATURATION_SLACK)
                .map(|(&column, u)| (column, u.signum()))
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
            &commands,
            Progress::converged(iterations),
        )
    }
}
