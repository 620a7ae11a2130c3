//! The box an allocation stays in, and what else one allocation call may use: the preferred
//! command and the reference command.
//!
//! Everything is in normalized commands u = δ/δscale (see [`crate::effectiveness`]), one
//! value per output of the effectiveness matrix:
//!
//! - position limits: lower_i = δmin_i/δscale_i ≤ u_i ≤ δmax_i/δscale_i = upper_i;
//! - with rate limits ρ_i (δ per second) over a step Δt from the previous command u⁻:
//!   max(lower_i, u⁻_i − ρ_i·Δt/δscale_i) ≤ u_i ≤ min(upper_i, u⁻_i + ρ_i·Δt/δscale_i),
//!   which contains u⁻ (the previous command lies within its position limits);
//! - the preferred command u_p (QCAT's `ud`, default 0), the rest point of weighted least
//!   squares and of redistribution;
//! - the reference u₀ inside the box from which direct allocation and the attainability
//!   verdict measure: u⁻ under rate limits, 0 otherwise (0 lies within every position box).

use crate::effectiveness::Effectiveness;

/// Normalized lower and upper bounds per output, lower_i ≤ upper_i.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandLimits {
    pub(crate) lower: Vec<f64>,
    pub(crate) upper: Vec<f64>,
}

impl CommandLimits {
    /// The position limits of every output of `effectiveness`.
    pub fn position(effectiveness: &Effectiveness) -> Self {
        Self {
            lower: effectiveness
                .outputs
                .iter()
                .map(|output| output.bounds.lower)
                .collect(),
            upper: effectiveness
                .outputs
                .iter()
                .map(|output| output.bounds.upper)
                .collect(),
        }
    }

    /// These limits tightened to previous_i ± step_i (both normalized, one per output;
    /// each previous_i within these limits, each step_i > 0).
    pub fn rate_limited(&self, previous: &[f64], step: &[f64]) -> Self {
        Self {
            lower: self
                .lower
                .iter()
                .zip(previous.iter().zip(step))
                .map(|(low, (u, s))| low.max(u - s))
                .collect(),
            upper: self
                .upper
                .iter()
                .zip(previous.iter().zip(step))
                .map(|(high, (u, s))| high.min(u + s))
                .collect(),
        }
    }

    /// The lower bound of each output.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// The upper bound of each output.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }
}

/// What one allocation call works with beyond its demand, all normalized, one value per
/// output (entries of failed outputs are ignored: they hold their position).
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The box every free command stays in.
    pub limits: CommandLimits,
    /// The preferred command u_p.
    pub preferred: Vec<f64>,
    /// The reference u₀, within `limits`.
    pub reference: Vec<f64>,
}

impl Setting {
    /// Position limits, u_p = 0 and u₀ = 0.
    pub fn position(effectiveness: &Effectiveness) -> Self {
        let n = effectiveness.outputs.len();
        Self {
            limits: CommandLimits::position(effectiveness),
            preferred: vec![0.0; n],
            reference: vec![0.0; n],
        }
    }
}
