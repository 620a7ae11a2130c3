//! The prepared allocator: the vehicle's effectiveness, its failures and weights, and the
//! pseudo-inverse reconfigured on the effectors left; and the answer of one allocation.

use super::failures::{Failures, OutputState};
use super::linear_algebra::{norm, times_columns};
use super::linear_program::largest_multiple;
use super::tolerances::{ATTAINABLE_SCALE_SLACK, ATTAINED_RELATIVE_ERROR};
use super::weights::Weights;
use super::wls::WlsWarmStart;
use super::{AllocationError, AllocationOptions, Method};
use crate::effectiveness::Effectiveness;
use crate::mixing::{Diagnostics, MixingError, MixingOptions, mix, saturation_limits};
use crate::tolerances::SATURATION_SLACK;
use faer::Mat;

/// The pseudo-inverse on the effectors left after failures, with the disturbance of the
/// stuck ones and the command that cancels it. Rows keep the positions of the intact
/// vehicle's outputs.
#[derive(Debug, Clone)]
pub struct Reconfiguration {
    /// One state per output.
    pub states: Vec<OutputState>,
    /// Kn_w = W^(−1/2)·pinv(A_F·W^(−1/2)) on the free outputs F (n outputs × m DOFs); the rows
    /// of failed outputs are exactly 0.0, and A·Kn_w = I (eq. 6.5 on the effectors left).
    pub normalized: Mat<f64>,
    /// Kmix = D_max·Kn_w (eq. 6.4), rad or fraction per unit demand.
    pub matrix: Mat<f64>,
    /// Diagnostics of Kn_w: the rank report and condition number are those of A_F·W^(−1/2)
    /// (A_F's own when no weights are given); the identity residual, per-DOF maximum demand
    /// and limiting outputs are Kn_w's, with output indices of the intact vehicle.
    pub diagnostics: Diagnostics,
    /// A_stuck·u_stuck: the accelerations the stuck outputs cause, per DOF (canonical order);
    /// zero without stuck outputs.
    pub disturbance: Vec<f64>,
    /// −Kn_w·disturbance: the normalized command of the free outputs that cancels the
    /// disturbance (0 on failed rows).
    pub offset_normalized: Vec<f64>,
    /// The offset in rad or fraction: D_max·offset_normalized.
    pub offset_commands: Vec<f64>,
    /// Whether the offset alone stays within every limit (|u_i| ≤ 1 + [`SATURATION_SLACK`]),
    /// so that the disturbance can be cancelled with the free effectors' linear authority.
    pub offset_within_limits: bool,
}

impl Reconfiguration {
    /// The normalized command the linear law starts from before any demand: each failed
    /// output's held position and, on the free outputs, the offset that cancels the stuck
    /// outputs' disturbance. The law is then u = base + Kn_w·d.
    pub fn base_command(&self) -> Vec<f64> {
        self.states
            .iter()
            .zip(&self.offset_normalized)
            .map(|(state, offset)| state.held().unwrap_or(*offset))
            .collect()
    }
}

/// Reconfigures Kn for `failures` and `weights` (both checked against `effectiveness`).
/// [`MixingError::RankDeficient`] when the free outputs do not span the DOFs.
pub(crate) fn reconfigure(
    effectiveness: &Effectiveness,
    failures: &Failures,
    weights: &Weights,
    options: &MixingOptions,
) -> Result<Reconfiguration, MixingError> {
    let a = &effectiveness.matrix;
    let (m, n) = a.shape();
    let states = failures.states().to_vec();
    let free: Vec<usize> = (0..n).filter(|&i| !states[i].is_failed()).collect();
    let scaled = Effectiveness {
        dofs: effectiveness.dofs,
        outputs: free
            .iter()
            .map(|&i| effectiveness.outputs[i].clone())
            .collect(),
        matrix: Mat::from_fn(m, free.len(), |row, position| {
            let column = free[position];
            a[(row, column)] / weights.effort_sqrt[column]
        }),
    };
    let reduced = mix(scaled, options)?;
    let mut normalized = Mat::zeros(n, m);
    for (position, &column) in free.iter().enumerate() {
        for j in 0..m {
            normalized[(column, j)] =
                reduced.normalized[(position, j)] / weights.effort_sqrt[column];
        }
    }
    let matrix = Mat::from_fn(n, m, |i, j| {
        effectiveness.outputs[i].max * normalized[(i, j)]
    });
    let product = a * &normalized;
    let identity_residual = (0..m)
        .flat_map(|i| (0..m).map(move |j| (i, j)))
        .map(|(i, j)| (product[(i, j)] - if i == j { 1.0 } else { 0.0 }).abs())
        .fold(0.0, f64::max);
    let (max_demand, limiting_output) = saturation_limits(&normalized, free.iter().copied());
    let held: Vec<usize> = (0..n).filter(|&i| states[i].is_failed()).collect();
    let held_values: Vec<f64> = held
        .iter()
        .map(|&i| states[i].held().unwrap_or(0.0))
        .collect();
    let disturbance = times_columns(a, &held, &held_values);
    let offset_normalized: Vec<f64> = (0..n)
        .map(|i| {
            -(0..m)
                .map(|j| normalized[(i, j)] * disturbance[j])
                .sum::<f64>()
        })
        .collect();
    let offset_commands = offset_normalized
        .iter()
        .zip(&effectiveness.outputs)
        .map(|(u, output)| u * output.max)
        .collect();
    let offset_within_limits = offset_normalized
        .iter()
        .all(|u| u.abs() <= 1.0 + SATURATION_SLACK);
    Ok(Reconfiguration {
        states,
        diagnostics: Diagnostics {
            rank: reduced.diagnostics.rank,
            condition_number: reduced.diagnostics.condition_number,
            identity_residual,
            max_demand,
            limiting_output,
        },
        normalized,
        matrix,
        disturbance,
        offset_normalized,
        offset_commands,
        offset_within_limits,
    })
}

