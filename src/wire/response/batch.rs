//! The documents of `POST /v1/mixing/batch`: one per point, the continuity of each with the
//! point before, and the summary over the trajectory.

use super::mixing::{DiagnosticsDocument, OutputDocument, PerDof, ReconfigurationDocument};
use super::problem::ProblemBody;
use mixlogic_core::effectiveness::Output;
use mixlogic_core::trajectory::{
    Continuity, ContinuityFlag, FlagCounts, OutputsChange, TrajectorySummary,
};
use serde::Serialize;
use std::sync::Arc;
use utoipa::ToSchema;

/// One point of a batch: the single-request document's fields for its vehicle, or the
/// problem that refused it, and its continuity with the point before.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct PointDocument {
    /// Time of the point, s.
    pub t: f64,
    /// The point's key in the flight-condition cache (absent when its request was refused
    /// before it could be keyed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cache_key: Option<String>,
    /// Whether the result was in the cache before this batch first asked for its flight
    /// condition (absent on a point without a result).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cached: Option<bool>,
    /// The controlled directions in canonical order: the columns of `matrix`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dofs: Option<Vec<&'static str>>,
    /// One per row of `matrix`: given on the first point with a matrix and wherever they
    /// change from the point before (its effectors, their names, order or limits, an engine
    /// off or on, the failed ones); otherwise the last ones given hold.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outputs: Option<Vec<OutputDocument>>,
    /// Kmix: rows = outputs, columns = dofs; rad or fraction per unit demand.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub matrix: Option<Vec<Vec<f64>>>,
    /// Rank, singular values, conditioning and per-DOF saturation limits, as in a single
    /// result.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diagnostics: Option<DiagnosticsDocument>,
    /// Sentences about the vehicle and the matrix worth a look.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warnings: Option<Vec<String>>,
    /// What the point's failures and weights (its own or the batch's) did to the mixing
    /// logic, as in a single result: absent when neither was stated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reconfiguration: Option<ReconfigurationDocument>,
    /// The change from the point before, the last one whose request was not faulty (absent
    /// on the first point).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub continuity: Option<ContinuityReport>,
    /// Why this point has no matrix: its request broke the rules (the pointers lead into
    /// this point of the batch), its effectors are rank deficient, or (a bug, logged) its
    /// computation failed. Other points are unaffected.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<ProblemBody>,
}

/// Continuity of a point with the one before it.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ContinuityReport {
    /// ‖K₂ − K₁‖_F / ‖K₁‖_F, when both points have matrices with the same outputs.
    pub relative_change: Option<f64>,
    /// What deserves a look between the two points; empty when the schedule is smooth.
    pub flags: Vec<FlagDocument>,
}

/// A continuity flag.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct FlagDocument {
    /// `jump` (Kmix changed by more than the jump threshold), `output_jump` (one output's
    /// gains did), `sign_change` (a dominant gain changed sign), `rank_drop`,
    /// `rank_recovered`, `condition_crossed` (the condition number crossed the warning
    /// level) or `outputs_changed` (effectors appeared, disappeared or changed, and the
    /// matrices are not compared; or an engine went off or came back on, named in
    /// `effectors`).
    pub kind: &'static str,
    /// What happened, in a sentence.
    pub message: String,
    /// The relative change, for `jump` and `output_jump`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relative_change: Option<f64>,
    /// The output's label, for `output_jump` and `sign_change`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub output: Option<String>,
    /// The output's effector, for `output_jump` and `sign_change`.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<String>)]
    pub effector: Option<Arc<str>>,
    /// For `outputs_changed`: the effectors that appeared, disappeared, changed their
    /// outputs, went off (thrust 0) or came back on.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub effectors: Option<EffectorsChange>,
    /// The DOF, for `sign_change`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dof: Option<&'static str>,
    /// The value before: gain, rank or condition number.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub before: Option<f64>,
    /// The value after.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub after: Option<f64>,
}

/// The effectors an `outputs_changed` flag names; empty lists are left out.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct EffectorsChange {
    /// Effectors with outputs at this point and not at the one before.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    #[schema(value_type = Vec<String>)]
    pub appeared: Vec<Arc<str>>,
    /// Effectors with outputs at the point before and not at this one.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    #[schema(value_type = Vec<String>)]
    pub disappeared: Vec<Arc<str>>,
    /// Effectors at both points whose outputs differ: other rows (another place in the
    /// vehicle's lists), another gimbal, a throttle added or removed.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    #[schema(value_type = Vec<String>)]
    pub changed: Vec<Arc<str>>,
    /// Engines that went off (thrust 0) at this point.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    #[schema(value_type = Vec<String>)]
    pub off: Vec<Arc<str>>,
    /// Engines that came back on at this point.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    #[schema(value_type = Vec<String>)]
    pub on: Vec<Arc<str>>,
    /// Effectors at both points with the same outputs whose limits differ (a gimbal's
    /// `max_pitch_deg`, a throttle's fractions, a surface's deflections).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    #[schema(value_type = Vec<String>)]
    pub relimited: Vec<Arc<str>>,
}

