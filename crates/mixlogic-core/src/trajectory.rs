//! Mixing logic along a trajectory: continuity between consecutive points and a summary over
//! the whole schedule.
//!
//! An efficient mixing logic is time-varying (Flixan's chapter 7 says as much before its
//! section 7.1): authority changes with dynamic pressure, thrust, mass, CG and inertia. These
//! checks show an engineer where a gain schedule needs denser points (Kmix jumps or a
//! dominant gain changes sign between two points, or one effector's gains change abruptly)
//! and where authority is lost (the rank drops, the conditioning crosses the warning level).

use super::MixingReport;
use super::dof::{Dof, DofSet};
use super::effectiveness::{CommandLimits, EffectorRef, Output, OutputKind};
use super::input_error::{Faults, FieldPath, InputErrors};
use super::tolerances::{
    DEFAULT_DOMINANT_GAIN_FRACTION, DEFAULT_JUMP_RELATIVE_CHANGE, MAX_DOMINANT_GAIN_FRACTION,
    SIGNIFICANT_ROW_FRACTION,
};
use std::sync::Arc;

/// Thresholds of the continuity checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuityOptions {
    /// A relative change ‖K₂ − K₁‖_F / ‖K₁‖_F above this is a jump.
    pub jump_relative_change: f64,
    /// An entry is dominant when |K[i, j]| ≥ this · max_i |K[i, j]| in its column; a sign
    /// change of an entry dominant at both points is flagged.
    pub dominant_gain_fraction: f64,
    /// The condition-number warning level whose crossing is flagged.
    pub condition_warning: f64,
}

/// Continuity thresholds as a request states them, `None` meaning the default.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContinuitySpec {
    /// See [`ContinuityOptions::jump_relative_change`]; > 0.
    pub jump_relative_change: Option<f64>,
    /// See [`ContinuityOptions::dominant_gain_fraction`]; in (0, 1].
    pub dominant_gain_fraction: Option<f64>,
    /// The mixing's condition-number warning level (checked with the mixing options).
    pub condition_warning: Option<f64>,
}

impl ContinuityOptions {
    /// Checks `spec` and applies the defaults; faults are located at
    /// `continuity/jump_relative_change` and `continuity/dominant_gain_fraction`.
    pub fn new(spec: ContinuitySpec) -> Result<Self, InputErrors> {
        let mut faults = Faults::default();
        let at = FieldPath::root().key("continuity");
        let mut options = Self::default();
        if let Some(value) = spec.jump_relative_change
            && faults.positive(|| at.clone().key("jump_relative_change"), value)
        {
            options.jump_relative_change = value;
        }
        if let Some(value) = spec.dominant_gain_fraction
            && faults.finite(|| at.clone().key("dominant_gain_fraction"), value)
        {
            if value > 0.0 && value <= MAX_DOMINANT_GAIN_FRACTION {
                options.dominant_gain_fraction = value;
            } else {
                faults.push(
                    at.key("dominant_gain_fraction"),
                    format!("must be in (0, {MAX_DOMINANT_GAIN_FRACTION}], got {value}"),
                );
            }
        }
        if let Some(level) = spec.condition_warning {
            options.condition_warning = level;
        }
        faults.finish(|| options)
    }
}

impl Default for ContinuityOptions {
    fn default() -> Self {
        Self {
            jump_relative_change: DEFAULT_JUMP_RELATIVE_CHANGE,
            dominant_gain_fraction: DEFAULT_DOMINANT_GAIN_FRACTION,
            condition_warning: super::tolerances::DEFAULT_CONDITION_WARNING,
        }
    }
}

