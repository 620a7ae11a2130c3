//! Weighted least-squares allocation with box constraints, by the active-set method of
//! Härkegård, "Efficient active set algorithms for solving constrained least squares
//! problems in aircraft control allocation" (CDC 2002), QCAT's `wls_alloc`.
//!
//! # The objective
//!
//! Over the free outputs F (failed ones are held and their effect moved into d), in
//! normalized commands u (see [`super::limits`]):
//!
//! min over lower ≤ u ≤ upper of ‖W_u(u − u_p)‖² + γ'·‖W_v(A_F·u − r)‖²,
//!
//! with r = d − disturbance, W_u = diag(√w_i) the effector weights (w_i per output, default 1),
//! W_v = diag(w_v,j) the DOF weights (default 1), u_p the preferred command (QCAT's `ud`,
//! default 0) and the box of position limits, tightened by rate limits. It is the
//! least-squares problem min ‖A_ls·u − b_ls‖ with A_ls = [√γ'·W_v·A_F; W_u] and
//! b_ls = [√γ'·W_v·r; W_u·u_p].
//!
//! γ' is the request's γ itself with [`GammaScaling::AsGiven`](super::GammaScaling::AsGiven)
//! (QCAT's objective exactly, B = A_F and commands normalized), or by default
//! ([`GammaScaling::Dimensionless`](super::GammaScaling::Dimensionless)) γ' = γ / (min_j w_v,j ·
//! σ_min(A_F·W_u⁻¹))²: the rows of A mix units (rad/s² and length/s²) and their scale varies by
//! orders of magnitude between vehicles, so a fixed γ would let effort compete with demand error on
//! a weak vehicle; scaled, the solution of an attainable demand whose commands stay inside the
//! limits differs from the weighted pseudo-inverse's by a relative Tikhonov bias of at most 1/γ
//! (1e-6 by default).
//!
//! # The iteration
//!
//! Each iteration solves the equality-constrained problem on the working set's free
//! outputs: with f of them it is a least-squares problem of m + f rows and f columns, which
//! the private `regularized_step` turns into the minimum-norm solution of an m × (m + f)
//! system and solves by a Householder QR of m columns (never the normal equations, whose
//! condition number would be squared), with no allocation in the loop. A step that leaves
//! the box is cut at the first bound it meets (ratio test), which joins the working set; no
//! command is ever clipped.
//!
//! # The termination test (the KKT conditions)
//!
//! With q = A_lsᵀ·(b_ls − A_ls·u) (minus half the gradient) and its normwise scale
//! s_i = ‖A_ls[:, i]‖·(‖b_ls‖ + ‖A_ls·u‖) (|q_i| ≤ s_i; computing q_i and the step that
//! produced u rounds q_i by a few ε·s_i), u is optimal when every free output has
//! |q_i| ≤ τ·s_i and every output at a bound a multiplier of the right sign: q_i ≥ −τ·s_i at
//! its upper bound, q_i ≤ τ·s_i at its lower one.
//!
//! After a full step (one the box did not cut), the solver steps again on the same working
//! set while that halves the free gradient g = max over free i of |q_i|/s_i
//! ([`WLS_REFINEMENT_GAIN`]): a refinement, until g ≤ [`WLS_KKT_RELATIVE`] (64·ε) or g stops
//! shrinking (the rounding floor of this problem's conditioning). Then
//! τ = max([`WLS_KKT_RELATIVE`], [`WLS_FLOOR_MARGIN`]·g): the bound of most negative
//! relative multiplier below −τ leaves the working set; when none does, the iteration stops,
//! with `converged: true` when g ≤ [`WLS_FREE_GRADIENT_LIMIT`]. The answer reports
//! max over i of the violation / s_i as `kkt_residual`; when the iteration limit comes first,
//! `converged` is false.

use super::allocator::SolverOutcome;
use super::limits::Setting;
use super::linear_algebra::{StepWorkspace, regularized_step};
use super::tolerances::{
    WLS_FLOOR_MARGIN, WLS_FREE_GRADIENT_LIMIT, WLS_KKT_RELATIVE, WLS_REFINEMENT_GAIN,
};
use super::{Allocation, AllocationError, Allocator, Method};
use crate::linalg::norm;
use crate::tolerances::SATURATION_SLACK;

/// Which bound holds an output in the working set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActiveBound {
    /// Not in the working set.
    Free,
    /// Held at its lower bound.
    Lower,
    /// Held at its upper bound.
    Upper,
}

/// A start for weighted least squares: normally the previous demand's final iterate.
#[derive(Debug, Clone, PartialEq)]
pub struct WlsWarmStart {
    /// u per output (values of failed outputs are ignored); projected onto the box and set to
    /// the bound of every active output before use.
    pub normalized: Vec<f64>,
    /// The working set, one entry per output (entries of failed outputs are ignored).
    pub active: Vec<ActiveBound>,
}

