//! A checked allocation request and its answer: the domain entry point of constrained
//! allocation, so that callers (the HTTP service) hold no maths.

use super::attainable::{AttainableVolume, AxisAuthority};
use super::failures::Failures;
use super::limits::Setting;
use super::weights::Weights;
use super::what_if::{FailureWhatIf, failure_what_if};
use super::{Allocation, AllocationError, AllocationOptions, Allocator, GammaScaling, Method};
use crate::effectiveness::{Effectiveness, Output};
use crate::input_error::{Faults, FieldPath, InputError, InputErrors};
use crate::mixing::MixingError;
use crate::tolerances::SATURATION_SLACK;
use crate::{Adjustments, MixingProblem, ProblemSpec};

/// An allocation request as stated, not yet checked.
#[derive(Debug, Clone, PartialEq)]
pub struct AllocationSpec {
    /// The vehicle, directions, demands (in the order of `dofs` as listed), failures,
    /// weights and rank settings.
    pub problem: ProblemSpec,
    pub method: Method,
    /// γ of weighted least squares; `None`: the default.
    pub wls_gamma: Option<f64>,
    /// How γ is scaled; `None`: dimensionless.
    pub wls_gamma_scaling: Option<GammaScaling>,
    /// Most active-set iterations of weighted least squares; `None`: the default.
    pub wls_max_iterations: Option<u64>,
    /// Whether the attainable set is described and every demand gets the attainability
    /// verdict; `None`: yes.
    pub check_attainability: Option<bool>,
    /// The preferred command u_p per output, rad or fraction; `None`: 0.
    pub preferred: Option<Vec<f64>>,
    /// The commands before the first demand, per output, rad or fraction (with
    /// `rate_limits` and `dt`).
    pub previous: Option<Vec<f64>>,
    /// The largest change of each output per second, rad/s or fraction/s.
    pub rate_limits: Option<Vec<f64>>,
    /// The time between consecutive commands, s.
    pub dt: Option<f64>,
}

/// Checked rate limits, normalized.
#[derive(Debug, Clone, PartialEq)]
pub struct RateLimits {
    /// The commands before the first demand, per output, normalized.
    pub previous: Vec<f64>,
    /// rate·dt per output, normalized.
    pub step: Vec<f64>,
}

/// A checked allocation request.
#[derive(Debug, Clone, PartialEq)]
pub struct AllocationProblem {
    /// The vehicle, directions, demands (canonical order), failures and weights.
    pub problem: MixingProblem,
    pub method: Method,
    /// The allocation settings; `check_attainability` also decides whether the attainable
    /// accelerations are computed.
    pub options: AllocationOptions,
    /// u_p per output, normalized (0 by default).
    pub preferred: Vec<f64>,
    /// The rate limits; `None`: position limits only.
    pub rate_limits: Option<RateLimits>,
}

impl AllocationProblem {
    /// Checks `spec`; every fault of the problem and of the allocation settings is reported
    /// at once, located from the request's root.
    pub fn new(spec: AllocationSpec) -> Result<Self, InputErrors> {
        let unread = unread_settings(&spec).finish(|| ());
        let problem = MixingProblem::reading_dof_weights(spec.problem);
        let mixing_options = problem
            .as_ref()
            .map(|problem| problem.options)
            .unwrap_or_default();
        let options = AllocationOptions::new(
            mixing_options,
            spec.wls_gamma,
            spec.wls_gamma_scaling,
            spec.wls_max_iterations,
            spec.check_attainability,
        );
        let commands = problem.as_ref().ok().map(|problem| {
            let effectiveness = problem.plant.effectiveness(problem.dofs);
            check_commands(
                &effectiveness,
                spec.preferred.as_deref(),
                spec.previous.as_deref(),
                spec.rate_limits.as_deref(),
                spec.dt,
            )
        });
        match (problem, options, commands, unread) {
            (Ok(problem), Ok(options), Some(Ok((preferred, rate_limits))), Ok(())) => Ok(Self {
                problem,
                method: spec.method,
                options,
                preferred,
                rate_limits,
            }),
            (problem, options, commands, unread) => {
                let unread = unread.err().unwrap_or_default();
                // A setting refused as unread is not also checked for its value.
                let read = |fault: &InputError| {
                    !unread
                        .iter()
                        .any(|refused| fault.path.segments().starts_with(refused.path.segments()))
                };
                let others = [problem.err(), options.err(), commands.and_then(Result::err)];
                let mut faults: InputErrors = others
                    .into_iter()
                    .flatten()
                    .flatten()
                    .filter(read)
                    .collect();
                faults.extend(unread);
                Err(faults)
            }
        }
    }
}

