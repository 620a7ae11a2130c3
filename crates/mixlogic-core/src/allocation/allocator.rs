//! The prepared allocator: the vehicle's effectiveness, its failures and weights, and the
//! pseudo-inverse reconfigured on the effectors left; and the answer of one allocation.

use super::failures::{Failures, OutputState};
use super::limits::Setting;
use super::linear_algebra::times_columns;
use super::linear_program::largest_multiple;
use super::tolerances::{ATTAINABLE_SCALE_SLACK, BOUND_TOLERANCE};
use super::weights::Weights;
use super::wls::WlsWarmStart;
use super::{AllocationError, AllocationOptions, GammaScaling, Method};
use crate::effectiveness::Effectiveness;
use crate::linalg::{identity_residual, norm};
use crate::mixing::{Diagnostics, MixingError, MixingOptions, pseudo_inverse, saturation_limits};
use crate::tolerances::SATURATION_SLACK;
use faer::Mat;

/// The pseudo-inverse on the effectors left after failures, with the disturbance of the
/// stuck ones and the command that cancels it. Rows keep the positions of the intact
/// vehicle's outputs.
#[derive(Debug, Clone)]
pub struct Reconfiguration {
    /// One state per output.
    pub states: Vec<OutputState>,
    /// Kn_w = W^(−1/2)·pinv(A_F·W^(−1/2)) on the free outputs F (n outputs × m DOFs); the rows of
    /// failed outputs are exactly 0.0, and A·Kn_w = I (eq. 6.5 in docs/method.md on the effectors
    /// left).
    pub normalized: Mat<f64>,
    /// Kmix = D_max·Kn_w (eq. 6.4 in docs/method.md), rad or fraction per unit demand.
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
    /// Whether the offset alone stays within every limit (within [`SATURATION_SLACK`]), so
    /// that the disturbance can be cancelled with the free effectors' linear authority.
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
    let scaled = Mat::from_fn(m, free.len(), |row, position| {
        let column = free[position];
        a[(row, column)] / weights.effort_sqrt[column]
    });
    let reduced = pseudo_inverse(&scaled, effectiveness.dofs, options)?;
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
    let identity_residual = identity_residual(a, &normalized);
    let limits = saturation_limits(&normalized, free.iter().copied(), &effectiveness.outputs);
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
        .zip(effectiveness.outputs.iter())
        .map(|(u, output)| u * output.max)
        .collect();
    let offset_within_limits = offset_normalized
        .iter()
        .zip(effectiveness.outputs.iter())
        .all(|(u, output)| {
            *u >= output.bounds.lower - SATURATION_SLACK
                && *u <= output.bounds.upper + SATURATION_SLACK
        });
    Ok(Reconfiguration {
        states,
        diagnostics: Diagnostics {
            rank: reduced.rank,
            condition_number: reduced.condition_number,
            identity_residual,
            max_demand: limits.positive,
            limiting_output: limits.positive_output,
            max_demand_negative: limits.negative,
            limiting_output_negative: limits.negative_output,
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
    /// √γ' of weighted least squares, the square root of the demand-error weight the
    /// solver uses (see [`super::wls`]); kept as the root, which the solver multiplies by,
    /// since γ' itself overflows for a matrix whose σ_min is below about 1e-154.
    pub(crate) wls_gamma_root: f64,
    /// Position limits, u_p = 0, u₀ = 0.
    pub(crate) position: Setting,
}

/// Which bound of its box a saturated output sits at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Lower,
    Upper,
}

/// A free output at a bound of its box.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SaturatedOutput {
    /// The output (index into the effectiveness outputs).
    pub output: usize,
    pub side: Side,
    /// Whether that bound is a rate bound (previous ± rate·dt) rather than a position limit.
    pub rate_bound: bool,
}

/// The answer of one allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct Allocation {
    pub method: Method,
    /// The demand d, per DOF in canonical order.
    pub demand: Vec<f64>,
    /// u per output, each within its box: the method's own iterate, which
    /// [`Allocator`] checks against the box (a step outside by more than
    /// [`BOUND_TOLERANCE`] is [`AllocationError::OutsideLimits`], never clipped away); a
    /// failed output holds its position (0 when off).
    pub normalized: Vec<f64>,
    /// δ = u·δscale per output, rad or fraction.
    pub commands: Vec<f64>,
    /// A·u: the accelerations achieved, per DOF (including a stuck effector's disturbance).
    pub achieved: Vec<f64>,
    /// A·u − d per DOF, in each DOF's unit.
    pub error: Vec<f64>,
    /// ‖A·u − d‖₂ / ‖d‖₂; `None` for a zero demand. It mixes the DOFs' units: a summary,
    /// never the attainability verdict.
    pub relative_error: Option<f64>,
    /// Free outputs at a bound of their box (within [`SATURATION_SLACK`]), ascending.
    pub saturated: Vec<SaturatedOutput>,
    /// Iterations of the method: solves of the pseudo-inverse (1 for `pseudo_inverse`),
    /// active-set iterations (`wls`), linear programs (`direct`, 1).
    pub iterations: usize,
    /// Whether the answer is the method's optimum: false only when weighted least squares
    /// stopped at its iteration limit before its optimality conditions held; the commands
    /// are then its last (admissible) iterate.
    pub converged: bool,
    /// `wls` only: the largest violation of its optimality conditions, relative to the
    /// scale of each gradient entry (see [`super::wls`]); ≤ [`WLS_KKT_RELATIVE`] when
    /// converged.
    ///
    /// [`WLS_KKT_RELATIVE`]: super::tolerances::WLS_KKT_RELATIVE
    pub kkt_residual: Option<f64>,
    /// The verdict: whether some admissible command (within this call's box) achieves d,
    /// decided for every method alike by λ* ≥ 1 − [`ATTAINABLE_SCALE_SLACK`]. `None` when
    /// [`AllocationOptions::check_attainability`] is off (except for `direct`, which always
    /// knows).
    pub attainable: Option<bool>,
    /// λ*, the largest multiple of the demand's direction (d − disturbance, measured from
    /// the reference command's accelerations) that the free outputs reach within the box,
    /// dimensionless and free of units (+∞ when that direction is zero); `None` when not
    /// computed.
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
        let wls_gamma_root = match options.wls_gamma_scaling {
            GammaScaling::AsGiven => options.wls_gamma.sqrt(),
            GammaScaling::Dimensionless => {
                // σ_min(A_F·W_u⁻¹) > 0 since the reconfiguration succeeded with full row rank.
                let sigma_min = reconfiguration
                    .diagnostics
                    .rank
                    .singular_values
                    .last()
                    .copied()
                    .unwrap_or(1.0);
                let smallest_dof_weight = weights.dof.iter().copied().fold(f64::INFINITY, f64::min);
                // √(γ / (w·σ)²) without the square, which underflows to 0.
                options.wls_gamma.sqrt() / (smallest_dof_weight * sigma_min)
            }
        };
        let position = Setting::position(&effectiveness);
        Ok(Self {
            effectiveness,
            weights: weights.clone(),
            options: *options,
            reconfiguration,
            free,
            wls_gamma_root,
            position,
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

    /// γ', the demand-error weight weighted least squares uses (γ itself with
    /// [`GammaScaling::AsGiven`]); +∞ where it overflows, which the solver, working with
    /// its root, never meets.
    pub fn wls_gamma_effective(&self) -> f64 {
        self.wls_gamma_root.powi(2)
    }

    /// The position limits with u_p = 0 and u₀ = 0, the setting of [`Allocator::allocate`].
    pub fn position_setting(&self) -> &Setting {
        &self.position
    }

    /// Allocates `demand` (per DOF, canonical order) by `method` within the position limits,
    /// with no preferred command, `wls` cold-started.
    pub fn allocate(&self, method: Method, demand: &[f64]) -> Result<Allocation, AllocationError> {
        self.allocate_in(method, demand, &self.position)
    }

    /// Allocates `demand` by `method` within `setting` (one value per output in each of its
    /// vectors), `wls` cold-started.
    pub fn allocate_in(
        &self,
        method: Method,
        demand: &[f64],
        setting: &Setting,
    ) -> Result<Allocation, AllocationError> {
        self.check_setting(setting)?;
        match method {
            Method::PseudoInverse => self.pseudo_inverse(demand, setting),
            Method::Redistributed => self.redistributed(demand, setting),
            Method::Wls => self.wls(demand, setting, None),
            Method::Direct => self.direct(demand, setting),
        }
    }

    /// Refuses a setting without one finite value per output in each vector, a box with a
    /// free output's lower bound above its upper one, or a reference outside the box.
    pub(crate) fn check_setting(&self, setting: &Setting) -> Result<(), AllocationError> {
        let n = self.effectiveness.outputs.len();
        let lengths = [
            setting.limits.lower.len(),
            setting.limits.upper.len(),
            setting.preferred.len(),
            setting.reference.len(),
        ];
        if lengths.iter().any(|&length| length != n) {
            return Err(AllocationError::BadStart { what: "setting" });
        }
        let consistent = self.free.iter().all(|&i| {
            let (low, high) = (setting.limits.lower[i], setting.limits.upper[i]);
            let reference = setting.reference[i];
            low.is_finite()
                && high.is_finite()
                && low <= high
                && setting.preferred[i].is_finite()
                && reference >= low
                && reference <= high
        });
        if consistent {
            Ok(())
        } else {
            Err(AllocationError::BadStart { what: "setting" })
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

    /// Kn_w·`remaining` per free output, in their order: the weighted pseudo-inverse's
    /// command, unclipped.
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

    /// The minimum-effort exact command about the preferred one, per free output:
    /// u_p + Kn_w·(r − A_F·u_p) (the linear commands when u_p = 0). It achieves r exactly and
    /// minimizes ‖W_u(u − u_p)‖ among the commands that do.
    pub(crate) fn linear_commands_about(&self, remaining: &[f64], preferred: &[f64]) -> Vec<f64> {
        let preferred_free: Vec<f64> = self.free.iter().map(|&i| preferred[i]).collect();
        if preferred_free.iter().all(|u| *u == 0.0) {
            return self.linear_commands(remaining);
        }
        let produced = times_columns(&self.effectiveness.matrix, &self.free, &preferred_free);
        let rest: Vec<f64> = remaining
            .iter()
            .zip(&produced)
            .map(|(r, p)| r - p)
            .collect();
        self.linear_commands(&rest)
            .iter()
            .zip(&preferred_free)
            .map(|(u, p)| u + p)
            .collect()
    }

    /// The largest multiple λ* of the direction r − A_F·u₀ that the free outputs reach from
    /// the reference u₀ within the box of `setting`, with its command u₀ + x* per free output.
    pub(crate) fn largest_multiple(
        &self,
        remaining: &[f64],
        setting: &Setting,
    ) -> Result<(f64, Vec<f64>), AllocationError> {
        let reference: Vec<f64> = self.free.iter().map(|&i| setting.reference[i]).collect();
        let produced = times_columns(&self.effectiveness.matrix, &self.free, &reference);
        let direction: Vec<f64> = remaining
            .iter()
            .zip(&produced)
            .map(|(r, p)| r - p)
            .collect();
        let lower: Vec<f64> = self
            .free
            .iter()
            .zip(&reference)
            .map(|(&i, u)| setting.limits.lower[i] - u)
            .collect();
        let upper: Vec<f64> = self
            .free
            .iter()
            .zip(&reference)
            .map(|(&i, u)| setting.limits.upper[i] - u)
            .collect();
        let optimum = largest_multiple(
            &self.effectiveness.matrix,
            &self.free,
            &direction,
            &lower,
            &upper,
        )?;
        let commands = optimum
            .commands
            .iter()
            .zip(&reference)
            .map(|(x, u)| u + x)
            .collect();
        Ok((optimum.scale, commands))
    }

    /// Assembles the answer from the free outputs' commands (one per free output, in their
    /// order). Every command is checked against the box of `setting` first: one outside by
    /// more than [`BOUND_TOLERANCE`] (or not finite) is [`AllocationError::OutsideLimits`];
    /// one outside by less is rounding and is set onto its bound. The verdict is the
    /// method's own λ* when it has one, else (when enabled) that of the linear program.
    pub(crate) fn answer(
        &self,
        method: Method,
        demand: &[f64],
        setting: &Setting,
        free_commands: &[f64],
        outcome: SolverOutcome,
    ) -> Result<Allocation, AllocationError> {
        let n = self.effectiveness.outputs.len();
        let mut normalized: Vec<f64> = self
            .reconfiguration
            .states
            .iter()
            .map(|state| state.held().unwrap_or(0.0))
            .collect();
        for (&column, &value) in self.free.iter().zip(free_commands) {
            let (lower, upper) = (setting.limits.lower[column], setting.limits.upper[column]);
            if !(value >= lower - BOUND_TOLERANCE && value <= upper + BOUND_TOLERANCE) {
                return Err(AllocationError::OutsideLimits {
                    method,
                    output: column,
                    value,
                    lower,
                    upper,
                });
            }
            normalized[column] = value.clamp(lower, upper);
        }
        let all: Vec<usize> = (0..n).collect();
        let achieved = times_columns(&self.effectiveness.matrix, &all, &normalized);
        let error: Vec<f64> = achieved.iter().zip(demand).map(|(a, d)| a - d).collect();
        let demand_norm = norm(demand);
        let relative_error = (demand_norm > 0.0).then(|| norm(&error) / demand_norm);
        let commands = normalized
            .iter()
            .zip(self.effectiveness.outputs.iter())
            .map(|(u, output)| u * output.max)
            .collect();
        let position = &self.position.limits;
        let saturated = self
            .free
            .iter()
            .filter_map(|&i| {
                let u = normalized[i];
                let (side, bound, position_bound) =
                    if u <= setting.limits.lower[i] + SATURATION_SLACK {
                        (Side::Lower, setting.limits.lower[i], position.lower[i])
                    } else if u >= setting.limits.upper[i] - SATURATION_SLACK {
                        (Side::Upper, setting.limits.upper[i], position.upper[i])
                    } else {
                        return None;
                    };
                Some(SaturatedOutput {
                    output: i,
                    side,
                    rate_bound: (bound - position_bound).abs() > SATURATION_SLACK,
                })
            })
            .collect();
        let demand_scale = match outcome.demand_scale {
            Some(scale) => Some(scale),
            None if self.options.check_attainability => {
                let remaining = self.remaining_demand(demand)?;
                Some(self.largest_multiple(&remaining, setting)?.0)
            }
            None => None,
        };
        let attainable = demand_scale.map(|scale| scale >= 1.0 - ATTAINABLE_SCALE_SLACK);
        Ok(Allocation {
            method,
            demand: demand.to_vec(),
            normalized,
            commands,
            achieved,
            error,
            relative_error,
            saturated,
            iterations: outcome.iterations,
            converged: outcome.converged,
            kkt_residual: outcome.kkt_residual,
            attainable,
            demand_scale,
            warm_start: outcome.warm_start,
        })
    }
}

/// What a method reports about its own run, for [`Allocator::answer`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SolverOutcome {
    pub(crate) iterations: usize,
    pub(crate) converged: bool,
    /// `wls`: its relative KKT residual.
    pub(crate) kkt_residual: Option<f64>,
    /// λ*, when the method computed it (`direct` does: it is its linear program).
    pub(crate) demand_scale: Option<f64>,
    pub(crate) warm_start: Option<WlsWarmStart>,
}

impl SolverOutcome {
    /// A run of `iterations` that converged, with nothing else known.
    pub(crate) fn converged(iterations: usize) -> Self {
        Self {
            iterations,
            converged: true,
            kkt_residual: None,
            demand_scale: None,
            warm_start: None,
        }
    }
}
