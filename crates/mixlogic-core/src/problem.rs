//! A mixing request, checked, and everything computed for it: A (eq. 6.3 in docs/method.md), Kmix
//! (eq. 6.4 in docs/method.md) reconfigured for failures and weights, diagnostics and saturation
//! checks.

use crate::allocation::Reconfiguration;
use crate::allocation::allocator::reconfigure;
use crate::allocation::failures::{FailureSpec, Failures, OutputState};
use crate::allocation::weights::{Weights, WeightsSpec};
use crate::dof::{Dof, DofSet};
use crate::effectiveness::{Effectiveness, EffectorRef};
use crate::input_error::{Faults, FieldPath, InputError, InputErrors};
use crate::mixing::{Mixing, MixingError, MixingOptions};
use crate::plant::{GivenEffectiveness, GivenEffectivenessSpec, Plant};
use crate::saturation::SaturationCheck;
use crate::tolerances::{MAX_RANK_TOLERANCE, MIN_CONDITION_WARNING};
use crate::vehicle::{EngineSpec, Vehicle, VehicleSpec};

/// Numerical settings as requested, `None` meaning the default.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct OptionsSpec {
    /// Relative rank tolerance, in (0, 1).
    pub rank_tolerance: Option<f64>,
    /// Condition-number warning level, > 1.
    pub condition_warning: Option<f64>,
}

/// A mixing request as stated, not yet checked.
#[derive(Debug, Clone, PartialEq)]
pub struct ProblemSpec {
    pub name: Option<String>,
    pub title: Option<String>,
    /// The directions as listed by the caller (any order).
    pub dofs: Vec<Dof>,
    /// The vehicle; exactly one of it and `effectiveness` is given.
    pub vehicle: Option<VehicleSpec>,
    /// An effectiveness matrix stated directly, instead of a vehicle.
    pub effectiveness: Option<GivenEffectivenessSpec>,
    pub options: OptionsSpec,
    /// Demand vectors for saturation checks, each in the order of `dofs` as listed.
    pub demands: Vec<Vec<f64>>,
    /// Effector failures, in request order (empty: none).
    pub failures: Vec<FailureSpec>,
    /// Effector and DOF weights (empty: every weight 1).
    pub weights: WeightsSpec,
}

/// Checked effector failures and weights, resolved to the outputs of the problem's
/// effectiveness matrix: the pseudo-inverse is then reconfigured on the effectors left
/// (see [`allocation::allocator::Reconfiguration`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Adjustments {
    pub failures: Failures,
    pub weights: Weights,
}

/// A checked mixing request.
#[derive(Debug, Clone, PartialEq)]
pub struct MixingProblem {
    /// The matrix's short name (default `Kmix`).
    pub name: String,
    /// The matrix's title (default `Mixing Logic for <vehicle title>`).
    pub title: String,
    pub dofs: DofSet,
    /// The vehicle or the stated effectiveness matrix.
    pub plant: Plant,
    pub options: MixingOptions,
    /// Demand vectors, each reordered to the canonical DOF order.
    pub demands: Vec<Vec<f64>>,
    /// The failures and weights; `None` when the request gave neither (an empty list of failures
    /// and empty weights count as none), so that Kmix is the plain eq. 6.4 in docs/method.md.
    pub adjustments: Option<Adjustments>,
}

impl MixingProblem {
    /// Per output of `effectiveness` (this problem's), whether its engine is off (zero
    /// thrust); empty when no engine is off.
    pub fn outputs_off(&self, effectiveness: &Effectiveness) -> Vec<bool> {
        let off: Vec<bool> = engines_off(&self.plant, effectiveness).collect();
        if off.contains(&true) { off } else { Vec::new() }
    }

    /// Checks `spec` as the problem of a mixing matrix; faults carry paths from the
    /// request's root (`/vehicle/engines/2/thrust`). DOF weights are refused
    /// ([`unread_dof_weights`]): Kmix meets every demand exactly, so none is weighed.
    pub fn new(spec: ProblemSpec) -> Result<Self, InputErrors> {
        let unread = unread_dof_weights(&spec.weights.dof_weights);
        let problem = Self::reading_dof_weights(spec);
        let Some(refused) = unread.first() else {
            return problem;
        };
        // A refused setting is not also checked for its values.
        let mut faults: InputErrors = problem
            .err()
            .unwrap_or_default()
            .into_iter()
            .filter(|fault| !fault.path.segments().starts_with(refused.path.segments()))
            .collect();
        faults.extend(unread);
        Err(faults)
    }