/// Refuses a setting that `spec.method` does not read, rather than accepting and ignoring
/// it: the `wls_*` options are read by `wls` alone, `options.dof_weights` by `wls` and
/// `redistributed` (the others meet a demand exactly or scale it down along its direction,
/// weighing no error), and `u_preferred` by every method but `pseudo_inverse`, whose
/// commands are Kn·d clipped, with no rest point.
fn unread_settings(spec: &AllocationSpec) -> Faults {
    let mut faults = Faults::default();
    let method = spec.method;
    let options = FieldPath::root().key("options");
    if method != Method::Wls {
        for (name, given) in [
            ("wls_gamma", spec.wls_gamma.is_some()),
            ("wls_gamma_scaling", spec.wls_gamma_scaling.is_some()),
            ("wls_max_iterations", spec.wls_max_iterations.is_some()),
        ] {
            if given {
                faults.push(
                    options.clone().key(name),
                    format!(
                        "is a setting of `wls` alone; the method is `{}`",
                        method.name()
                    ),
                );
            }
        }
    }
    if matches!(method, Method::PseudoInverse | Method::Direct)
        && !spec.problem.weights.dof_weights.is_empty()
    {
        faults.push(
            options.clone().key("dof_weights"),
            format!(
                "is read by `wls` and `redistributed` alone, which weigh the demand error; \
                 the method is `{}`",
                method.name()
            ),
        );
    }
    if method == Method::PseudoInverse && spec.preferred.is_some() {
        faults.push(
            FieldPath::root().key("u_preferred"),
            "is not read by `pseudo_inverse` (Kn·d clipped, with no rest point); it is the rest \
             point of `redistributed`, `wls` and `direct`",
        );
    }
    faults
}

/// One normalized command per output from `values` (physical, one per output) at `at`,
/// each within its output's limits (by [`SATURATION_SLACK`]).
fn normalized_commands(
    faults: &mut Faults,
    at: FieldPath,
    effectiveness: &Effectiveness,
    values: &[f64],
) -> Option<Vec<f64>> {
    let outputs: &[Output] = &effectiveness.outputs;
    if values.len() != outputs.len() {
        faults.push(
            at,
            format!(
                "has {} values; it has one per output ({}, in the order of the answer's `outputs`)",
                values.len(),
                outputs.len()
            ),
        );
        return None;
    }
    let mut normalized = Vec::with_capacity(values.len());
    let mut ok = true;
    for (index, (value, output)) in values.iter().zip(outputs).enumerate() {
        let path = at.clone().index(index);
        if !faults.finite(|| path.clone(), *value) {
            ok = false;
            continue;
        }
        let u = value / output.max;
        let bounds = output.bounds;
        if u < bounds.lower - SATURATION_SLACK || u > bounds.upper + SATURATION_SLACK {
            faults.push(
                path,
                format!(
                    "must lie within the limits [{}, {}] {} of `{}`, got {value}",
                    output.min_command(),
                    output.max_command(),
                    output.kind.unit(),
                    output.label()
                ),
            );
            ok = false;
            continue;
        }
        normalized.push(u.clamp(bounds.lower, bounds.upper));
    }
    ok.then_some(normalized)
}

/// Checks the preferred command and the rate limits against the outputs; faults at
/// `u_preferred`, `previous`, `rate_limits` and `dt`.
fn check_commands(
    effectiveness: &Effectiveness,
    preferred: Option<&[f64]>,
    previous: Option<&[f64]>,
    rates: Option<&[f64]>,
    dt: Option<f64>,
) -> Result<(Vec<f64>, Option<RateLimits>), InputErrors> {
    let mut faults = Faults::default();
    let root = FieldPath::root();
    let n = effectiveness.outputs.len();
    let preferred = match preferred {
        None => Some(vec![0.0; n]),
        Some(values) => normalized_commands(
            &mut faults,
            root.clone().key("u_preferred"),
            effectiveness,
            values,
        ),
    };
    let rate_limits = match (previous, rates, dt) {
        (None, None, None) => None,
        (previous, rates, dt) => {
            let previous = match previous {
                None => {
                    faults.push(
                        root.clone().key("previous"),
                        "is required with `rate_limits` and `dt`: the commands the rates start from",
                    );
                    None
                }
                Some(values) => normalized_commands(
                    &mut faults,
                    root.clone().key("previous"),
                    effectiveness,
                    values,
                ),
            };
            let dt = match dt {
                None => {
                    faults.push(
                        root.clone().key("dt"),
                        "is required with `previous` and `rate_limits`: the time step, s",
                    );
                    None
                }
                Some(dt) => faults.positive(|| root.clone().key("dt"), dt).then_some(dt),
            };
            let rates = match rates {
                None => {
                    faults.push(
                        root.clone().key("rate_limits"),
                        "is required with `previous` and `dt`: the largest change per second of each output",
                    );
                    None
                }
                Some(values) if values.len() != n => {
                    faults.push(
                        root.clone().key("rate_limits"),
                        format!("has {} values; it has one per output ({n})", values.len()),
                    );
                    None
                }
                Some(values) => {
                    let ok = values.iter().enumerate().fold(true, |ok, (index, rate)| {
                        faults.positive(|| root.clone().key("rate_limits").index(index), *rate)
                            && ok
                    });
                    ok.then_some(values)
                }
            };
            match (previous, rates, dt) {
                (Some(previous), Some(rates), Some(dt)) => Some(RateLimits {
                    previous,
                    step: rates
                        .iter()
                        .zip(effectiveness.outputs.iter())
                        .map(|(rate, output)| rate * dt / output.max)
                        .collect(),
                }),
                _ => None,
            }
        }
    };
    faults.finish(|| (preferred.unwrap_or_default(), rate_limits))
}

