//! The route handlers: each hands its extracted input to the results service and returns
//! what it says. No validation or maths here.

use super::AppState;
use super::batch;
use super::error::AppError;
use super::extract::{
    BatchFormatName, Checked, CheckedBatch, FormatName, Framing, IfNoneMatch, JsonBody, KeyPath,
    Representation,
};
use crate::wire::batch::BatchRequest;
use crate::wire::request::{
    AllocateRequest, FailureWhatIfRequest, MixingRequest, SaturationRequest,
};
use crate::wire::response::StatusDocument;
use crate::wire::response::allocation::{AllocateResponse, FailureWhatIfResponse};
use crate::wire::response::batch::BatchResponse;
use crate::wire::response::mixing::{MixingResponse, SaturationResponse};
use crate::wire::response::problem::{ProblemBody, ProblemDocument};
use axum::Json;
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};

/// Computes the mixing logic Kmix of a vehicle for the requested directions.
///
/// The result is cached by flight condition: the same validated request (whatever its key
/// order, spelling of numbers, omitted defaults, name or titles) gets the same `cache_key`,
/// and is computed once however many clients ask at the same time; the answer carries the
/// request's own `name` and `title`. `?format=` or `Accept` choose JSON or a text rendering
/// (CSV, MATLAB, Flixan listing); `?fields=` the members of the JSON result. Unknown query
/// parameters and values are refused (400).
#[utoipa::path(
    post,
    path = "/v1/mixing",
    tag = "mixing",
    params(
        ("format" = Option<FormatName>, Query,
         description = "`json`, `csv`, `matlab` or `flixan`; overrides `Accept`."),
        ("fields" = Option<String>, Query,
         description = "Comma-separated top-level members of the JSON result to send, e.g. `matrix,diagnostics` (`cache_key` is always sent): name, title, dofs, inputs, outputs, matrix, normalized_matrix, effectiveness, diagnostics, warnings, saturation, reconfiguration, cached. An unknown member is a 400 naming it; not with a text format."),
        ("If-None-Match" = Option<String>, Header,
         description = "An `ETag` of this result received before: answered with 304 and no body."),
    ),
    request_body(content = MixingRequest, content_type = "application/json",
                 description = "The v1 mixing request."),
    responses(
        (status = 200, description = "The mixing logic.",
         content(
             (MixingResponse = "application/json"),
             (String = "text/csv"),
             (String = "text/x-matlab"),
             (String = "text/plain"),
         ),
         headers(
             ("ETag" = String, description = "The `cache_key`, quoted (with `-csv`, `-matlab` or `-flixan` for a text rendering)."),
             ("X-Cache" = String, description = "`hit` when the result came from the cache, `miss` when it was computed for this request."),
         )),
        (status = 304, description = "The result named by `If-None-Match` is unchanged."),
        (status = 400, description = "The body is not JSON, or the query string is faulty (an unknown parameter, format or member of `fields`).", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 406, description = "None of JSON, CSV, MATLAB or the Flixan listing is acceptable.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 408, description = "The request timed out.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 413, description = "The body exceeds the body limit.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared `application/json`.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The request breaks the schema or the rules (every fault in `errors`), or is rank deficient (diagnostics and `unreachable` directions).", body = ProblemBody, content_type = "application/problem+json"),
        (status = 503, description = "Overloaded; retry after `Retry-After` seconds.", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_mixing(
    State(state): State<AppState>,
    representation: Representation,
    if_none_match: IfNoneMatch,
    JsonBody(body): JsonBody,
) -> Result<Response, AppError> {
    state
        .service
        .mixing(&body, representation, &if_none_match)
        .await
}

/// Fetches a cached result again by its `cache_key`, under the name and title of the request
/// that computed it.
#[utoipa::path(
    get,
    path = "/v1/mixing/{cache_key}",
    tag = "mixing",
    params(
        ("cache_key" = String, Path, description = "The `cache_key` of an earlier result: 64 hex digits."),
        ("format" = Option<FormatName>, Query,
         description = "`json`, `csv`, `matlab` or `flixan`; overrides `Accept`."),
        ("fields" = Option<String>, Query,
         description = "Comma-separated top-level members of the JSON result to send, e.g. `matrix,diagnostics` (`cache_key` is always sent): name, title, dofs, inputs, outputs, matrix, normalized_matrix, effectiveness, diagnostics, warnings, saturation, reconfiguration, cached. An unknown member is a 400 naming it; not with a text format."),
        ("If-None-Match" = Option<String>, Header,
         description = "An `ETag` of this result received before: answered with 304 and no body."),
    ),
    responses(
        (status = 200, description = "The cached result.",
         content(
             (MixingResponse = "application/json"),
             (String = "text/csv"),
             (String = "text/x-matlab"),
             (String = "text/plain"),
         ),
         headers(
             ("ETag" = String, description = "The `cache_key`, quoted (with `-csv`, `-matlab` or `-flixan` for a text rendering)."),
             ("X-Cache" = String, description = "Always `hit`."),
         )),
        (status = 304, description = "The result named by `If-None-Match` is unchanged."),
        (status = 400, description = "The query string is faulty (an unknown parameter, format or member of `fields`).", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 404, description = "No result is cached under this key (or no longer).", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 406, description = "None of JSON, CSV, MATLAB or the Flixan listing is acceptable.", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn get_mixing(
    State(state): State<AppState>,
    KeyPath(key): KeyPath,
    representation: Representation,
    if_none_match: IfNoneMatch,
) -> Result<Response, AppError> {
    state
        .service
        .cached(key, representation, &if_none_match)
        .await
}

/// Checks demands against the effectors' limits: per demand the commands, utilization,
/// saturated outputs, scale to the first saturation and the achieved accelerations.
#[utoipa::path(
    post,
    path = "/v1/saturation",
    tag = "mixing",
    request_body(content = SaturationRequest, content_type = "application/json",
                 description = "A vehicle, its directions and the demands to check.",
                 example = json!(super::examples::saturation_example())),
    responses(
        (status = 200, description = "One check per demand.", body = SaturationResponse),
        (status = 400, description = "The body is not JSON.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 408, description = "The request timed out.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 413, description = "The body exceeds the body limit.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared `application/json`.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The request breaks the schema or the rules, or is rank deficient.", body = ProblemBody, content_type = "application/problem+json"),
        (status = 503, description = "Overloaded; retry after `Retry-After` seconds.", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_saturation(
    State(state): State<AppState>,
    Checked(problem): Checked<SaturationRequest>,
) -> Result<Json<SaturationResponse>, AppError> {
    state.service.saturation(&problem)
}

/// Allocates demands inside every effector limit by the chosen method.
///
/// Per demand: the commands (output-row order, rad or fraction), the accelerations they
/// achieve, the error, the saturated effectors, the iterations and whether the demand was
/// attainable at all; with the attainable accelerations of the vehicle per DOF (and for 2 or
/// 3 DOFs the attainable area or volume) unless `options.attainable` is false. Failures and
/// weights reconfigure the allocation as in `POST /v1/mixing`.
#[utoipa::path(
    post,
    path = "/v1/allocate",
    tag = "allocation",
    request_body(content = AllocateRequest, content_type = "application/json",
                 description = "A vehicle, its directions, the demands and the method.",
                 example = json!(super::examples::allocate_example())),
    responses(
        (status = 200, description = "One allocation per demand and the attainable accelerations.", body = AllocateResponse),
        (status = 400, description = "The body is not JSON.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 408, description = "The request timed out.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 413, description = "The body exceeds the body limit.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared `application/json`.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The request breaks the schema or the rules (failures at `/failures/INDEX/FIELD`, weights at `/options/effector_weights/NAME`), or the effectors left are rank deficient.", body = ProblemBody, content_type = "application/problem+json"),
        (status = 503, description = "Overloaded; retry after `Retry-After` seconds.", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_allocate(
    State(state): State<AppState>,
    Checked(problem): Checked<AllocateRequest>,
) -> Result<Json<AllocateResponse>, AppError> {
    state.service.allocate(&problem)
}

/// Assesses every single-effector failure (and with `pairs` every pair), worst first.
///
/// Each case switches the effectors off and reports the rank and condition number of what
/// is left, the per-DOF largest demand before saturation and its ratio to the intact
/// vehicle's, and the directions that become unreachable: which failure hurts most at this
/// flight condition.
#[utoipa::path(
    post,
    path = "/v1/mixing/failures",
    tag = "allocation",
    request_body(content = FailureWhatIfRequest, content_type = "application/json",
                 description = "A vehicle and its directions."),
    responses(
        (status = 200, description = "Every failure case, worst first.", body = FailureWhatIfResponse),
        (status = 400, description = "The body is not JSON.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 408, description = "The request timed out.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 413, description = "The body exceeds the body limit.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared `application/json`.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The request breaks the schema or the rules, or the intact vehicle is rank deficient.", body = ProblemBody, content_type = "application/problem+json"),
        (status = 503, description = "Overloaded; retry after `Retry-After` seconds.", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_failures(
    State(state): State<AppState>,
    Checked(problem): Checked<FailureWhatIfRequest>,
) -> Result<Json<FailureWhatIfResponse>, AppError> {
    state.service.failures(&problem)
}

/// Computes the mixing logic at every point of a trajectory, in one request.
///
/// The points are RFC 7386 merge patches of a base vehicle (`points`, each with its own
/// `failures` if it states them) or full vehicles (`vehicles`), in strictly increasing
/// time. Each goes through the same flight-condition cache as a single request, in
/// parallel across cores; the answer comes in request order, streamed: one JSON document by
/// default, one line per point with `?format=ndjson` or `Accept: application/x-ndjson`, or
/// CSV (`t,output,<dofs>,error`, one row per point and output, a refused point as one row
/// with its problem in `error`) with `?format=csv` or `Accept: text/csv`. Memory stays
/// bounded whatever the batch size. `?fields=` selects the members of each point (`t` and
/// `cache_key` always stay, `error` always appears on a refused point). A refused point
/// carries its problem (pointers inside that point) and spares the others. Each point
/// after the first carries its continuity with the one before; the summary gives per DOF
/// the least authority over the trajectory, the worst conditioning, the points flagged per
/// kind and the cache accounting (hits + misses + refused = points). At most 100,000
/// points: a longer body is refused as soon as its 100,001st point is read.
#[utoipa::path(
    post,
    path = "/v1/mixing/batch",
    tag = "mixing",
    params(
        ("format" = Option<BatchFormatName>, Query,
         description = "`json`, `ndjson` or `csv`; overrides `Accept`."),
        ("fields" = Option<String>, Query,
         description = "Comma-separated members of each point to send, e.g. `matrix,diagnostics` (`t` and `cache_key` always, `error` on a refused point): t, cache_key, cached, dofs, outputs, matrix, diagnostics, warnings, continuity, error. An unknown member is a 400 naming it; not with `csv`."),
    ),
    request_body(content = BatchRequest, content_type = "application/json",
                 description = "A base request and its trajectory."),
    responses(
        (status = 200, description = "One result per point, in order, and a summary.",
         content(
             (BatchResponse = "application/json"),
             (String = "application/x-ndjson"),
             (String = "text/csv"),
         )),
        (status = 400, description = "The body is not JSON, or the query string is faulty (an unknown parameter, format or member of `fields`).", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 406, description = "None of JSON, NDJSON or CSV is acceptable.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 408, description = "The request timed out.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 413, description = "The body exceeds the batch body limit.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared `application/json`.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The batch breaks the schema or its own rules: more than 100,000 points, times not strictly increasing (a single faulty point does not: it is answered in place).", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 503, description = "Overloaded; retry after `Retry-After` seconds.", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_batch(
    State(state): State<AppState>,
    framing: Framing,
    CheckedBatch(batch): CheckedBatch,
) -> Response {
    batch::respond(state.service.clone(), batch, framing)
}

/// Liveness: the process answers.
#[utoipa::path(get, path = "/healthz", tag = "operations",
    responses((status = 200, description = "Alive.", body = StatusDocument)))]
pub async fn healthz() -> Json<StatusDocument> {
    Json(StatusDocument { status: "ok" })
}

/// Readiness: the listener is up and the cache is built, so requests are served.
#[utoipa::path(get, path = "/readyz", tag = "operations",
    responses((status = 200, description = "Ready to serve.", body = StatusDocument)))]
pub async fn readyz() -> Json<StatusDocument> {
    Json(StatusDocument { status: "ready" })
}

/// Prometheus metrics: request counts and latency histograms by route and status, and the
/// cache's hits, misses, evictions, computations, entries and bytes.
#[utoipa::path(get, path = "/metrics", tag = "operations",
    responses((status = 200, description = "Prometheus text exposition format 0.0.4.",
               body = String, content_type = "text/plain; version=0.0.4")))]
pub async fn metrics(State(state): State<AppState>) -> Response {
    let snapshot = state.service.cache().snapshot();
    (
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        state.metrics.render(&snapshot),
    )
        .into_response()
}

/// Every path that is no route.
pub async fn not_found() -> AppError {
    AppError::NotFound("no such route; see /openapi.json".to_string())
}

/// Every method a route does not answer.
pub async fn method_not_allowed() -> AppError {
    AppError::MethodNotAllowed
}