/// A vehicle ready to allocate demands: effectiveness, failures, weights, options and the
/// reconfigured pseudo-inverse, computed once.
#[derive(Debug, Clone)]
pub struct Allocator {
    pub(crate) effectiveness: Effectiveness,
    pub(crate) weights: Weights,
    pub(crate) options: AllocationOptions,
    pub(crate) reconfiguration: Reconfiguration,
    /// The free (allocatable) outputs, ascending.
    pub(crate) free: Vec<usize>,
    /// The demand-error weight of weighted least squares after making γ dimensionless.
    pub(crate) wls_gamma_effective: f64,
}

/// The answer of one allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct Allocation {
    pub method: Method,
    /// The demand d, per DOF in canonical order.
    pub demand: Vec<f64>,
    /// u per output, each within [−1, 1]; a failed output holds its position (0 when off).
    pub normalized: Vec<f64>,
    /// δ = u·δmax per output, rad or fraction.
    pub commands: Vec<f64>,
    /// A·u: the accelerations achieved, per DOF (including a stuck effector's disturbance).
    pub achieved: Vec<f64>,
    /// A·u − d per DOF.
    pub error: Vec<f64>,
    /// ‖A·u − d‖₂ / ‖d‖₂; `None` for a zero demand.
    pub relative_error: Option<f64>,
    /// Free outputs at a limit (|u_i| ≥ 1 − [`SATURATION_SLACK`]), ascending.
    pub saturated: Vec<usize>,
    /// Iterations of the method: solves of the pseudo-inverse (1 for `pseudo_inverse`),
    /// active-set iterations (`wls`), linear programs (`direct`, 1).
    pub iterations: usize,
    /// False only when weighted least squares stopped at its iteration limit before
    /// optimality; the commands are then its last (admissible) iterate.
    pub converged: bool,
    /// Whether some admissible command achieves d: the method attained it (relative error
    /// ≤ [`ATTAINED_RELATIVE_ERROR`]), or the largest multiple λ* of d − disturbance reached
    /// by the free outputs is ≥ 1 − [`ATTAINABLE_SCALE_SLACK`]. `None` when the method
    /// missed and [`AllocationOptions::check_attainability`] is off.
    pub attainable: Option<bool>,
    /// `direct` only: λ*, the largest multiple of d − disturbance the free outputs reach
    /// (+∞ when that is zero).
    pub demand_scale: Option<f64>,
    /// `wls` only: the final iterate and its active bounds, to warm-start the next demand.
    pub warm_start: Option<WlsWarmStart>,
}

impl Allocator {
    /// Prepares `effectiveness` for allocation; `failures` and `weights` must have been
    /// checked against it. [`MixingError::RankDeficient`] when the outputs left after the
    /// failures do not span the DOFs.
    pub fn new(
        effectiveness: Effectiveness,
        failures: &Failures,
        weights: &Weights,
        options: &AllocationOptions,
    ) -> Result<Self, MixingError> {
        let reconfiguration = reconfigure(&effectiveness, failures, weights, &options.mixing)?;
        let free: Vec<usize> = (0..effectiveness.outputs.len())
            .filter(|&i| !reconfiguration.states[i].is_failed())
            .collect();
        // σ_min(A_F·W_u⁻¹) > 0 since the reconfiguration succeeded with full row rank.
        let sigma_min = reconfiguration
            .diagnostics
            .rank
            .singular_values
            .last()
            .copied()
            .unwrap_or(1.0);
        let smallest_dof_weight = weights.dof.iter().copied().fold(f64::INFINITY, f64::min);
        let wls_gamma_effective = options.wls_gamma / (smallest_dof_weight * sigma_min).powi(2);
        Ok(Self {
            effectiveness,
            weights: weights.clone(),
            options: *options,
            reconfiguration,
            free,
            wls_gamma_effective,
        })
    }

    pub fn effectiveness(&self) -> &Effectiveness {
        &self.effectiveness
    }

    pub fn reconfiguration(&self) -> &Reconfiguration {
        &self.reconfiguration
    }

    pub fn weights(&self) -> &Weights {
        &self.weights
    }

    pub fn options(&self) -> &AllocationOptions {
        &self.options
    }