/// The attainable accelerations of the free effectors.
#[derive(Debug, Clone, PartialEq)]
pub struct Attainable {
    /// Per DOF (canonical order) the attainable maximum, the linear limit and their ratio.
    pub axes: Vec<AxisAuthority>,
    /// For 2 or 3 DOFs, the area or volume of the attainable set and the pseudo-inverse's
    /// share of it.
    pub volume: Option<AttainableVolume>,
}

/// Everything computed for an allocation request.
#[derive(Debug, Clone)]
pub struct AllocationReport {
    pub method: Method,
    /// The prepared allocator: the effectiveness and the reconfigured pseudo-inverse.
    pub allocator: Allocator,
    /// One allocation per demand, in request order.
    pub allocations: Vec<Allocation>,
    /// `None` when the request opted out.
    pub attainable: Option<Attainable>,
    /// Per output, whether its engine is off (zero thrust): out of the allocation as a
    /// failure is, but marked apart. Empty when no engine is off.
    pub off: Vec<bool>,
}

/// Why an allocation request has no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AllocateError {
    /// The effectors left do not span the DOFs, or the decomposition failed.
    #[error(transparent)]
    Mixing(#[from] MixingError),
    /// A solver failed.
    #[error(transparent)]
    Allocation(#[from] AllocationError),
}

/// The failures and weights of `problem`: its own, or none and uniform.
fn adjustments(problem: &MixingProblem) -> (Effectiveness, Adjustments) {
    let effectiveness = problem.plant.effectiveness(problem.dofs);
    let adjustments = problem.adjustments.clone().unwrap_or_else(|| Adjustments {
        failures: Failures::none(&effectiveness),
        weights: Weights::uniform(&effectiveness),
    });
    (effectiveness, adjustments)
}

/// Allocates every demand of `problem` by its method, with the attainable accelerations
/// unless it opted out. Under rate limits the demands are consecutive frames dt apart: the
/// first starts from `previous`, each later one from the answer before it.
pub fn allocate(problem: &AllocationProblem) -> Result<AllocationReport, AllocateError> {
    let (effectiveness, Adjustments { failures, weights }) = adjustments(&problem.problem);
    let off = problem.problem.outputs_off(&effectiveness);
    let allocator = Allocator::new(effectiveness, &failures, &weights, &problem.options)?;
    let position = allocator.position_setting().limits.clone();
    let mut setting = Setting {
        preferred: problem.preferred.clone(),
        ..allocator.position_setting().clone()
    };
    let mut previous = problem
        .rate_limits
        .as_ref()
        .map(|rates| rates.previous.clone());
    let mut allocations = Vec::with_capacity(problem.problem.demands.len());
    for demand in &problem.problem.demands {
        if let (Some(rates), Some(previous)) = (&problem.rate_limits, &previous) {
            setting.limits = position.rate_limited(previous, &rates.step);
            setting.reference.clone_from(previous);
        }
        let allocation = allocator.allocate_in(problem.method, demand, &setting)?;
        if previous.is_some() {
            previous = Some(allocation.normalized.clone());
        }
        allocations.push(allocation);
    }
    let attainable = if problem.options.check_attainability {
        Some(Attainable {
            axes: allocator.attainable_maxima()?,
            volume: allocator.attainable_volume(),
        })
    } else {
        None
    };
    Ok(AllocationReport {
        method: problem.method,
        allocator,
        allocations,
        attainable,
        off,
    })
}

/// A failure what-if request as stated, not yet checked.
#[derive(Debug, Clone, PartialEq)]
pub struct WhatIfSpec {
    /// The vehicle, directions and weights.
    pub problem: ProblemSpec,
    /// Whether every pair of failures is enumerated too.
    pub pairs: bool,
}

/// A checked failure what-if request.
#[derive(Debug, Clone, PartialEq)]
pub struct WhatIfProblem {
    /// The vehicle, directions and weights (no demands, no failures).
    pub problem: MixingProblem,
    /// Whether every pair of failures is enumerated too.
    pub pairs: bool,
}

impl WhatIfProblem {
    /// Checks `spec`; faults are located from the request's root.
    pub fn new(spec: WhatIfSpec) -> Result<Self, InputErrors> {
        Ok(Self {
            problem: MixingProblem::new(spec.problem)?,
            pairs: spec.pairs,
        })
    }
}

/// Every single-effector failure of the vehicle (and every pair with `pairs`) under its
/// weights, worst first.
pub fn what_if(request: &WhatIfProblem) -> Result<FailureWhatIf, MixingError> {
    let problem = &request.problem;
    let (effectiveness, Adjustments { failures, weights }) = adjustments(problem);
    failure_what_if(
        &effectiveness,
        &failures,
        &weights,
        &problem.options,
        request.pairs,
    )
}
