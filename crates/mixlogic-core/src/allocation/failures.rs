//! Effector failures: an effector switched `off` or `stuck` at a position.
//!
//! `off`: every output of the effector leaves the allocation and is held at 0 (the gimbal at
//! its mounting position, the throttle at nominal thrust, the surface at zero deflection).
//! The loss of an engine's nominal thrust itself is a change of the vehicle (its trim), not
//! of the allocation, and is not modelled here.
//!
//! `stuck`: every output of the effector leaves the allocation and is held at the stated
//! position; a position left out is held at 0. The positions map to normalized commands
//! u = position / limit:
//!
//! | field | effector | output | u |
//! | --- | --- | --- | --- |
//! | `pitch_deg` | double-gimbal engine | pitch gimbal δy | pitch_deg / max_pitch_deg |
//! | `yaw_deg` | double-gimbal engine | yaw gimbal δz | yaw_deg / max_yaw_deg |
//! | `deflection_deg` | single-gimbal engine | skewed gimbal δγ | deflection_deg / hypot(max_pitch_deg, max_yaw_deg) |
//! | `deflection_deg` | surface | δcs | deflection_deg / max_deflection_deg |
//! | `fraction` | throttling engine | throttle D_Th | fraction / max(|min_fraction|, max_fraction) |
//! | `command` | output of a stated matrix | the output | command / max(|min|, max) |
//!
//! Each u must lie within its output's bounds: an actuator cannot stick beyond its own
//! limits.

use crate::effectiveness::{Effectiveness, OutputKind};
use crate::input_error::{Faults, FieldPath, InputErrors};
use crate::tolerances::SATURATION_SLACK;

/// Where a stuck effector is held, each position `None` meaning 0.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StuckPositionSpec {
    /// Pitch deflection δy of a double gimbal, degrees.
    pub pitch_deg: Option<f64>,
    /// Yaw deflection δz of a double gimbal, degrees.
    pub yaw_deg: Option<f64>,
    /// Deflection of a single gimbal along its skewed axis, or of a surface, degrees.
    pub deflection_deg: Option<f64>,
    /// Throttle command D_Th, the thrust variation as a fraction of nominal thrust.
    pub fraction: Option<f64>,
    /// The command of an output of a stated effectiveness matrix, in its unit.
    pub command: Option<f64>,
}

/// How an effector failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FailureModeSpec {
    /// Removed from the allocation, held at 0.
    Off,
    /// Held at a position.
    Stuck(StuckPositionSpec),
}

/// One failure as a request states it.
#[derive(Debug, Clone, PartialEq)]
pub struct FailureSpec {
    /// The effector's name (engines and surfaces share one namespace).
    pub effector: String,
    pub mode: FailureModeSpec,
}

/// What allocation may do with one output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutputState {
    /// Allocated: any normalized command within its bounds.
    Free,
    /// Failed off: held at 0.
    Off,
    /// Failed stuck: held at this normalized command, within its bounds.
    Stuck { normalized: f64 },
}

impl OutputState {
    /// The held normalized command of a failed output; `None` for a free one.
    pub fn held(self) -> Option<f64> {
        match self {
            OutputState::Free => None,
            OutputState::Off => Some(0.0),
            OutputState::Stuck { normalized } => Some(normalized),
        }
    }

    /// Whether the output failed (off or stuck).
    pub fn is_failed(self) -> bool {
        self != OutputState::Free
    }
}

/// Whether output `index`, in `state`, failed: held by a stated failure rather than off with
/// its engine, which `off` marks per output (empty when no engine is off). An engine that is
/// off is held at 0 as a failed-off one is, but it is off, not failed.
pub fn failed_output(state: OutputState, off: &[bool], index: usize) -> bool {
    state.is_failed() && !off.get(index).copied().unwrap_or(false)
}

/// Checked failures, resolved to one state per output of an effectiveness matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Failures {
    /// One state per output, in output order.
    pub(crate) states: Vec<OutputState>,
    /// The failed effectors' names, in request order.
    pub(crate) effectors: Vec<String>,
}

impl Failures {
    /// No failure: every output free.
    pub fn none(effectiveness: &Effectiveness) -> Self {
        Self {
            states: vec![OutputState::Free; effectiveness.outputs.len()],
            effectors: Vec::new(),
        }
    }