    /// The free (allocatable) outputs, ascending.
    pub fn free_outputs(&self) -> &[usize] {
        &self.free
    }

    /// Allocates `demand` (per DOF, canonical order) by `method`, `wls` cold-started with
    /// no preferred command.
    pub fn allocate(&self, method: Method, demand: &[f64]) -> Result<Allocation, AllocationError> {
        match method {
            Method::PseudoInverse => self.pseudo_inverse(demand),
            Method::Redistributed => self.redistributed(demand),
            Method::Wls => self.wls(demand, None, None),
            Method::Direct => self.direct(demand),
        }
    }

    /// Checks `demand` and returns what the free outputs must produce: d − disturbance.
    pub(crate) fn remaining_demand(&self, demand: &[f64]) -> Result<Vec<f64>, AllocationError> {
        let m = self.effectiveness.dofs.len();
        if demand.len() != m {
            return Err(AllocationError::DemandLength {
                expected: m,
                actual: demand.len(),
            });
        }
        if let Some(index) = demand.iter().position(|value| !value.is_finite()) {
            return Err(AllocationError::NonFiniteDemand { index });
        }
        Ok(demand
            .iter()
            .zip(&self.reconfiguration.disturbance)
            .map(|(d, disturbance)| d - disturbance)
            .collect())
    }

    /// The unclipped pseudo-inverse commands Kn_w·`remaining` of the free outputs, in their
    /// order.
    pub(crate) fn linear_commands(&self, remaining: &[f64]) -> Vec<f64> {
        let kn = &self.reconfiguration.normalized;
        self.free
            .iter()
            .map(|&i| {
                (0..remaining.len())
                    .map(|j| kn[(i, j)] * remaining[j])
                    .sum()
            })
            .collect()
    }

    /// The largest multiple λ* of `remaining` that the free outputs reach, with its command.
    pub(crate) fn largest_multiple(
        &self,
        remaining: &[f64],
    ) -> Result<(f64, Vec<f64>), AllocationError> {
        let optimum = largest_multiple(&self.effectiveness.matrix, &self.free, remaining)?;
        Ok((optimum.scale, optimum.commands))
    }

    /// Assembles the answer from the free outputs' commands (one per free output, clipped
    /// to [−1, 1] here so that rounding never leaves a limit). `attainable` is computed when
    /// not known: by the method's own error first, else (when enabled) by the linear program.
    pub(crate) fn answer(
        &self,
        method: Method,
        demand: &[f64],
        free_commands: &[f64],
        progress: Progress,
    ) -> Result<Allocation, AllocationError> {
        let n = self.effectiveness.outputs.len();
        let mut normalized: Vec<f64> = self
            .reconfiguration
            .states
            .iter()
            .map(|state| state.held().unwrap_or(0.0))
            .collect();
        for (&column, value) in self.free.iter().zip(free_commands) {
            normalized[column] = value.clamp(-1.0, 1.0);
        }
        let all: Vec<usize> = (0..n).collect();
        let achieved = times_columns(&self.effectiveness.matrix, &all, &normalized);
        let error: Vec<f64> = achieved.iter().zip(demand).map(|(a, d)| a - d).collect();
        let demand_norm = norm(demand);
        let relative_error = (demand_norm > 0.0).then(|| norm(&error) / demand_norm);
        let commands = normalized
            .iter()
            .zip(&self.effectiveness.outputs)
            .map(|(u, output)| u * output.max)
            .collect();
        let saturated = self
            .free
            .iter()
            .copied()
            .filter(|&i| normalized[i].abs() >= 1.0 - SATURATION_SLACK)
            .collect();
        let attainable = match progress.attainable {
            Some(known) => Some(known),
            None => {
                let attained = match relative_error {
                    None => norm(&error) == 0.0,
                    Some(relative) => relative <= ATTAINED_RELATIVE_ERROR,
                };
                if attained {
                    Some(true)
                } else if self.options.check_attainability {
                    let remaining = self.remaining_demand(demand)?;
                    let (scale, _) = self.largest_multiple(&remaining)?;
                    Some(scale >= 1.0 - ATTAINABLE_SCALE_SLACK)
                } else {
                    None
                }
            }
        };
        Ok(Allocation {
            method,
            demand: demand.to_vec(),
            normalized,
            commands,
            achieved,
            error,
            relative_error,
            saturated,
            iterations: progress.iterations,
            converged: progress.converged,
            attainable,
            demand_scale: progress.demand_scale,
            warm_start: progress.warm_start,
        })
    }
}

/// What a method knows about its own run, for [`Allocator::answer`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Progress {
    pub(crate) iterations: usize,
    pub(crate) converged: bool,
    /// Known attainability (`direct` knows it from its linear program).
    pub(crate) attainable: Option<bool>,
    pub(crate) demand_scale: Option<f64>,
    pub(crate) warm_start: Option<WlsWarmStart>,
}

impl Progress {
    /// A run of `iterations` that converged, with nothing else known.
    pub(crate) fn converged(iterations: usize) -> Self {
        Self {
            iterations,
            converged: true,
            attainable: None,
            demand_scale: None,
            warm_start: None,
        }
    }
}