/// What the continuity checks need of one point.
#[derive(Debug, Clone, PartialEq)]
pub enum PointState {
    /// A full-rank mixing.
    Mixed {
        /// The output rows, shared with the result (the points of a trajectory mostly hold
        /// one list): two points' rows correspond when each is the same output (effector
        /// and kind) of an effector of the same name. Each carries its limits [δmin, δmax]
        /// as stated (rad or fraction): Kmix rows divided by δscale = max(|δmin|, |δmax|)
        /// are Kn rows, shares of the limit, comparable across kinds.
        outputs: Arc<[Output]>,
        /// Per output row, whether its engine is off (zero thrust); empty when none is.
        off: Vec<bool>,
        /// Kmix, row-major, outputs × DOFs: row i is `matrix[i * n..(i + 1) * n]` for n
        /// DOFs.
        matrix: Vec<f64>,
        condition_number: f64,
        /// Per DOF, the demand served before the first saturation.
        max_demand: Vec<f64>,
        rank: usize,
    },
    /// Rank deficient: no matrix, but a rank.
    RankDeficient { rank: usize },
    /// The point's request was refused; it takes no part in the checks.
    Invalid,
}

impl PointState {
    /// The state of a full-rank mixing `report`.
    pub fn of(report: &MixingReport) -> Self {
        let mixing = &report.mixing;
        let matrix = &mixing.matrix;
        PointState::Mixed {
            outputs: Arc::clone(&mixing.effectiveness.outputs),
            off: report.off.clone(),
            matrix: {
                let mut rows = Vec::with_capacity(matrix.nrows() * matrix.ncols());
                for i in 0..matrix.nrows() {
                    rows.extend((0..matrix.ncols()).map(|j| matrix[(i, j)]));
                }
                rows
            },
            condition_number: mixing.diagnostics.condition_number,
            max_demand: mixing.diagnostics.max_demand.clone(),
            rank: mixing.diagnostics.rank.rank,
        }
    }

    fn rank(&self) -> Option<usize> {
        match self {
            PointState::Mixed { rank, .. } | PointState::RankDeficient { rank } => Some(*rank),
            PointState::Invalid => None,
        }
    }
}

/// One reason to look at the schedule between two points.
#[derive(Debug, Clone, PartialEq)]
pub enum ContinuityFlag {
    /// ‖K₂ − K₁‖_F / ‖K₁‖_F exceeded the jump threshold.
    Jump { relative_change: f64 },
    /// One output's gains (its row of Kmix) changed by more than the jump threshold relative
    /// to the larger of its two norms, on a row that is significant at either point: an
    /// effector gained or lost authority abruptly (an engine cut off) even when the others
    /// absorb it and the matrix as a whole changes little.
    OutputJump { output: usize, relative_change: f64 },
    /// A gain dominant at both points changed sign: output row `output`, DOF `dof`.
    SignChange {
        output: usize,
        dof: Dof,
        before: f64,
        after: f64,
    },
    /// The rank fell (authority in some direction was lost).
    RankDrop { before: usize, after: usize },
    /// The rank rose back.
    RankRecovered { before: usize, after: usize },
    /// The condition number crossed the warning level, upward or downward.
    ConditionCrossed { level: f64, before: f64, after: f64 },
    /// The effectors changed: some appeared, disappeared or changed their outputs (a patch
    /// replaced the engines; the matrices are then not compared), or an engine went off
    /// (its thrust fell to 0) or came back on (the rows stay, so the matrices are still
    /// compared). Each list names effectors in output order; at least one is not empty.
    OutputsChanged(Box<OutputsChange>),
}

/// Which effectors changed between two points, by name.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OutputsChange {
    /// Effectors with outputs after but not before.
    pub appeared: Vec<Arc<str>>,
    /// Effectors with outputs before but not after.
    pub disappeared: Vec<Arc<str>>,
    /// Effectors at both points whose outputs differ (another gimbal, a throttle added, a
    /// new position in the vehicle's lists).
    pub changed: Vec<Arc<str>>,
    /// Engines on before and off after.
    pub went_off: Vec<Arc<str>>,
    /// Engines off before and on after.
    pub went_on: Vec<Arc<str>>,
    /// Effectors at both points with the same outputs whose limits differ.
    pub relimited: Vec<Arc<str>>,
}

impl OutputsChange {
    fn is_empty(&self) -> bool {
        let Self {
            appeared,
            disappeared,
            changed,
            went_off,
            went_on,
            relimited,
        } = self;
        [appeared, disappeared, changed, went_off, went_on, relimited]
            .iter()
            .all(|names| names.is_empty())
    }
}