/// The stacked problem A_ls, b_ls of one call, column by column over the free outputs.
struct Stacked<'a> {
    m: usize,
    /// √γ'·W_v·A_F, m values per free output.
    demand_part: &'a [f64],
    /// diag(W_u) per free output.
    effort: &'a [f64],
    /// √γ'·W_v·r.
    b_demand: &'a [f64],
    /// W_u·u_p per free output.
    b_effort: &'a [f64],
}

impl Stacked<'_> {
    /// The relative KKT violation of `u` with working set `active` and the residual
    /// (`residual_demand`, `residual_effort`) = b_ls − A_ls·u: per output its violation / s_i,
    /// and the most negative relative multiplier of an output at a bound (with that output).
    fn kkt(
        &self,
        u: &[f64],
        active: &[ActiveBound],
        fixed: &[bool],
        residual_demand: &[f64],
        residual_effort: &[f64],
    ) -> Kkt {
        let m = self.m;
        // ‖b_ls‖ + ‖A_ls·u‖, the size of the residual's terms.
        let mut produced = vec![0.0; m];
        for (position, value) in u.iter().enumerate() {
            let column = &self.demand_part[position * m..(position + 1) * m];
            for (sum, g) in produced.iter_mut().zip(column) {
                *sum += g * value;
            }
        }
        let effort_produced: f64 = u
            .iter()
            .zip(self.effort)
            .map(|(value, e)| (e * value).powi(2))
            .sum();
        let sizes = (norm(self.b_demand).powi(2) + norm(self.b_effort).powi(2)).sqrt()
            + (norm(&produced).powi(2) + effort_produced).sqrt();
        let mut kkt = Kkt {
            free_violation: 0.0,
            bound_violation: 0.0,
            most_negative: None,
        };
        for (position, &bound) in active.iter().enumerate() {
            if fixed[position] {
                continue;
            }
            let column = &self.demand_part[position * m..(position + 1) * m];
            let effort = self.effort[position];
            let q: f64 = column
                .iter()
                .zip(residual_demand)
                .map(|(g, r)| g * r)
                .sum::<f64>()
                + effort * residual_effort[position];
            let scale = (norm(column).powi(2) + effort * effort).sqrt() * sizes;
            if scale == 0.0 {
                continue;
            }
            let relative = q / scale;
            match bound {
                ActiveBound::Free => {
                    kkt.free_violation = kkt.free_violation.max(relative.abs());
                }
                ActiveBound::Upper | ActiveBound::Lower => {
                    let multiplier = if bound == ActiveBound::Upper {
                        relative
                    } else {
                        -relative
                    };
                    kkt.bound_violation = kkt.bound_violation.max(-multiplier);
                    if kkt
                        .most_negative
                        .is_none_or(|(_, least)| multiplier < least)
                    {
                        kkt.most_negative = Some((position, multiplier));
                    }
                }
            }
        }
        kkt
    }
}

/// The KKT state of an iterate, relative to each gradient entry's scale.
struct Kkt {
    /// max |q_i| / s_i over the free outputs.
    free_violation: f64,
    /// max over outputs at a bound of the wrong-sign part of their multiplier / s_i.
    bound_violation: f64,
    /// The output at a bound with the least relative multiplier, and that multiplier.
    most_negative: Option<(usize, f64)>,
}

impl Kkt {
    fn residual(&self) -> f64 {
        self.free_violation.max(self.bound_violation)
    }
}