    /// Checks `spec` as the problem of an allocation, whose `wls` and `redistributed`
    /// methods read its DOF weights.
    pub(crate) fn reading_dof_weights(spec: ProblemSpec) -> Result<Self, InputErrors> {
        let mut faults = Faults::default();
        let root = FieldPath::root();
        let dofs = faults.take(&root.clone().key("dofs"), DofSet::new(&spec.dofs));
        let vehicle_title = spec
            .vehicle
            .as_ref()
            .map(|vehicle| vehicle.title.clone())
            .unwrap_or_default();
        let engine_off = spec
            .vehicle
            .as_ref()
            .is_some_and(|vehicle| vehicle.engines.iter().any(EngineSpec::is_off));
        let vehicle = match (spec.vehicle, spec.effectiveness) {
            (Some(vehicle), None) => faults
                .take(&root.clone().key("vehicle"), Vehicle::new(vehicle))
                .map(Plant::Vehicle),
            (None, Some(given)) => dofs.and_then(|dofs| {
                faults
                    .take(
                        &root,
                        GivenEffectiveness::new(
                            given,
                            &spec.dofs,
                            dofs,
                            &root.clone().key("effectiveness"),
                        ),
                    )
                    .map(Plant::Given)
            }),
            (Some(_), Some(_)) => {
                faults.push(
                    root.clone().key("effectiveness"),
                    "is given with `vehicle`: give one of them",
                );
                None
            }
            (None, None) => {
                faults.push(
                    root.clone().key("vehicle"),
                    "is required, or `effectiveness` instead",
                );
                None
            }
        };
        let options = check_options(&mut faults, spec.options);
        let mut demands = Vec::with_capacity(spec.demands.len());
        if let Some(dofs) = dofs {
            for (index, demand) in spec.demands.iter().enumerate() {
                let at = root.clone().key("demands").index(index);
                if demand.len() != spec.dofs.len() {
                    faults.push(
                        at,
                        format!(
                            "has {} values; a demand has one per listed DOF ({})",
                            demand.len(),
                            spec.dofs.len()
                        ),
                    );
                    continue;
                }
                let finite = demand.iter().enumerate().fold(true, |ok, (k, value)| {
                    faults.finite(|| at.clone().index(k), *value) && ok
                });
                if finite {
                    let mut canonical = vec![0.0; dofs.len()];
                    for (listed, value) in spec.dofs.iter().zip(demand) {
                        if let Some(position) = dofs.position(*listed) {
                            canonical[position] = *value;
                        }
                    }
                    demands.push(canonical);
                }
            }
        }
        check_heading(&mut faults, spec.name.as_deref(), spec.title.as_deref());
        let name = spec.name.unwrap_or_else(|| "Kmix".to_string());
        let title = spec.title.unwrap_or_else(|| {
            if vehicle_title.trim().is_empty() {
                "Mixing Logic".to_string()
            } else {
                format!("Mixing Logic for {vehicle_title}")
            }
        });
        let adjusted = !spec.failures.is_empty()
            || !spec.weights.effector_weights.is_empty()
            || !spec.weights.dof_weights.is_empty()
            || engine_off;
        let adjustments = match (&dofs, &vehicle) {
            (Some(dofs), Some(plant)) if adjusted => {
                let effectiveness = plant.effectiveness(*dofs);
                let failures = faults
                    .take(&root, Failures::new(&effectiveness, &spec.failures))
                    .map(|failures| with_engines_off(failures, plant, &effectiveness));
                let weights = faults.take(&root, Weights::new(&effectiveness, &spec.weights));
                // Nothing failed or off and every weight 1 is the plain problem: same result,
                // same key.
                failures
                    .zip(weights)
                    .filter(|(failures, weights)| {
                        failures.states().iter().any(|state| state.is_failed())
                            || *weights != Weights::uniform(&effectiveness)
                    })
                    .map(|(failures, weights)| Adjustments { failures, weights })
            }
            _ => None,
        };
        match (dofs, vehicle) {
            (Some(dofs), Some(plant)) if faults.is_empty() => Ok(Self {
                name,
                title,
                dofs,
                plant,
                options,
                demands,
                adjustments,
            }),
            _ => faults.finish(|| unreachable!("faults were recorded for the missing parts")),
        }
    }
}