/// The identity of an output row: its effector and what it drives.
type Identity = (EffectorRef, OutputKind);

/// One effector of a mixed point: its name, its outputs' identities and limits, and whether
/// it is off.
struct Effector<'a> {
    name: &'a Arc<str>,
    outputs: Vec<Identity>,
    limits: Vec<CommandLimits>,
    off: bool,
}

/// The rows of a mixed point: its outputs and their off flags (empty when none).
#[derive(Clone, Copy)]
struct Rows<'a> {
    outputs: &'a [Output],
    off: &'a [bool],
}

/// The effectors of a mixed point in output order, each once.
fn effectors_of(rows: Rows<'_>) -> Vec<Effector<'_>> {
    let mut listed: Vec<Effector<'_>> = Vec::new();
    for (row, output) in rows.outputs.iter().enumerate() {
        let off = rows.off.get(row).copied().unwrap_or(false);
        let (name, identity) = (&output.effector_name, identity_of(output));
        match listed.iter_mut().find(|effector| effector.name == name) {
            Some(effector) => {
                effector.outputs.push(identity);
                effector.limits.push(output.limits);
            }
            None => listed.push(Effector {
                name,
                outputs: vec![identity],
                limits: vec![output.limits],
                off,
            }),
        }
    }
    listed
}

fn identity_of(output: &Output) -> Identity {
    (output.effector, output.kind)
}

/// Whether the rows of two points correspond one to one: row for row the same output of an
/// effector of the same name (a patch that renames an engine, or swaps two in the
/// vehicle's list, keeps the pairs of index and kind but moves the rows to other effectors).
fn same_rows(before: &[Output], after: &[Output]) -> bool {
    before.len() == after.len()
        && before
            .iter()
            .zip(after)
            .all(|(a, b)| identity_of(a) == identity_of(b) && a.effector_name == b.effector_name)
}

/// Whether two points state the same limits, row for row.
fn same_limits(before: &[Output], after: &[Output]) -> bool {
    before.len() == after.len() && before.iter().zip(after).all(|(a, b)| a.limits == b.limits)
}

/// What changed in the effectors of two mixed points.
fn outputs_change(before: Rows<'_>, after: Rows<'_>) -> OutputsChange {
    let before = effectors_of(before);
    let after = effectors_of(after);
    let mut change = OutputsChange::default();
    for effector in &after {
        let name = Arc::clone(effector.name);
        match before.iter().find(|known| known.name == effector.name) {
            None => change.appeared.push(name),
            Some(known) => {
                if known.outputs != effector.outputs {
                    change.changed.push(Arc::clone(&name));
                } else if known.limits != effector.limits {
                    change.relimited.push(Arc::clone(&name));
                }
                match (known.off, effector.off) {
                    (false, true) => change.went_off.push(name),
                    (true, false) => change.went_on.push(name),
                    _ => {}
                }
            }
        }
    }
    for known in &before {
        if !after.iter().any(|effector| effector.name == known.name) {
            change.disappeared.push(Arc::clone(known.name));
        }
    }
    change
}

/// The continuity of a point with its predecessor.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Continuity {
    /// ‖K₂ − K₁‖_F / ‖K₁‖_F when both points have comparable matrices.
    pub relative_change: Option<f64>,
    pub flags: Vec<ContinuityFlag>,
}

