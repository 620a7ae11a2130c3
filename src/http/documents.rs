//! Response bodies of the HTTP API beyond the v1 result document, and the request examples
//! shown in the OpenAPI spec.

use super::error::ProblemBody;
use crate::cache::CacheKey;
use crate::wire::result::{
    DiagnosticsDocument, MixingDocument, OutputDocument, PerDof, SaturationDocument,
};
use axum::body::Bytes;
use http_body::{Body, Frame, SizeHint};
use mixlogic_core::MixingReport;
use mixlogic_core::trajectory::{Continuity, ContinuityFlag, TrajectorySummary};
use serde::Serialize;
use serde_json::Value;
use std::convert::Infallible;
use std::pin::Pin;
use std::task::{Context, Poll};
use utoipa::ToSchema;

/// `POST /v1/mixing` and `GET /v1/mixing/{cache_key}`: the result document with its cache
/// key.
///
/// The service stores the document once and writes `cache_key` and `cached` after it per
/// response ([`with_cache_fields`]); this type is the schema of that body, and a test holds
/// the two to the same JSON.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MixingResponse<'a> {
    /// The result document.
    #[serde(flatten)]
    pub document: MixingDocument<'a>,
    /// The result's key in the cache: 64 hex digits of a BLAKE3 hash of the validated
    /// request (defaults applied, DOFs as a set) and the method version. The same request
    /// gets the same key on every replica; `GET /v1/mixing/{cache_key}` fetches it again.
    pub cache_key: String,
    /// Whether the result came from the cache rather than being computed for this request.
    pub cached: bool,
}

/// The response body of a stored result `document` (a JSON object, as `serde_json`
/// writes it): the document with `cache_key` and `cached` appended as its last members,
/// sent as two chunks so that the stored document is not copied.
pub fn with_cache_fields(document: &Bytes, key: &CacheKey, cached: bool) -> DocumentBody {
    let members = document.slice(..document.len().saturating_sub(1));
    let tail = format!(",\"cache_key\":\"{key}\",\"cached\":{cached}}}");
    DocumentBody {
        parts: [Some(members), Some(Bytes::from(tail))],
    }
}

/// A response body in two parts of known length.
#[derive(Debug)]
pub struct DocumentBody {
    parts: [Option<Bytes>; 2],
}

impl Body for DocumentBody {
    type Data = Bytes;
    type Error = Infallible;

    fn poll_frame(
        self: Pin<&mut Self>,
        _context: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, Infallible>>> {
        let next = self.get_mut().parts.iter_mut().find_map(Option::take);
        Poll::Ready(next.map(|part| Ok(Frame::data(part))))
    }

    fn is_end_stream(&self) -> bool {
        self.parts.iter().all(Option::is_none)
    }

    fn size_hint(&self) -> SizeHint {
        let length = self.parts.iter().flatten().map(Bytes::len).sum::<usize>();
        SizeHint::with_exact(length as u64)
    }
}

/// `POST /v1/saturation`: the saturation check of every demand.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SaturationResponse {
    /// The controlled directions in canonical order (roll, pitch, yaw, ax, ay, az): the
    /// order of every `demand` and `achieved`.
    pub dofs: Vec<&'static str>,
    /// One per command, in the order of every `commands` and `utilization`.
    pub outputs: Vec<OutputDocument>,
    /// One check per demand, in request order.
    pub saturation: Vec<SaturationDocument>,
    /// Sentences about the vehicle and the matrix worth a look.
    pub warnings: Vec<String>,
}

impl SaturationResponse {
    /// The saturation part of `report`.
    pub fn new(report: &MixingReport) -> Self {
        let MixingDocument {
            dofs,
            outputs,
            saturation,
            warnings,
            ..
        } = MixingDocument::new(report);
        Self {
            dofs,
            outputs,
            saturation: saturation.unwrap_or_default(),
            warnings: warnings.to_vec(),
        }
    }
}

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
    #[schema(value_type = Object)]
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

/// `GET /healthz` and `GET /readyz`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct StatusDocument {
    /// `ok` (alive) or `ready` (serving requests).
    pub status: &'static str,
}