impl Allocator {
    /// Weighted least-squares allocation of `demand` within `setting` (its box, and its
    /// preferred command u_p). `warm_start` defaults to the clipped minimum-effort exact
    /// command u = clip(u_p + Kn_w·(r − A_F·u_p)) with the outputs it puts beyond a bound (by
    /// more than [`SATURATION_SLACK`]) in the working set at that bound: any admissible start
    /// with a consistent working set reaches the same optimum (the problem is strictly
    /// convex), and this one is near it. At most `options.wls_max_iterations` iterations; when
    /// they run out before the KKT conditions hold, the last iterate, always admissible, is
    /// answered with `converged: false`.
    pub fn wls(
        &self,
        demand: &[f64],
        setting: &Setting,
        warm_start: Option<&WlsWarmStart>,
    ) -> Result<Allocation, AllocationError> {
        self.check_setting(setting)?;
        let remaining = self.remaining_demand(demand)?;
        let n = self.effectiveness.outputs.len();
        let free = &self.free;
        let k = free.len();
        let m = remaining.len();
        if let Some(start) = warm_start
            && (start.normalized.len() != n
                || start.active.len() != n
                || start.normalized.iter().any(|u| !u.is_finite()))
        {
            return Err(AllocationError::BadStart { what: "warm start" });
        }
        let lower: Vec<f64> = free.iter().map(|&i| setting.limits.lower[i]).collect();
        let upper: Vec<f64> = free.iter().map(|&i| setting.limits.upper[i]).collect();
        // Outputs whose box is a point are fixed there: no multiplier sign applies.
        let fixed: Vec<bool> = lower.iter().zip(&upper).map(|(l, h)| l >= h).collect();

        // A_ls = [G; D] with G = √γ'·W_v·A_F (m × k, column by column) and D = diag(W_u)
        // on the free outputs; b_ls = [b_d; b_u].
        let root_gamma = self.wls_gamma_root;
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
            .map(|(&column, w)| w * setting.preferred[column])
            .collect();
        let stacked = Stacked {
            m,
            demand_part: &demand_part,
            effort: &effort,
            b_demand: &b_demand,
            b_effort: &b_effort,
        };

        let mut u = vec![0.0; k];
        let mut active = vec![ActiveBound::Free; k];
        let at_bound = |position: usize, bound: ActiveBound| match bound {
            ActiveBound::Free => None,
            ActiveBound::Lower => Some(lower[position]),
            ActiveBound::Upper => Some(upper[position]),
        };
        if let Some(start) = warm_start {
            for (position, &column) in free.iter().enumerate() {
                active[position] = start.active[column];
                u[position] = at_bound(position, active[position]).unwrap_or_else(|| {
                    start.normalized[column].clamp(lower[position], upper[position])
                });
            }
        } else {
            // Cold start: the clipped exact command, its outputs past a bound in the working set.
            let linear = self.linear_commands_about(&remaining, &setting.preferred);
            for (position, &value) in linear.iter().enumerate() {
                (u[position], active[position]) = if value > upper[position] + SATURATION_SLACK {
                    (upper[position], ActiveBound::Upper)
                } else if value < lower[position] - SATURATION_SLACK {
                    (lower[position], ActiveBound::Lower)
                } else {
                    (
                        value.clamp(lower[position], upper[position]),
                        ActiveBound::Free,
                    )
                };
            }
        }
        for position in 0..k {
            if fixed[position] {
                active[position] = ActiveBound::Lower;
                u[position] = lower[position];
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

        // Buffers of the loop, sized once.
        let mut working: Vec<usize> = Vec::with_capacity(k);
        let mut working_residual: Vec<f64> = Vec::with_capacity(k);
        let mut solved = vec![0.0; k];
        let mut step = vec![0.0; k];
        let mut workspace = StepWorkspace::default();

        let mut iterations = 0;
        let mut optimal = false;
        // The free gradient after the last full step on this working set (+∞ after a change).
        let mut previous_free_violation = f64::INFINITY;
        // The tolerance the final multipliers met.
        let mut precision = WLS_KKT_RELATIVE;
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
            // Ratio test: the largest fraction α ≤ 1 of the step that stays in the box; the
            // output that limits it (the first bound met) joins the working set at that bound.
            let mut fraction = 1.0;
            let mut blocking: Option<(usize, ActiveBound)> = None;
            for &position in &working {
                let p = step[position];
                let (bound, side) = if p > 0.0 {
                    (upper[position], ActiveBound::Upper)
                } else if p < 0.0 {
                    (lower[position], ActiveBound::Lower)
                } else {
                    continue;
                };
                let ratio = ((bound - u[position]) / p).max(0.0);
                if ratio < fraction {
                    fraction = ratio;
                    blocking = Some((position, side));
                }
            }
            for &position in &working {
                u[position] += fraction * step[position];
            }
            if let Some((position, side)) = blocking {
                active[position] = side;
                u[position] = at_bound(position, side).unwrap_or(u[position]);
            }
            update_residual(&u, &mut residual_demand, &mut residual_effort);
            if blocking.is_some() {
                previous_free_violation = f64::INFINITY;
                continue;
            }
            let kkt = stacked.kkt(&u, &active, &fixed, &residual_demand, &residual_effort);
            // Refine on the same working set while each step still halves the free
            // gradient; where it no longer does, that gradient is the precision this problem
            // allows, and the multipliers are judged against it.
            let refining = kkt.free_violation > WLS_KKT_RELATIVE
                && kkt.free_violation < WLS_REFINEMENT_GAIN * previous_free_violation;
            previous_free_violation = kkt.free_violation;
            if refining {
                continue;
            }
            let tolerance = WLS_KKT_RELATIVE.max(WLS_FLOOR_MARGIN * kkt.free_violation);
            match kkt.most_negative {
                Some((position, multiplier)) if multiplier < -tolerance => {
                    active[position] = ActiveBound::Free;
                    previous_free_violation = f64::INFINITY;
                }
                _ => {
                    optimal = kkt.free_violation <= WLS_FREE_GRADIENT_LIMIT;
                    precision = tolerance;
                    break;
                }
            }
        }
        let kkt = stacked
            .kkt(&u, &active, &fixed, &residual_demand, &residual_effort)
            .residual();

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
            setting,
            &u,
            SolverOutcome {
                iterations,
                converged: optimal && kkt <= precision,
                kkt_residual: Some(kkt),
                demand_scale: None,
                warm_start: Some(start),
            },
        )
    }
}