/// Checks `current` against `previous` (over the same DOFs `dofs`).
pub fn continuity(
    previous: &PointState,
    current: &PointState,
    dofs: DofSet,
    options: &ContinuityOptions,
) -> Continuity {
    let mut result = Continuity::default();
    if let (Some(before), Some(after)) = (previous.rank(), current.rank()) {
        if after < before {
            result
                .flags
                .push(ContinuityFlag::RankDrop { before, after });
        } else if after > before {
            result
                .flags
                .push(ContinuityFlag::RankRecovered { before, after });
        }
    }
    let (
        PointState::Mixed {
            outputs: outputs_before,
            off: off_before,
            matrix: before,
            condition_number: condition_before,
            ..
        },
        PointState::Mixed {
            outputs: outputs_after,
            off: off_after,
            matrix: after,
            condition_number: condition_after,
            ..
        },
    ) = (previous, current)
    else {
        return result;
    };
    let level = options.condition_warning;
    if (*condition_before <= level) != (*condition_after <= level) {
        result.flags.push(ContinuityFlag::ConditionCrossed {
            level,
            before: *condition_before,
            after: *condition_after,
        });
    }
    // One list of outputs (the usual case along a trajectory) has the same rows and limits.
    let shared = Arc::ptr_eq(outputs_before, outputs_after);
    let comparable = shared || same_rows(outputs_before, outputs_after);
    let relimited = !shared && !same_limits(outputs_before, outputs_after);
    if !comparable || off_before != off_after || relimited {
        let change = outputs_change(
            Rows {
                outputs: outputs_before,
                off: off_before,
            },
            Rows {
                outputs: outputs_after,
                off: off_after,
            },
        );
        if !change.is_empty() {
            result
                .flags
                .push(ContinuityFlag::OutputsChanged(Box::new(change)));
        }
    }
    if !comparable {
        return result;
    }
    let columns = dofs.len();
    // One pass over the rows: the squared norms of the matrix before and of the difference
    // (summed in row-major order), and per row its norm before and after and its change.
    let (mut reference_squared, mut difference_squared) = (0.0, 0.0);
    let mut row_norms = Vec::with_capacity(outputs_before.len());
    let mut peak_before = [0.0f64; Dof::ALL.len()];
    let mut peak_after = [0.0f64; Dof::ALL.len()];
    for (row_before, row_after) in before
        .chunks_exact(columns)
        .zip(after.chunks_exact(columns))
    {
        let (mut norm_before, mut norm_after, mut change) = (0.0f64, 0.0f64, 0.0f64);
        for (j, (&x, &y)) in row_before.iter().zip(row_after).enumerate() {
            reference_squared += x * x;
            difference_squared += (y - x) * (y - x);
            norm_before += x * x;
            norm_after += y * y;
            change += (y - x) * (y - x);
            peak_before[j] = peak_before[j].max(x.abs());
            peak_after[j] = peak_after[j].max(y.abs());
        }
        row_norms.push((norm_before.sqrt(), norm_after.sqrt(), change.sqrt()));
    }
    let reference = f64::sqrt(reference_squared);
    let relative_change = if reference > 0.0 {
        f64::sqrt(difference_squared) / reference
    } else {
        f64::INFINITY
    };
    result.relative_change = Some(relative_change);
    if relative_change > options.jump_relative_change {
        result.flags.push(ContinuityFlag::Jump { relative_change });
    }
    // Significance is judged on Kn rows (Kmix rows over their limits): a throttle row in
    // fractions and a gimbal row in radians are not comparable, their shares of a limit are.
    let scales = outputs_before
        .iter()
        .map(|output| output.limits.min.abs().max(output.limits.max.abs()));
    let (largest_before, largest_after) = row_norms.iter().zip(scales.clone()).fold(
        (0.0f64, 0.0f64),
        |(largest_before, largest_after), ((norm_before, norm_after, _), limit)| {
            (
                largest_before.max(norm_before / limit),
                largest_after.max(norm_after / limit),
            )
        },
    );
    for (i, (&(norm_before, norm_after, change), limit)) in row_norms.iter().zip(scales).enumerate()
    {
        let significant = norm_before / limit >= SIGNIFICANT_ROW_FRACTION * largest_before
            || norm_after / limit >= SIGNIFICANT_ROW_FRACTION * largest_after;
        let scale = norm_before.max(norm_after);
        if significant && scale > 0.0 && change / scale > options.jump_relative_change {
            result.flags.push(ContinuityFlag::OutputJump {
                output: i,
                relative_change: change / scale,
            });
        }
    }
    for (j, dof) in dofs.iter().enumerate() {
        let rows = before
            .chunks_exact(columns)
            .zip(after.chunks_exact(columns));
        for (i, (row_before, row_after)) in rows.enumerate() {
            let (x, y) = (row_before[j], row_after[j]);
            let dominant = x.abs() >= options.dominant_gain_fraction * peak_before[j]
                && y.abs() >= options.dominant_gain_fraction * peak_after[j];
            if dominant && x * y < 0.0 {
                result.flags.push(ContinuityFlag::SignChange {
                    output: i,
                    dof,
                    before: x,
                    after: y,
                });
            }
        }
    }
    result
}