fn check_options(faults: &mut Faults, spec: OptionsSpec) -> MixingOptions {
    let at = || FieldPath::root().key("options");
    let mut options = MixingOptions::default();
    if let Some(tolerance) = spec.rank_tolerance
        && faults.open_range(
            || at().key("rank_tolerance"),
            tolerance,
            0.0,
            MAX_RANK_TOLERANCE,
        )
    {
        options.rank_tolerance = Some(tolerance);
    }
    if let Some(level) = spec.condition_warning
        && faults.finite(|| at().key("condition_warning"), level)
    {
        if level > MIN_CONDITION_WARNING {
            options.condition_warning = level;
        } else {
            faults.push(
                at().key("condition_warning"),
                format!("must be > {MIN_CONDITION_WARNING}, got {level}"),
            );
        }
    }
    options
}

/// `failures` with every output of an engine that is off (zero thrust) held off as well: its
/// rows stay in place as exact zeros and the others are solved without it (eq. 6.7 in
/// docs/method.md). An engine off is off whatever failure the request states for it.
fn with_engines_off(
    mut failures: Failures,
    plant: &Plant,
    effectiveness: &Effectiveness,
) -> Failures {
    for (state, off) in failures
        .states
        .iter_mut()
        .zip(engines_off(plant, effectiveness))
    {
        if off {
            *state = OutputState::Off;
        }
    }
    failures
}

/// Per output of `effectiveness`, whether its engine is off (zero thrust); never for a
/// stated effectiveness matrix.
fn engines_off<'a>(
    plant: &'a Plant,
    effectiveness: &'a Effectiveness,
) -> impl Iterator<Item = bool> + 'a {
    let vehicle = plant.vehicle();
    effectiveness
        .outputs
        .iter()
        .map(move |output| match (vehicle, output.effector) {
            (Some(vehicle), EffectorRef::Engine(index)) => vehicle.engine_is_off(index),
            _ => false,
        })
}

/// The pseudo-inverse reconfigured for failures and weights, with the weights.
#[derive(Debug, Clone)]
pub struct Reconfigured {
    pub reconfiguration: Reconfiguration,
    pub weights: Weights,
}

/// Everything computed for one flight condition. The matrix's name and title are the
/// request's ([`MixingProblem::name`], [`MixingProblem::title`]), not the report's: the same
/// flight condition asked under another name has the same report.
#[derive(Debug, Clone)]
pub struct MixingReport {
    /// Kmix and its diagnostics; with failures or weights, the reconfigured ones (the rows of
    /// failed outputs exactly 0).
    pub mixing: Mixing,
    /// The reconfiguration for the problem's failures and weights; `None` without them.
    /// Boxed: most results have none, and a cached result is half the size without its
    /// room.
    pub reconfiguration: Option<Box<Reconfigured>>,
    /// One check per requested demand, in request order.
    pub saturation: Vec<SaturationCheck>,
    /// Warnings about the vehicle and the matrix.
    pub warnings: Vec<String>,
    /// Per output, whether its engine is off at this flight condition (zero thrust): its
    /// rows are exact zeros. Empty when no engine is off.
    pub off: Vec<bool>,
}

/// Checks a request's own `name` and `title`, faults at `/name` and `/title`: no control
/// character, since both head the text formats.
fn check_heading(faults: &mut Faults, name: Option<&str>, title: Option<&str>) {
    for (member, text) in [("name", name), ("title", title)] {
        if let Some(text) = text {
            faults.plain_text(|| FieldPath::root().key(member), text);
        }
    }
}

/// The fault of DOF weights given where none is read, at `/options/dof_weights`: a DOF
/// weight weighs the demand error, and a mixing matrix (or an allocation by `pseudo_inverse`
/// or `direct`) leaves none to weigh or does not weigh it. Empty when none is given.
pub fn unread_dof_weights(dof_weights: &[(Dof, f64)]) -> InputErrors {
    if dof_weights.is_empty() {
        return Vec::new();
    }
    vec![InputError::new(
        FieldPath::root().key("options").key("dof_weights"),
        "is not read here: DOF weights weigh the demand error of an allocation that cannot \
         meet a demand exactly (`/v1/allocate` with `wls` or `redistributed`), and Kmix \
         meets every demand exactly (A·Kmix = I)",
    )]
}

