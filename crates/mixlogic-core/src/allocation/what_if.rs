//! Failure what-if: every single-effector `off` failure (and, on request, every pair), with
//! what it does to the pseudo-inverse, sorted worst first.
//!
//! Only effectors with commands (a gimbal, throttle, surface or a stated output) are
//! enumerated: switching
//! off a fixed-thrust, fixed-nozzle engine changes no output. "Worst" orders by
//!
//! 1. rank, lowest first: a failure that leaves a DOF unreachable is worse than any that
//!    does not, and losing two is worse than losing one;
//! 2. the worst authority ratio, lowest first: min over DOFs of max_demand after the failure
//!    / max_demand of the intact vehicle (the per-axis linear limit it keeps), over the DOF
//!    signs the intact vehicle serves at all (no ratio is defined where its limit is 0);
//! 3. the condition number, highest first;
//! 4. enumeration order (effector order: engines, then surfaces), so the list is stable.

use super::allocator::reconfigure;
use super::failures::Failures;
use super::weights::Weights;
use crate::effectiveness::{Effectiveness, EffectorRef};
use crate::mixing::{Direction, MixingError, MixingOptions};
use std::cmp::Ordering;

/// What one failure case does.
#[derive(Debug, Clone, PartialEq)]
pub struct FailureCase {
    /// The failed effectors' names (one, or two for a pair).
    pub effectors: Vec<String>,
    /// Rank of A on the effectors left.
    pub rank: usize,
    /// σmax/σmin of A on the effectors left (scaled by the effector weights); `None` when
    /// σmin is 0 or fewer outputs than DOFs are left.
    pub condition_number: Option<f64>,
    /// Per DOF (canonical order) the linear limit of a positive demand after the failure
    /// (1/max_i |Kn_w[i, j]| for symmetric limits); `None` when rank-deficient (no Kmix
    /// exists).
    pub max_demand: Option<Vec<f64>>,
    /// Per DOF the linear limit of a negative demand; `None` when rank-deficient.
    pub max_demand_negative: Option<Vec<f64>>,
    /// max_demand / the intact vehicle's, per DOF, `None` for a DOF whose intact limit is 0
    /// (no ratio: the failure cannot take away what was not there); `None` as a whole when
    /// rank-deficient.
    pub max_demand_ratio: Option<Vec<Option<f64>>>,
    /// max_demand_negative / the intact vehicle's, per DOF, as `max_demand_ratio`.
    pub max_demand_negative_ratio: Option<Vec<Option<f64>>>,
    /// The smallest of both ratios over every DOF that has one (1 when none has), 0 when
    /// rank-deficient.
    pub worst_ratio: f64,
    /// An orthonormal basis of the directions no effector left reaches; empty at full rank.
    pub unreachable: Vec<Direction>,
    /// `unreachable` in words ([`Direction::describe`]: `roll`, `0.71 roll - 0.71 yaw`).
    pub unreachable_described: Vec<String>,
}

/// The intact vehicle's linear limits and every failure case, worst first.
#[derive(Debug, Clone, PartialEq)]
pub struct FailureWhatIf {
    /// Per DOF the intact vehicle's max_demand.
    pub intact_max_demand: Vec<f64>,
    /// Per DOF the intact vehicle's max_demand_negative.
    pub intact_max_demand_negative: Vec<f64>,
    /// Whether every output's limits are symmetric (then every negative limit equals the
    /// positive one).
    pub symmetric_limits: bool,
    pub cases: Vec<FailureCase>,
}