/// The smallest per-DOF saturation limit over a trajectory and where it occurs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeastAuthority {
    pub dof: Dof,
    /// min over the points of the largest demand served before the first saturation.
    pub max_demand: f64,
    /// The time of that point.
    pub t: f64,
}

/// Figures over a whole trajectory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrajectorySummary {
    pub points: usize,
    /// Points with a full-rank matrix.
    pub mixed: usize,
    /// Points that were rank deficient.
    pub rank_deficient: usize,
    /// Points whose request was refused.
    pub invalid: usize,
    /// Per DOF (canonical order), over the mixed points.
    pub least_authority: Vec<LeastAuthority>,
    /// The largest condition number over the mixed points and its time.
    pub worst_condition: Option<(f64, f64)>,
    /// How many points carry at least one continuity flag.
    pub flagged_points: usize,
    /// How many points carry each kind of flag (a point with two of a kind counts once).
    pub flag_counts: FlagCounts,
}

/// Points flagged per kind of continuity flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FlagCounts {
    pub jump: usize,
    pub output_jump: usize,
    pub sign_change: usize,
    pub rank_drop: usize,
    pub rank_recovered: usize,
    pub condition_crossed: usize,
    pub outputs_changed: usize,
}

impl FlagCounts {
    /// Adds the counts of `other`.
    fn add_counts(&mut self, other: &FlagCounts) {
        let FlagCounts {
            jump,
            output_jump,
            sign_change,
            rank_drop,
            rank_recovered,
            condition_crossed,
            outputs_changed,
        } = *other;
        self.jump += jump;
        self.output_jump += output_jump;
        self.sign_change += sign_change;
        self.rank_drop += rank_drop;
        self.rank_recovered += rank_recovered;
        self.condition_crossed += condition_crossed;
        self.outputs_changed += outputs_changed;
    }

    /// Counts the point whose flags are `flags`, once per kind.
    fn add(&mut self, flags: &[ContinuityFlag]) {
        let has = |kind: fn(&ContinuityFlag) -> bool| usize::from(flags.iter().any(kind));
        self.add_counts(&FlagCounts {
            jump: has(|flag| matches!(flag, ContinuityFlag::Jump { .. })),
            output_jump: has(|flag| matches!(flag, ContinuityFlag::OutputJump { .. })),
            sign_change: has(|flag| matches!(flag, ContinuityFlag::SignChange { .. })),
            rank_drop: has(|flag| matches!(flag, ContinuityFlag::RankDrop { .. })),
            rank_recovered: has(|flag| matches!(flag, ContinuityFlag::RankRecovered { .. })),
            condition_crossed: has(|flag| matches!(flag, ContinuityFlag::ConditionCrossed { .. })),
            outputs_changed: has(|flag| matches!(flag, ContinuityFlag::OutputsChanged(_))),
        });
    }
}

/// Accumulates a [`TrajectorySummary`] point by point, in time order, so that a streamed
/// batch needs no second pass.
#[derive(Debug, Clone)]
pub struct SummaryBuilder {
    dofs: DofSet,
    summary: TrajectorySummary,
}

impl SummaryBuilder {
    pub fn new(dofs: DofSet) -> Self {
        Self {
            dofs,
            summary: TrajectorySummary::default(),
        }
    }

