//! Response bodies of the HTTP API beyond the v1 result document, and the request examples
//! shown in the OpenAPI spec.

use crate::cache::CacheKey;
use crate::domain::MixingReport;
use crate::wire::result::{MixingDocument, OutputDocument, SaturationDocument};
use axum::body::Bytes;
use http_body::{Body, Frame, SizeHint};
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
pub struct MixingResponse {
    /// The result document.
    #[serde(flatten)]
    pub document: MixingDocument,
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
            warnings,
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::compute;
    use crate::wire::parse::parse_problem;
    use crate::wire::request::{MixingRequest, SaturationRequest};
    use http_body_util::BodyExt;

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
    fn the_saturation_example_is_a_valid_request() {
        let bytes = serde_json::to_vec(&saturation_example()).unwrap();
        let problem = parse_problem::<SaturationRequest>(&bytes).expect("valid");
        assert_eq!(problem.demands.len(), 2);
    }
}