/// The shipped example requests, by name: the request examples of `POST /v1/mixing`.
pub const REQUEST_EXAMPLES: [(&str, &str); 9] = [
    (
        "multi_boost_6dof",
        include_str!("../../fixtures/multi_boost_6dof.request.json"),
    ),
    (
        "shuttle_ascent_3rot",
        include_str!("../../fixtures/shuttle_ascent_3rot.request.json"),
    ),
    (
        "shuttle_ascent_pitch_nz",
        include_str!("../../fixtures/shuttle_ascent_pitch_nz.request.json"),
    ),
    (
        "lb_rocket_single_gimbal",
        include_str!("../../fixtures/lb_rocket_single_gimbal.request.json"),
    ),
    (
        "lb_rocket_throttle_ax",
        include_str!("../../fixtures/lb_rocket_throttle_ax.request.json"),
    ),
    (
        "reentry_6dof",
        include_str!("../../fixtures/reentry_6dof.request.json"),
    ),
    (
        "rocket_plane_surfaces",
        include_str!("../../fixtures/rocket_plane_surfaces.request.json"),
    ),
    (
        "rocket_plane_throttle_ax_az",
        include_str!("../../fixtures/rocket_plane_throttle_ax_az.request.json"),
    ),
    (
        "rocket_plane_tvc",
        include_str!("../../fixtures/rocket_plane_tvc.request.json"),
    ),
];

/// The example of `POST /v1/saturation`: the first shipped example's vehicle and DOFs with
/// a unit demand on the first DOF and a half-unit one on every DOF.
pub fn saturation_example() -> Value {
    let mixing: Value = serde_json::from_str(REQUEST_EXAMPLES[0].1).unwrap_or_default();
    let count = mixing["dofs"].as_array().map_or(0, Vec::len);
    let mut unit = vec![0.0; count];
    if let Some(first) = unit.first_mut() {
        *first = 1.0;
    }
    serde_json::json!({
        "dofs": mixing["dofs"],
        "vehicle": mixing["vehicle"],
        "demands": [unit, vec![0.5; count]],
    })
}

/// The example of `POST /v1/allocate`: the first shipped example's vehicle and DOFs, by
/// weighted least squares, with a unit demand on the first DOF and a half-unit one on every
/// DOF.
pub fn allocate_example() -> Value {
    let mixing: Value = serde_json::from_str(REQUEST_EXAMPLES[0].1).unwrap_or_default();
    let count = mixing["dofs"].as_array().map_or(0, Vec::len);
    let mut unit = vec![0.0; count];
    if let Some(first) = unit.first_mut() {
        *first = 1.0;
    }
    serde_json::json!({
        "dofs": mixing["dofs"],
        "vehicle": mixing["vehicle"],
        "method": "wls",
        "demands": [unit, vec![0.5; count]],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::parse::parse_problem;
    use crate::wire::request::{MixingRequest, SaturationRequest};
    use http_body_util::BodyExt;
    use mixlogic_core::compute;

    #[tokio::test]
    async fn the_stored_body_equals_the_response_schema() {
        for (name, request) in REQUEST_EXAMPLES {
            let problem = parse_problem::<MixingRequest>(request.as_bytes()).expect(name);
            let report = compute(&problem).expect(name);
            let key = CacheKey::of(&problem);
            let document = Bytes::from(serde_json::to_vec(&MixingDocument::new(&report)).unwrap());
            for cached in [false, true] {
                let body = with_cache_fields(&document, &key, cached);
                let length = body.size_hint().exact();
                let bytes = body.collect().await.unwrap().to_bytes();
                assert_eq!(length, Some(bytes.len() as u64));
                let spliced: Value = serde_json::from_slice(&bytes).unwrap();
                let typed = serde_json::to_value(MixingResponse {
                    document: MixingDocument::new(&report),
                    cache_key: key.to_string(),
                    cached,
                })
                .unwrap();
                assert_eq!(spliced, typed, "{name}");
            }
        }
    }

    #[test]
    fn the_allocate_example_is_a_valid_request() {
        use crate::wire::parse::parse_checked;
        use crate::wire::request::AllocateRequest;
        let bytes = serde_json::to_vec(&allocate_example()).unwrap();
        let problem = parse_checked::<AllocateRequest>(&bytes).expect("valid");
        assert_eq!(problem.problem.demands.len(), 2);
        assert_eq!(problem.method, mixlogic_core::allocation::Method::Wls);
    }

    #[test]
    fn the_saturation_example_is_a_valid_request() {
        let bytes = serde_json::to_vec(&saturation_example()).unwrap();
        let problem = parse_problem::<SaturationRequest>(&bytes).expect("valid");
        assert_eq!(problem.demands.len(), 2);
    }
}