    /// Adds the point at time `t` with its state and continuity.
    pub fn add(&mut self, t: f64, state: &PointState, continuity: &Continuity) {
        let summary = &mut self.summary;
        summary.points += 1;
        if !continuity.flags.is_empty() {
            summary.flagged_points += 1;
        }
        summary.flag_counts.add(&continuity.flags);
        match state {
            PointState::Invalid => summary.invalid += 1,
            PointState::RankDeficient { .. } => summary.rank_deficient += 1,
            PointState::Mixed {
                condition_number,
                max_demand,
                ..
            } => {
                summary.mixed += 1;
                if summary
                    .worst_condition
                    .is_none_or(|(worst, _)| *condition_number > worst)
                {
                    summary.worst_condition = Some((*condition_number, t));
                }
                if summary.least_authority.is_empty() {
                    summary.least_authority = self
                        .dofs
                        .iter()
                        .zip(max_demand)
                        .map(|(dof, &value)| LeastAuthority {
                            dof,
                            max_demand: value,
                            t,
                        })
                        .collect();
                } else {
                    for (least, &value) in summary.least_authority.iter_mut().zip(max_demand) {
                        if value < least.max_demand {
                            least.max_demand = value;
                            least.t = t;
                        }
                    }
                }
            }
        }
    }

    /// Adds the points that `later` accumulated, all of which come after this builder's:
    /// the same summary as adding them here one by one (a later point replaces an extreme
    /// only when it is strictly beyond it, here as in [`SummaryBuilder::add`]), so that the
    /// parts of a trajectory can be summed up apart and then in order.
    pub fn append(&mut self, later: SummaryBuilder) {
        let TrajectorySummary {
            points,
            mixed,
            rank_deficient,
            invalid,
            least_authority,
            worst_condition,
            flagged_points,
            flag_counts,
        } = later.summary;
        let summary = &mut self.summary;
        summary.points += points;
        summary.mixed += mixed;
        summary.rank_deficient += rank_deficient;
        summary.invalid += invalid;
        summary.flagged_points += flagged_points;
        summary.flag_counts.add_counts(&flag_counts);
        if let Some((condition, t)) = worst_condition
            && summary
                .worst_condition
                .is_none_or(|(worst, _)| condition > worst)
        {
            summary.worst_condition = Some((condition, t));
        }
        if summary.least_authority.is_empty() {
            summary.least_authority = least_authority;
        } else {
            for (least, later) in summary.least_authority.iter_mut().zip(least_authority) {
                if later.max_demand < least.max_demand {
                    *least = later;
                }
            }
        }
    }

