//! The documents of `POST /v1/mixing/batch`: one per point, the continuity of each with the
//! point before, and the summary over the trajectory.

use super::mixing::{DiagnosticsDocument, OutputDocument, PerDof};
use super::problem::ProblemBody;
use mixlogic_core::trajectory::{Continuity, ContinuityFlag, TrajectorySummary};
use serde::Serialize;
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
    /// Whether the result came from the cache.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cached: Option<bool>,
    /// The controlled directions in canonical order: the columns of `matrix`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dofs: Option<Vec<&'static str>>,
    /// One per row of `matrix`: given on the first point with a matrix and wherever the
    /// effectors change (a patch replaced `engines`); otherwise the last ones given hold.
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
    /// The change from the point before (absent on the first point).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub continuity: Option<ContinuityReport>,
    /// Why this point has no matrix: its request broke the rules (the pointers lead into
    /// this point of the batch) or its effectors are rank deficient. Other points are
    /// unaffected.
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
    /// level) or `outputs_changed` (the effectors differ, so matrices are not compared).
    pub kind: &'static str,
    /// What happened, in a sentence.
    pub message: String,
    /// The relative change, for `jump` and `output_jump`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relative_change: Option<f64>,
    /// The output's label, for `output_jump` and `sign_change`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub output: Option<String>,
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

impl ContinuityReport {
    /// The report of `continuity`, naming output `i` by `label(i)` (this point's label of
    /// its output row `i`, made only for a flag that names an output).
    pub fn new(continuity: &Continuity, label: impl Fn(usize) -> Option<String>) -> Self {
        let flags = continuity
            .flags
            .iter()
            .map(|flag| {
                let blank = FlagDocument {
                    kind: "",
                    message: String::new(),
                    relative_change: None,
                    output: None,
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
                    ContinuityFlag::OutputsChanged => FlagDocument {
                        kind: "outputs_changed",
                        message: "the effectors differ from the point before; the matrices are not compared".to_string(),
                        ..blank
                    },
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
    /// Points with at least one continuity flag.
    pub flagged_points: usize,
    /// Points served from the cache.
    pub cache_hits: usize,
    /// Points computed for this batch.
    pub cache_misses: usize,
    /// Per DOF, the least authority over the batch: where the vehicle is closest to
    /// saturating.
    #[schema(schema_with = super::mixing::per_dof_documents::<AuthorityDocument>)]
    pub least_authority: PerDof<AuthorityDocument>,
    /// The worst condition number over the batch, and where; null with no matrix.
    pub worst_condition: Option<ConditionDocument>,
}

impl BatchSummaryDocument {
    pub fn new(summary: &TrajectorySummary, cache_hits: usize, cache_misses: usize) -> Self {
        Self {
            points: summary.points,
            mixed: summary.mixed,
            rank_deficient: summary.rank_deficient,
            invalid: summary.invalid,
            flagged_points: summary.flagged_points,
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

/// `POST /v1/mixing/batch` as one JSON document (the default). With `Accept:
/// application/x-ndjson` the same points come one per line instead, in order, followed by a
/// last line `{"summary": {...}}`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct BatchResponse {
    /// One per point, in request order.
    pub results: Vec<PointDocument>,
    /// Figures over the whole batch.
    pub summary: BatchSummaryDocument,
}