/// Enumerates the single (and with `pairs`, also the double) effector `off` failures of
/// `effectiveness` under `weights`, on top of `already_off`: the outputs out of the
/// allocation before any failure (those of engines at zero thrust), which the intact vehicle
/// lacks too and which are not enumerated. Fails with the intact vehicle's [`MixingError`]
/// when it is rank-deficient already.
pub fn failure_what_if(
    effectiveness: &Effectiveness,
    already_off: &Failures,
    weights: &Weights,
    options: &MixingOptions,
    pairs: bool,
) -> Result<FailureWhatIf, MixingError> {
    let intact = reconfigure(effectiveness, already_off, weights, options)?;
    let intact_max_demand = intact.diagnostics.max_demand;
    let intact_max_demand_negative = intact.diagnostics.max_demand_negative;
    let ratios = |after: &[f64], before: &[f64]| -> Vec<Option<f64>> {
        after
            .iter()
            .zip(before)
            .map(|(after, before)| (*before > 0.0).then(|| after / before))
            .collect()
    };
    // Effectors off already (an engine at zero thrust) cannot fail any further.
    let mut names: Vec<&str> = Vec::new();
    for (output, state) in effectiveness.outputs.iter().zip(already_off.states()) {
        if !state.is_failed() && !names.contains(&&*output.effector_name) {
            names.push(&output.effector_name);
        }
    }
    // Outputs are grouped by kind, not effector: order effectors as the vehicle lists them.
    names.sort_by_key(|name| {
        effectiveness
            .outputs
            .iter()
            .find(|output| &*output.effector_name == *name)
            .map(|output| match output.effector {
                EffectorRef::Engine(index) => (0, index),
                EffectorRef::Surface(index) => (1, index),
                EffectorRef::Given(index) => (2, index),
            })
    });
    let mut groups: Vec<Vec<&str>> = names.iter().map(|name| vec![*name]).collect();
    if pairs {
        for (index, first) in names.iter().enumerate() {
            for second in &names[index + 1..] {
                groups.push(vec![*first, *second]);
            }
        }
    }
    let mut cases = Vec::with_capacity(groups.len());
    for group in groups {
        let failures = already_off.and_off(effectiveness, &group);
        let effectors = group.iter().map(|name| name.to_string()).collect();
        let case = match reconfigure(effectiveness, &failures, weights, options) {
            Ok(reconfiguration) => {
                let diagnostics = reconfiguration.diagnostics;
                let ratio = ratios(&diagnostics.max_demand, &intact_max_demand);
                let negative_ratio = ratios(
                    &diagnostics.max_demand_negative,
                    &intact_max_demand_negative,
                );
                FailureCase {
                    effectors,
                    rank: diagnostics.rank.rank,
                    condition_number: Some(diagnostics.condition_number),
                    worst_ratio: ratio
                        .iter()
                        .chain(&negative_ratio)
                        .flatten()
                        .copied()
                        .reduce(f64::min)
                        .unwrap_or(1.0),
                    max_demand: Some(diagnostics.max_demand),
                    max_demand_negative: Some(diagnostics.max_demand_negative),
                    max_demand_ratio: Some(ratio),
                    max_demand_negative_ratio: Some(negative_ratio),
                    unreachable: Vec::new(),
                    unreachable_described: Vec::new(),
                }
            }
            Err(MixingError::RankDeficient {
                report,
                unreachable,
            }) => FailureCase {
                effectors,
                rank: report.rank,
                condition_number: report.condition_number,
                max_demand: None,
                max_demand_negative: None,
                max_demand_ratio: None,
                max_demand_negative_ratio: None,
                worst_ratio: 0.0,
                unreachable_described: unreachable.iter().map(Direction::describe).collect(),
                unreachable,
            },
            Err(other) => return Err(other),
        };
        cases.push(case);
    }
    cases.sort_by(worst_first);
    Ok(FailureWhatIf {
        intact_max_demand,
        intact_max_demand_negative,
        symmetric_limits: effectiveness
            .outputs
            .iter()
            .all(|output| output.bounds.is_symmetric()),
        cases,
    })
}

fn worst_first(a: &FailureCase, b: &FailureCase) -> Ordering {
    a.rank
        .cmp(&b.rank)
        .then(a.worst_ratio.total_cmp(&b.worst_ratio))
        .then_with(|| {
            let infinite = |case: &FailureCase| case.condition_number.unwrap_or(f64::INFINITY);
            infinite(b).total_cmp(&infinite(a))
        })
}