    pub fn finish(self) -> TrajectorySummary {
        self.summary
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effectiveness::throttle_outputs;

    fn mixed(matrix: Vec<Vec<f64>>, condition_number: f64) -> PointState {
        let names: Vec<String> = (0..matrix.len()).map(|i| format!("E{i}")).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        PointState::Mixed {
            outputs: throttle_outputs(&names),
            off: Vec::new(),
            max_demand: vec![1.0; matrix[0].len()],
            matrix: matrix.concat(),
            condition_number,
            rank: 1,
        }
    }

    fn roll() -> DofSet {
        DofSet::new(&[Dof::Roll]).unwrap()
    }

    #[test]
    fn a_summary_appended_in_parts_is_the_summary_of_the_whole() {
        let dofs = roll();
        let options = ContinuityOptions::default();
        // Ties with earlier extremes (the first stays), a new worst condition and a new least
        // authority in the later part, a flagged sign change, a refused and a rank-deficient
        // point.
        let states = [
            mixed(vec![vec![1.0], vec![0.5]], 10.0),
            mixed(vec![vec![1.0], vec![0.5]], 30.0),
            PointState::Invalid,
            mixed(vec![vec![1.0], vec![-0.5]], 30.0),
            PointState::RankDeficient { rank: 0 },
            mixed(vec![vec![2.0], vec![0.5]], 50.0),
            mixed(vec![vec![2.0], vec![0.5]], 20.0),
        ];
        let mut demands = [1.0, 0.5, 0.0, 0.5, 0.0, 0.25, 0.25];
        let states: Vec<PointState> = states
            .into_iter()
            .zip(demands.iter_mut())
            .map(|(mut state, demand)| {
                if let PointState::Mixed { max_demand, .. } = &mut state {
                    max_demand[0] = *demand;
                }
                state
            })
            .collect();
        let checks: Vec<Continuity> = (0..states.len())
            .map(|k| match k {
                0 => Continuity::default(),
                _ => continuity(&states[k - 1], &states[k], dofs, &options),
            })
            .collect();
        let summed = |range: std::ops::Range<usize>| {
            let mut builder = SummaryBuilder::new(dofs);
            for k in range {
                builder.add(0.1 * k as f64, &states[k], &checks[k]);
            }
            builder
        };
        let whole = summed(0..states.len()).finish();
        // Point 5 (t = 0.5 s), not the tie after it.
        assert!(
            (whole.least_authority[0].t - 0.5).abs() < 1e-12,
            "{whole:?}"
        );
        assert_eq!(whole.worst_condition, Some((50.0, 0.5)));
        assert!(whole.flagged_points > 0 && whole.invalid == 1 && whole.rank_deficient == 1);
        for split in 0..=states.len() {
            for second in split..=states.len() {
                let mut parts = summed(0..split);
                parts.append(summed(split..second));
                parts.append(summed(second..states.len()));
                assert_eq!(parts.finish(), whole, "split at {split} and {second}");
            }
        }
    }

    #[test]
    fn a_small_change_raises_no_flag() {
        let a = mixed(vec![vec![1.0], vec![0.5]], 10.0);
        let b = mixed(vec![vec![1.01], vec![0.5]], 10.5);
        let result = continuity(&a, &b, roll(), &ContinuityOptions::default());
        assert!(result.flags.is_empty(), "{result:?}");
        assert!((result.relative_change.unwrap() - 0.01 / 1.25f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_jump_a_sign_change_and_a_condition_crossing_are_flagged() {
        let a = mixed(vec![vec![1.0], vec![0.9]], 10.0);
        let b = mixed(vec![vec![1.0], vec![-0.9]], 2e6);
        let flags = continuity(&a, &b, roll(), &ContinuityOptions::default()).flags;
        assert!(
            flags
                .iter()
                .any(|f| matches!(f, ContinuityFlag::Jump { .. }))
        );
        assert!(
            flags
                .iter()
                .any(|f| matches!(f, ContinuityFlag::SignChange { output: 1, .. }))
        );
        assert!(
            flags
                .iter()
                .any(|f| matches!(f, ContinuityFlag::ConditionCrossed { .. }))
        );
    }

    #[test]
    fn an_engine_going_off_and_effectors_changing_are_named() {
        let a = mixed(vec![vec![1.0], vec![0.5], vec![0.2]], 10.0);
        let PointState::Mixed {
            outputs,
            max_demand,
            ..
        } = a.clone()
        else {
            unreachable!()
        };
        let off = PointState::Mixed {
            outputs: Arc::clone(&outputs),
            off: vec![false, true, false],
            matrix: vec![1.2, 0.0, 0.25],
            condition_number: 10.0,
            max_demand: max_demand.clone(),
            rank: 1,
        };
        let flags = continuity(&a, &off, roll(), &ContinuityOptions::default()).flags;
        let change = flags.iter().find_map(|flag| match flag {
            ContinuityFlag::OutputsChanged(change) => Some(change),
            _ => None,
        });
        let expected = OutputsChange {
            went_off: vec!["E1".into()],
            ..OutputsChange::default()
        };
        assert_eq!(change.map(|c| &**c), Some(&expected), "{flags:?}");
        assert!(
            flags
                .iter()
                .any(|f| matches!(f, ContinuityFlag::OutputJump { output: 1, .. })),
            "the rows are still compared: {flags:?}"
        );
        let back_on = continuity(&off, &a, roll(), &ContinuityOptions::default()).flags;
        assert!(back_on.iter().any(|f| matches!(f,
            ContinuityFlag::OutputsChanged(change) if change.went_on == [Arc::<str>::from("E1")])));
        let replaced = PointState::Mixed {
            outputs: throttle_outputs(&["E0", "F9"]),
            off: Vec::new(),
            matrix: vec![1.0, 0.5],
            condition_number: 10.0,
            max_demand,
            rank: 1,
        };
        let flags = continuity(&a, &replaced, roll(), &ContinuityOptions::default()).flags;
        let expected = OutputsChange {
            appeared: vec!["F9".into()],
            disappeared: vec!["E1".into(), "E2".into()],
            ..OutputsChange::default()
        };
        assert_eq!(
            flags,
            vec![ContinuityFlag::OutputsChanged(Box::new(expected))]
        );
        let mut builder = SummaryBuilder::new(roll());
        builder.add(0.0, &a, &Continuity::default());
        builder.add(
            1.0,
            &off,
            &continuity(&a, &off, roll(), &ContinuityOptions::default()),
        );
        let counts = builder.finish().flag_counts;
        assert_eq!(
            (counts.outputs_changed, counts.output_jump, counts.rank_drop),
            (1, 1, 0)
        );
    }

    #[test]
    fn swapped_or_renamed_effectors_are_not_compared_row_by_row() {
        let a = mixed(vec![vec![1.0], vec![0.5], vec![0.2]], 10.0);
        // The same rows (index and kind) under other names, with other gains.
        let with_effectors = |names: [&str; 3]| {
            let mut state = a.clone();
            if let PointState::Mixed {
                outputs, matrix, ..
            } = &mut state
            {
                *outputs = throttle_outputs(&names);
                *matrix = vec![0.5, 1.0, 0.2];
            }
            state
        };
        let swapped = with_effectors(["E1", "E0", "E2"]);
        let flags = continuity(&a, &swapped, roll(), &ContinuityOptions::default()).flags;
        let expected = OutputsChange {
            changed: vec!["E1".into(), "E0".into()],
            ..OutputsChange::default()
        };
        assert_eq!(
            flags,
            vec![ContinuityFlag::OutputsChanged(Box::new(expected))],
            "the rows moved to other engines: no row is compared"
        );
        let renamed = with_effectors(["E0", "E1", "Z2"]);
        let flags = continuity(&a, &renamed, roll(), &ContinuityOptions::default()).flags;
        let expected = OutputsChange {
            appeared: vec!["Z2".into()],
            disappeared: vec!["E2".into()],
            ..OutputsChange::default()
        };
        assert!(
            flags.contains(&ContinuityFlag::OutputsChanged(Box::new(expected))),
            "{flags:?}"
        );
        assert!(
            !flags
                .iter()
                .any(|flag| matches!(flag, ContinuityFlag::OutputJump { .. })),
            "{flags:?}"
        );
    }

    #[test]
    fn a_rank_drop_is_flagged() {
        let a = mixed(vec![vec![1.0]], 1.0);
        let flags = continuity(
            &a,
            &PointState::RankDeficient { rank: 0 },
            roll(),
            &ContinuityOptions::default(),
        )
        .flags;
        assert_eq!(
            flags,
            vec![ContinuityFlag::RankDrop {
                before: 1,
                after: 0
            }]
        );
    }

    #[test]
    #[expect(
        clippy::float_cmp,
        reason = "the summary copies values, it does not compute them"
    )]
    fn the_summary_finds_the_least_authority_and_worst_conditioning() {
        let mut builder = SummaryBuilder::new(roll());
        let no_flags = Continuity::default();
        for (t, demand, condition) in [(0.0, 3.0, 5.0), (1.0, 1.5, 50.0), (2.0, 2.0, 7.0)] {
            let state = PointState::Mixed {
                outputs: throttle_outputs(&["E0"]),
                off: Vec::new(),
                matrix: vec![1.0],
                condition_number: condition,
                max_demand: vec![demand],
                rank: 1,
            };
            builder.add(t, &state, &no_flags);
        }
        builder.add(3.0, &PointState::Invalid, &no_flags);
        let summary = builder.finish();
        assert_eq!((summary.points, summary.mixed, summary.invalid), (4, 3, 1));
        assert_eq!(summary.least_authority[0].max_demand, 1.5);
        assert_eq!(summary.least_authority[0].t, 1.0);
        assert_eq!(summary.worst_condition, Some((50.0, 1.0)));
    }
}