impl EffectorsChange {
    fn new(change: &OutputsChange) -> Self {
        let OutputsChange {
            appeared,
            disappeared,
            changed,
            went_off,
            went_on,
            relimited,
        } = change;
        Self {
            appeared: appeared.clone(),
            disappeared: disappeared.clone(),
            changed: changed.clone(),
            off: went_off.clone(),
            on: went_on.clone(),
            relimited: relimited.clone(),
        }
    }

    /// The change in a sentence: "`Booster-9` went off; `E2` appeared".
    fn describe(&self) -> String {
        let parts: Vec<String> = [
            (&self.appeared, "appeared"),
            (&self.disappeared, "disappeared"),
            (&self.changed, "changed its outputs"),
            (&self.off, "went off (thrust 0)"),
            (&self.on, "came back on"),
            (&self.relimited, "changed its limits"),
        ]
        .into_iter()
        .filter(|(names, _)| !names.is_empty())
        .map(|(names, what)| {
            let names: Vec<String> = names.iter().map(|name| format!("`{name}`")).collect();
            format!("{} {what}", names.join(", "))
        })
        .collect();
        parts.join("; ")
    }
}

impl ContinuityReport {
    /// The report of `continuity`, naming output row `i` by this point's `outputs[i]`
    /// (empty for a point without a matrix).
    pub fn new(continuity: &Continuity, outputs: &[Output]) -> Self {
        let label = |i: usize| outputs.get(i).map(|output| output.label().to_string());
        let effector = |i: usize| {
            outputs
                .get(i)
                .map(|output| Arc::clone(&output.effector_name))
        };
        let flags = continuity
            .flags
            .iter()
            .map(|flag| {
                let blank = FlagDocument {
                    kind: "",
                    message: String::new(),
                    relative_change: None,
                    output: None,
                    effector: None,
                    effectors: None,
                    dof: None,
                    before: None,
                    after: None,
                };
                match *flag {
                    ContinuityFlag::Jump { relative_change } => FlagDocument {
                        kind: "jump",
                        message: format!(
                            "Kmix changed by {:.1}% (Frobenius norm) from the point before",
                            100.0 * relative_change
                        ),
                        relative_change: Some(relative_change),
                        ..blank
                    },
                    ContinuityFlag::OutputJump {
                        output,
                        relative_change,
                    } => FlagDocument {
                        kind: "output_jump",
                        message: format!(
                            "the gains of `{}` changed by {:.1}%",
                            label(output).unwrap_or_default(),
                            100.0 * relative_change
                        ),
                        relative_change: Some(relative_change),
                        output: label(output),
                        effector: effector(output),
                        ..blank
                    },
                    ContinuityFlag::SignChange {
                        output,
                        dof,
                        before,
                        after,
                    } => FlagDocument {
                        kind: "sign_change",
                        message: format!(
                            "the dominant {} gain of `{}` changed sign",
                            dof.name(),
                            label(output).unwrap_or_default()
                        ),
                        output: label(output),
                        effector: effector(output),
                        dof: Some(dof.name()),
                        before: Some(before),
                        after: Some(after),
                        ..blank
                    },
                    ContinuityFlag::RankDrop { before, after } => FlagDocument {
                        kind: "rank_drop",
                        message: format!("the rank fell from {before} to {after}: authority in some direction was lost"),
                        before: Some(before as f64),
                        after: Some(after as f64),
                        ..blank
                    },
                    ContinuityFlag::RankRecovered { before, after } => FlagDocument {
                        kind: "rank_recovered",
                        message: format!("the rank rose from {before} to {after}"),
                        before: Some(before as f64),
                        after: Some(after as f64),
                        ..blank
                    },
                    ContinuityFlag::ConditionCrossed {
                        level,
                        before,
                        after,
                    } => FlagDocument {
                        kind: "condition_crossed",
                        message: format!(
                            "the condition number went from {before:.3e} to {after:.3e}, across the warning level {level:.1e}"
                        ),
                        before: Some(before),
                        after: Some(after),
                        ..blank
                    },
                    ContinuityFlag::OutputsChanged(ref change) => {
                        let effectors = EffectorsChange::new(change);
                        let compared = change.appeared.is_empty()
                            && change.disappeared.is_empty()
                            && change.changed.is_empty();
                        let tail = if compared {
                            ""
                        } else {
                            "; the matrices are not compared"
                        };
                        FlagDocument {
                            kind: "outputs_changed",
                            message: format!("{}{tail}", effectors.describe()),
                            effectors: Some(effectors),
                            ..blank
                        }
                    }
                }
            })
            .collect();
        Self {
            relative_change: continuity.relative_change,
            flags,
        }
    }
}