/// The faults of a `name` and `title` stated once for many problems (a batch's), as
/// [`MixingProblem::new`] finds them in a request of its own: at `/name` and `/title`.
pub fn heading_faults(name: Option<&str>, title: Option<&str>) -> InputErrors {
    let mut faults = Faults::default();
    check_heading(&mut faults, name, title);
    faults.finish(|| ()).err().unwrap_or_default()
}

/// What one output of a report is at its flight condition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputStatus {
    /// Allocated.
    Active,
    /// Out of the allocation by a stated failure (off or stuck): its rows are 0.
    Failed,
    /// Its engine is off (thrust 0): its rows are 0.
    Off,
}

impl OutputStatus {
    /// `active`, `failed` or `off`.
    pub fn name(self) -> &'static str {
        match self {
            OutputStatus::Active => "active",
            OutputStatus::Failed => "failed",
            OutputStatus::Off => "off",
        }
    }
}

impl MixingReport {
    /// What output `index` (a row of the matrices) is: off with its engine, failed, or
    /// active.
    pub fn output_status(&self, index: usize) -> OutputStatus {
        if self.off.get(index).copied().unwrap_or(false) {
            return OutputStatus::Off;
        }
        // Not off: held by a stated failure, if held at all.
        let failed = self
            .reconfiguration
            .as_ref()
            .is_some_and(|reconfigured| reconfigured.reconfiguration.states[index].is_failed());
        if failed {
            OutputStatus::Failed
        } else {
            OutputStatus::Active
        }
    }
}

/// Computes the mixing logic of `problem`: A (eq. 6.3 in docs/method.md), Kmix (eq. 6.4 in
/// docs/method.md) reconfigured for its failures and weights, diagnostics and the saturation checks
/// of its demands.
pub fn compute(problem: &MixingProblem) -> Result<MixingReport, MixingError> {
    let effectiveness = problem.plant.effectiveness(problem.dofs);
    let (mixing, reconfiguration) = match &problem.adjustments {
        None => (crate::mixing::mix(effectiveness, &problem.options)?, None),
        Some(Adjustments { failures, weights }) => {
            let reconfiguration = reconfigure(&effectiveness, failures, weights, &problem.options)?;
            let mixing = Mixing {
                effectiveness,
                normalized: reconfiguration.normalized.clone(),
                matrix: reconfiguration.matrix.clone(),
                diagnostics: reconfiguration.diagnostics.clone(),
            };
            let reconfigured = Reconfigured {
                reconfiguration,
                weights: weights.clone(),
            };
            (mixing, Some(Box::new(reconfigured)))
        }
    };
    let base = reconfiguration
        .as_ref()
        .map(|reconfigured| reconfigured.reconfiguration.base_command());
    let saturation = problem
        .demands
        .iter()
        .map(|demand| match &base {
            None => mixing.saturation(demand),
            Some(base) => mixing.saturation_about(demand, base),
        })
        .collect();
    let engines = problem.plant.vehicle().map_or(&[][..], Vehicle::engines);
    let mut warnings: Vec<String> = engines
        .iter()
        .enumerate()
        .filter_map(|(index, engine)| {
            let number = index + 1;
            let name = &engine.name;
            if engine.is_off() {
                Some(format!(
                    "engine {number} `{name}` is off (thrust 0) at this flight condition: its rows are exact zeros and the other effectors are solved without it"
                ))
            } else if engine.gimbal.is_none() && engine.throttle_max_fraction.is_none() {
                Some(format!(
                    "engine {number} `{name}` has neither gimbal nor throttle: it produces no output"
                ))
            } else {
                None
            }
        })
        .collect();
    let off = if reconfiguration.is_some() {
        problem.outputs_off(&mixing.effectiveness)
    } else {
        Vec::new()
    };
    warnings.extend(mixing.warnings_except(&problem.options, &off));
    Ok(MixingReport {
        mixing,
        reconfiguration,
        saturation,
        warnings,
        off,
    })
}