    /// These failures and every output of each named effector off as well, for the what-if
    /// enumeration; names are taken as they are (they come from the outputs).
    pub(crate) fn and_off(&self, effectiveness: &Effectiveness, names: &[&str]) -> Self {
        let states = effectiveness
            .outputs
            .iter()
            .zip(&self.states)
            .map(|(output, state)| {
                if names.contains(&&*output.effector_name) {
                    OutputState::Off
                } else {
                    *state
                }
            })
            .collect();
        let mut effectors = self.effectors.clone();
        effectors.extend(names.iter().map(|name| name.to_string()));
        Self { states, effectors }
    }

    /// Checks `specs` against the outputs of `effectiveness`. Faults are located at
    /// `failures/INDEX/FIELD` (`failures/0/pitch_deg`): the effector must have commands (a
    /// gimbal, throttle or surface) and fail once; a stuck position must be finite, apply to
    /// the effector (see the module table) and lie within its limit.
    pub fn new(effectiveness: &Effectiveness, specs: &[FailureSpec]) -> Result<Self, InputErrors> {
        let mut faults = Faults::default();
        let mut failures = Self::none(effectiveness);
        for (index, spec) in specs.iter().enumerate() {
            let at = FieldPath::root().key("failures").index(index);
            let name = spec.effector.as_str();
            if failures.effectors.iter().any(|failed| failed == name) {
                faults.push(at.key("effector"), format!("`{name}` fails more than once"));
                continue;
            }
            let outputs: Vec<usize> = effectiveness
                .outputs
                .iter()
                .enumerate()
                .filter(|(_, output)| &*output.effector_name == name)
                .map(|(position, _)| position)
                .collect();
            if outputs.is_empty() {
                faults.push(
                    at.key("effector"),
                    format!("`{name}` is no effector with commands (gimbal, throttle or surface) of this vehicle"),
                );
                continue;
            }
            failures.effectors.push(name.to_string());
            match spec.mode {
                FailureModeSpec::Off => {
                    for position in outputs {
                        failures.states[position] = OutputState::Off;
                    }
                }
                FailureModeSpec::Stuck(stuck) => {
                    resolve_stuck(
                        &mut faults,
                        &at,
                        effectiveness,
                        &outputs,
                        stuck,
                        &mut failures.states,
                    );
                }
            }
        }
        faults.finish(|| failures)
    }

    /// One state per output, in output order.
    pub fn states(&self) -> &[OutputState] {
        &self.states
    }

    /// The failed effectors' names, in request order.
    pub fn effectors(&self) -> &[String] {
        &self.effectors
    }
}

/// The stuck position field that drives an output kind.
fn field_of(kind: OutputKind) -> &'static str {
    match kind {
        OutputKind::PitchGimbal => "pitch_deg",
        OutputKind::YawGimbal => "yaw_deg",
        OutputKind::SingleGimbal | OutputKind::Surface => "deflection_deg",
        OutputKind::Throttle => "fraction",
        OutputKind::Given => "command",
    }
}

fn resolve_stuck(
    faults: &mut Faults,
    at: &FieldPath,
    effectiveness: &Effectiveness,
    outputs: &[usize],
    stuck: StuckPositionSpec,
    states: &mut [OutputState],
) {
    let given = [
        ("pitch_deg", stuck.pitch_deg),
        ("yaw_deg", stuck.yaw_deg),
        ("deflection_deg", stuck.deflection_deg),
        ("fraction", stuck.fraction),
        ("command", stuck.command),
    ];
    let applicable: Vec<&str> = outputs
        .iter()
        .map(|&position| field_of(effectiveness.outputs[position].kind))
        .collect();
    for (field, value) in given {
        if value.is_some() && !applicable.contains(&field) {
            let name = &effectiveness.outputs[outputs[0]].effector_name;
            faults.push(
                at.clone().key(field),
                format!(
                    "does not apply to `{name}`, whose stuck position is given by {}",
                    applicable.join(", ")
                ),
            );
        }
    }
    for &position in outputs {
        let output = &effectiveness.outputs[position];
        let field = field_of(output.kind);
        let value = given
            .iter()
            .find(|(name, _)| *name == field)
            .and_then(|(_, value)| *value)
            .unwrap_or(0.0);
        let path = at.clone().key(field);
        if !faults.finite(|| path.clone(), value) {
            continue;
        }
        let in_degrees = !matches!(output.kind, OutputKind::Throttle | OutputKind::Given);
        let limits = output.limits;
        let (lower, upper, unit) = if in_degrees {
            (
                degrees_of(limits.min.to_degrees()),
                degrees_of(limits.max.to_degrees()),
                "°",
            )
        } else {
            (limits.min, limits.max, "")
        };
        let normalized = if in_degrees {
            value.to_radians() / output.max
        } else {
            value / output.max
        };
        let bounds = output.bounds;
        // The slack lets a position stated exactly at the limit survive the degree–radian
        // round trip.
        if normalized < bounds.lower - SATURATION_SLACK
            || normalized > bounds.upper + SATURATION_SLACK
        {
            faults.push(
                path,
                format!(
                    "must be within the limits [{lower}{unit}, {upper}{unit}] of `{}`, got {value}",
                    output.label()
                ),
            );
            continue;
        }
        states[position] = OutputState::Stuck {
            normalized: normalized.clamp(bounds.lower, bounds.upper),
        };
    }
}