/// The smallest saturation limit of one DOF over a batch.
#[derive(Debug, Clone, Copy, Serialize, ToSchema)]
pub struct AuthorityDocument {
    /// min over the points of the largest demand served before the first saturation.
    pub max_demand: f64,
    /// Time of that point, s.
    pub t: f64,
}

/// The worst conditioning over a batch.
#[derive(Debug, Clone, Copy, Serialize, ToSchema)]
pub struct ConditionDocument {
    /// σmax/σmin of A.
    pub condition_number: f64,
    /// Time of that point, s.
    pub t: f64,
}

/// Figures over the whole batch.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct BatchSummaryDocument {
    /// Points in the batch.
    pub points: usize,
    /// Points with a matrix.
    pub mixed: usize,
    /// Points whose effectors were rank deficient.
    pub rank_deficient: usize,
    /// Points whose request was refused.
    pub invalid: usize,
    /// Points without a matrix: refused by the rules (`invalid`) or rank deficient.
    pub refused: usize,
    /// Points with at least one continuity flag.
    pub flagged_points: usize,
    /// Points flagged per kind of flag (a point with two of a kind counts once).
    pub flags: FlagCountsDocument,
    /// Points whose result was in the cache before this batch asked for it. Every point is
    /// counted once: `cache_hits + cache_misses + refused = points`.
    pub cache_hits: usize,
    /// Points with a result that was not in the cache before this batch asked for it
    /// (computed by this batch once per distinct flight condition).
    pub cache_misses: usize,
    /// Per DOF, the least authority over the batch: where the vehicle is closest to
    /// saturating.
    #[schema(schema_with = super::mixing::per_dof_documents::<AuthorityDocument>)]
    pub least_authority: PerDof<AuthorityDocument>,
    /// The worst condition number over the batch, and where; null with no matrix.
    pub worst_condition: Option<ConditionDocument>,
}

/// Points flagged per kind of flag.
#[derive(Debug, Clone, Copy, Serialize, ToSchema)]
pub struct FlagCountsDocument {
    /// Points whose Kmix changed by more than the jump threshold.
    pub jump: usize,
    /// Points where one output's gains did.
    pub output_jump: usize,
    /// Points where a dominant gain changed sign.
    pub sign_change: usize,
    /// Points where the rank fell.
    pub rank_drop: usize,
    /// Points where the rank rose back.
    pub rank_recovered: usize,
    /// Points where the condition number crossed the warning level.
    pub condition_crossed: usize,
    /// Points where effectors appeared, disappeared, changed, went off or came back on.
    pub outputs_changed: usize,
}

impl From<FlagCounts> for FlagCountsDocument {
    fn from(counts: FlagCounts) -> Self {
        let FlagCounts {
            jump,
            output_jump,
            sign_change,
            rank_drop,
            rank_recovered,
            condition_crossed,
            outputs_changed,
        } = counts;
        Self {
            jump,
            output_jump,
            sign_change,
            rank_drop,
            rank_recovered,
            condition_crossed,
            outputs_changed,
        }
    }
}

impl BatchSummaryDocument {
    pub fn new(summary: &TrajectorySummary, cache_hits: usize, cache_misses: usize) -> Self {
        Self {
            points: summary.points,
            mixed: summary.mixed,
            rank_deficient: summary.rank_deficient,
            invalid: summary.invalid,
            refused: summary.invalid + summary.rank_deficient,
            flagged_points: summary.flagged_points,
            flags: summary.flag_counts.into(),
            cache_hits,
            cache_misses,
            least_authority: PerDof(
                summary
                    .least_authority
                    .iter()
                    .map(|least| {
                        (
                            least.dof,
                            AuthorityDocument {
                                max_demand: least.max_demand,
                                t: least.t,
                            },
                        )
                    })
                    .collect(),
            ),
            worst_condition: summary.worst_condition.map(|(condition_number, t)| {
                ConditionDocument {
                    condition_number,
                    t,
                }
            }),
        }
    }
}

/// `POST /v1/mixing/batch` as one JSON document (the default). With `?format=ndjson` or
/// `Accept: application/x-ndjson` the same points come one per line instead, in order,
/// followed by a last line `{"summary": {...}}`; with `?format=csv` or `Accept: text/csv`,
/// one row per point and output.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct BatchResponse {
    /// One per point, in request order.
    pub results: Vec<PointDocument>,
    /// Figures over the whole batch.
    pub summary: BatchSummaryDocument,
}