/// A limit stated in degrees, as read back from radians: rounded to 15 significant digits,
/// which the round trip through radians can leave wrong in the last of 17 (6° reads back
/// as 6.000000000000001°), so that a message names the limit the vehicle states.
fn degrees_of(round_trip: f64) -> f64 {
    format!("{round_trip:.14e}").parse().unwrap_or(round_trip)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dof::{Dof, DofSet};
    use crate::effectiveness::{EffectorRef, Output};
    use faer::Mat;

    fn output(kind: OutputKind, effector: &str, max: f64) -> Output {
        Output {
            kind,
            effector: EffectorRef::Engine(0),
            effector_name: effector.into(),
            max,
            bounds: crate::effectiveness::Bounds::SYMMETRIC,
            limits: crate::effectiveness::CommandLimits::symmetric(max),
            unit: None,
        }
    }

    fn booster() -> Effectiveness {
        Effectiveness {
            dofs: DofSet::new(&[Dof::Pitch]).unwrap(),
            outputs: vec![
                output(OutputKind::PitchGimbal, "Booster", 6f64.to_radians()),
                output(OutputKind::YawGimbal, "Booster", 6f64.to_radians()),
                output(OutputKind::Throttle, "Booster", 0.375),
            ]
            .into(),
            matrix: Mat::from_fn(1, 3, |_, column| column as f64 + 1.0),
        }
    }

    #[test]
    fn stuck_positions_map_to_normalized_commands() {
        let stuck = FailureSpec {
            effector: "Booster".to_string(),
            mode: FailureModeSpec::Stuck(StuckPositionSpec {
                pitch_deg: Some(-6.0),
                fraction: Some(0.1875),
                ..StuckPositionSpec::default()
            }),
        };
        let failures = Failures::new(&booster(), &[stuck]).unwrap();
        let held: Vec<f64> = failures
            .states()
            .iter()
            .map(|state| state.held().unwrap())
            .collect();
        // Pitch at its limit, yaw left out (held at 0), throttle at half its range.
        assert!((held[0] + 1.0).abs() < 1e-15, "{held:?}");
        assert!(held[1].abs() < 1e-15, "{held:?}");
        assert!((held[2] - 0.5).abs() < 1e-15, "{held:?}");
    }

    /// A position past a limit is refused with the limits as the vehicle states them:
    /// degrees for a gimbal (6°, not the 6.000000000000001° of the round trip through
    /// radians), a fraction for a throttle.
    #[test]
    fn a_position_past_a_limit_names_the_stated_limits() {
        let stuck = FailureSpec {
            effector: "Booster".to_string(),
            mode: FailureModeSpec::Stuck(StuckPositionSpec {
                pitch_deg: Some(7.0),
                fraction: Some(0.5),
                ..StuckPositionSpec::default()
            }),
        };
        let faults = Failures::new(&booster(), &[stuck]).unwrap_err();
        let messages: Vec<String> = faults
            .iter()
            .map(|fault| format!("{}: {}", fault.path, fault.message))
            .collect();
        assert_eq!(
            messages,
            [
                "/failures/0/pitch_deg: must be within the limits [-6°, 6°] of `Dy(engine): 1 Pitch Deflection`, got 7",
                "/failures/0/fraction: must be within the limits [-0.375, 0.375] of `Delta(throttle) of Engine No: 1`, got 0.5",
            ]
        );
    }

    #[test]
    fn off_holds_every_output_at_zero() {
        let off = FailureSpec {
            effector: "Booster".to_string(),
            mode: FailureModeSpec::Off,
        };
        let failures = Failures::new(&booster(), &[off]).unwrap();
        assert!(
            failures
                .states()
                .iter()
                .all(|state| *state == OutputState::Off)
        );
        assert_eq!(failures.effectors(), ["Booster".to_string()]);
    }
}
