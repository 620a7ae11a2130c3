//! The route handlers: each hands its extracted input to the results service and returns
//! what it says. No validation or maths here.

use super::AppState;
use super::batch;
use super::coding::Coding;
use super::error::AppError;
use super::extract::{
    Answers, Checked, CheckedBatch, CsvMedia, FlixanMedia, Framing, IfNoneMatch, JsonBody,
    JsonMedia, KeyPath, MatlabMedia, NdJsonMedia, NoQuery, PointFields, Representation,
};
use crate::wire::batch::BatchRequest;
use crate::wire::request::{
    AllocateRequest, FailureWhatIfRequest, MixingRequest, SaturationRequest,
};
use crate::wire::response::StatusDocument;
use crate::wire::response::allocation::{AllocateResponse, FailureWhatIfResponse};
use crate::wire::response::batch::BatchResponse;
use crate::wire::response::mixing::{MixingResponse, SaturationResponse};
use crate::wire::response::problem::ProblemDocument;
use axum::Json;
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use mixlogic_core::format::TextFormat;

/// Computes the mixing logic Kmix of a vehicle for the requested directions.
///
/// The result is cached by flight condition: the same validated request (whatever its key
/// order, spelling of numbers, omitted defaults, name or titles) gets the same `cache_key`,
/// and is computed once however many clients ask at the same time; the answer carries the
/// request's own `name` and `title`. `?fields=` selects the members of the result.
///
/// This operation answers JSON. Each text rendering is an operation of its own
/// (`/v1/mixing/csv`, `/v1/mixing/matlab`, `/v1/mixing/flixan`): a client generator gives
/// an operation one decoder, so one representation per operation is what lets every
/// generated client read every answer into its declared type. For curl, `?format=` (`json`,
/// `csv`, `matlab`, `flixan`) and `Accept` still choose a text rendering here. Unknown
/// query parameters and values are refused (400).
#[utoipa::path(
    post,
    path = "/v1/mixing",
    tag = "mixing",
    params(ResultFieldsParam, IfNoneMatchParam),
    request_body(content = MixingRequest, content_type = "application/json",
                 description = "The v1 mixing request."),
    responses(
        (status = 200, description = "The mixing logic.", body = MixingResponse,
         headers(
             ("ETag" = String, description = "The `cache_key`, `-` and eight hex digits of a hash of the answer's name and title, and `-fields-` with the members of a selection, quoted (`-gzip` appended inside the quotes for a gzip body): answers that differ only in their heading have their own tags. Weak (`W/` before the quotes) when the answer has its `cached` member, which reads false when the result is computed and true when it is served again."),
             ("X-Cache" = String, description = "`hit` when the result came from the cache, `miss` when it was computed for this request."),
         )),
        (status = 400, description = "The body is not JSON, or the query string is faulty (an unknown parameter, format or member of `fields`).", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 406, description = "None of JSON, CSV, MATLAB or the Flixan listing is acceptable.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 412, description = "`If-None-Match` names this result: a POST is not answered 304 (RFC 9110 section 13.1.2).", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The request breaks the schema or the rules (every fault in `errors`), or is rank deficient (diagnostics and `unreachable` directions).", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_mixing(
    State(state): State<AppState>,
    representation: Representation,
    coding: Coding,
    if_none_match: IfNoneMatch,
    JsonBody(body): JsonBody,
) -> Result<Response, AppError> {
    state
        .service
        .mixing(&body, representation, coding, &if_none_match)
        .await
}

/// The POST operation of one text rendering of the mixing logic, and its GET by key.
macro_rules! text_operations {
    ($post:ident, $get:ident, $format:expr, $name:literal, $media:literal, $marker:ty, $what:literal, $etag:literal) => {
        #[doc = concat!("Computes the mixing logic as ", $what, " (`", $media, "`).")]
        ///
        /// The same computation and cache as `POST /v1/mixing`, answered in this one
        /// representation, so that a generated client decodes it as text. It takes no query
        /// parameter.
        #[utoipa::path(
            post,
            path = concat!("/v1/mixing/", $name),
            tag = "mixing",
            params(IfNoneMatchParam),
            request_body(content = MixingRequest, content_type = "application/json",
                         description = "The v1 mixing request."),
            responses(
                (status = 200, description = concat!("The mixing logic as ", $what, "."),
                 body = String, content_type = $media,
                 headers(
                     ("ETag" = String, description = $etag),
                     ("X-Cache" = String, description = "`hit` or `miss`."),
                 )),
                (status = 400, description = "The body is not JSON, or the request has a query string.", body = ProblemDocument, content_type = "application/problem+json"),
                (status = 406, description = concat!("`Accept` admits no `", $media, "`."), body = ProblemDocument, content_type = "application/problem+json"),
                (status = 412, description = "`If-None-Match` names this result (RFC 9110 section 13.1.2).", body = ProblemDocument, content_type = "application/problem+json"),
                (status = 422, description = "The request breaks the schema or the rules, or is rank deficient.", body = ProblemDocument, content_type = "application/problem+json"),
            ),
        )]
        pub async fn $post(
            State(state): State<AppState>,
            _: NoQuery,
            _: Answers<$marker>,
            coding: Coding,
            if_none_match: IfNoneMatch,
            JsonBody(body): JsonBody,
        ) -> Result<Response, AppError> {
            state
                .service
                .mixing(&body, Representation::Text($format), coding, &if_none_match)
                .await
        }

        #[doc = concat!("Fetches a cached result again as ", $what, " (`", $media, "`).")]
        #[utoipa::path(
            get,
            path = concat!("/v1/mixing/{cache_key}/", $name),
            tag = "mixing",
            params(CacheKeyParam, IfNoneMatchParam),
            responses(
                (status = 200, description = concat!("The cached result as ", $what, "."),
                 body = String, content_type = $media,
                 headers(
                     ("ETag" = String, description = $etag),
                     ("X-Cache" = String, description = "Always `hit`."),
                 )),
                (status = 304, description = "The result named by `If-None-Match` is unchanged: no content.",
                 headers(("ETag" = String, description = "The result's entity tag."))),
                (status = 400, description = "The request has a query string.", body = ProblemDocument, content_type = "application/problem+json"),
                (status = 404, description = "No result is cached under this key (or no longer).", body = ProblemDocument, content_type = "application/problem+json"),
                (status = 406, description = concat!("`Accept` admits no `", $media, "`."), body = ProblemDocument, content_type = "application/problem+json"),
            ),
        )]
        pub async fn $get(
            State(state): State<AppState>,
            KeyPath(key): KeyPath,
            _: NoQuery,
            _: Answers<$marker>,
            coding: Coding,
            if_none_match: IfNoneMatch,
        ) -> Result<Response, AppError> {
            state
                .service
                .cached(key, Representation::Text($format), coding, &if_none_match)
                .await
        }
    };
}

text_operations!(
    post_mixing_csv,
    get_mixing_csv,
    TextFormat::Csv,
    "csv",
    "text/csv",
    CsvMedia,
    "a labelled CSV table of Kmix",
    "The JSON answer's tag (the `cache_key` and its heading's hash) with `-csv`, quoted (and `-gzip` for a gzip body)."
);
text_operations!(
    post_mixing_matlab,
    get_mixing_matlab,
    TextFormat::Matlab,
    "matlab",
    "text/x-matlab",
    MatlabMedia,
    "a MATLAB assignment",
    "The JSON answer's tag (the `cache_key` and its heading's hash) with `-matlab`, quoted (and `-gzip` for a gzip body)."
);
text_operations!(
    post_mixing_flixan,
    get_mixing_flixan,
    TextFormat::Flixan,
    "flixan",
    "text/plain",
    FlixanMedia,
    "the Flixan gain-matrix listing",
    "The JSON answer's tag (the `cache_key` and its heading's hash) with `-flixan`, quoted (and `-gzip` for a gzip body)."
);

/// Fetches a cached result again by its `cache_key`, as JSON, under the name and title of
/// the request that computed it; the text renderings are at `/v1/mixing/{cache_key}/csv`,
/// `/matlab` and `/flixan`. `?fields=` selects the members of the result.
#[utoipa::path(
    get,
    path = "/v1/mixing/{cache_key}",
    tag = "mixing",
    params(CacheKeyParam, ResultFieldsParam, IfNoneMatchParam),
    responses(
        (status = 200, description = "The cached result.", body = MixingResponse,
         headers(
             ("ETag" = String, description = "The `cache_key`, `-` and eight hex digits of a hash of the answer's name and title, and `-fields-` with the members of a selection, quoted (`-gzip` appended inside the quotes for a gzip body): answers that differ only in their heading have their own tags. Weak (`W/` before the quotes) when the answer has its `cached` member, which reads false when the result is computed and true when it is served again."),
             ("X-Cache" = String, description = "Always `hit`."),
         )),
        (status = 304, description = "The result named by `If-None-Match` is unchanged: no content.",
         headers(("ETag" = String, description = "The result's entity tag."))),
        (status = 400, description = "The query string is faulty (an unknown parameter, format or member of `fields`).", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 404, description = "No result is cached under this key (or no longer).", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 406, description = "None of JSON, CSV, MATLAB or the Flixan listing is acceptable.", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn get_mixing(
    State(state): State<AppState>,
    KeyPath(key): KeyPath,
    representation: Representation,
    coding: Coding,
    if_none_match: IfNoneMatch,
) -> Result<Response, AppError> {
    state
        .service
        .cached(key, representation, coding, &if_none_match)
        .await
}

/// The `{cache_key}` path parameter.
#[derive(Debug, utoipa::IntoParams)]
#[into_params(parameter_in = Path)]
pub struct CacheKeyParam {
    /// The `cache_key` of an earlier result: 64 lowercase hex digits.
    #[param(pattern = "^[0-9a-f]{64}$")]
    pub cache_key: String,
}

/// The `fields` query parameter of a result.
#[derive(Debug, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ResultFieldsParam {
    /// Comma-separated top-level members of the JSON result to send, e.g.
    /// `matrix,diagnostics` (`cache_key` is always sent): name, title, dofs, inputs, outputs,
    /// matrix, normalized_matrix, effectiveness, diagnostics, warnings, saturation,
    /// reconfiguration, cached. An unknown member is a 400 naming it.
    pub fields: Option<String>,
}

/// The `fields` query parameter of a batch.
#[derive(Debug, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct PointFieldsParam {
    /// Comma-separated members of each point to send, e.g. `matrix,diagnostics` (`t` and
    /// `cache_key` always, `error` on a refused point): t, cache_key, cached, dofs, outputs,
    /// matrix, diagnostics, warnings, reconfiguration, continuity, error. An unknown member
    /// is a 400 naming it.
    pub fields: Option<String>,
}

/// The `If-None-Match` request header.
#[derive(Debug, utoipa::IntoParams)]
#[into_params(parameter_in = Header)]
pub struct IfNoneMatchParam {
    /// Entity tags of results received before, exactly as their `ETag` gave them (such as
    /// `W/"<cache_key>-<8 hex digits>"`; compared weakly), or `*`: any current result, one
    /// that is cached. On GET, a match is answered 304 without content; on POST, 412 (RFC
    /// 9110 section 13.1.2).
    #[param(rename = "If-None-Match")]
    pub if_none_match: Option<String>,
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
        (status = 400, description = "The body is not JSON, or the request has a query string.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` admits no JSON.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The request breaks the schema or the rules, or is rank deficient.", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_saturation(
    State(state): State<AppState>,
    _: NoQuery,
    _: Answers<JsonMedia>,
    Checked(problem): Checked<SaturationRequest>,
) -> Result<Json<SaturationResponse>, AppError> {
    state.service.saturation(&problem)
}

/// Allocates demands inside every effector limit by the chosen method.
///
/// Per demand: the commands (output-row order, rad or fraction), the accelerations they
/// achieve, the error, the saturated effectors, the iterations and whether the demand was
/// attainable at all; with the attainable accelerations of the vehicle per DOF (and for 2 or
/// 3 DOFs the attainable area or volume) unless `options.check_attainability` is false. Failures and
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
        (status = 400, description = "The body is not JSON, or the request has a query string.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` admits no JSON.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The request breaks the schema or the rules (failures at `/failures/INDEX/FIELD`, weights at `/options/effector_weights/NAME`), or the effectors left are rank deficient.", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_allocate(
    State(state): State<AppState>,
    _: NoQuery,
    _: Answers<JsonMedia>,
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
        (status = 400, description = "The body is not JSON, or the request has a query string.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` admits no JSON.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The request breaks the schema or the rules, or the intact vehicle is rank deficient.", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_failures(
    State(state): State<AppState>,
    _: NoQuery,
    _: Answers<JsonMedia>,
    Checked(problem): Checked<FailureWhatIfRequest>,
) -> Result<Json<FailureWhatIfResponse>, AppError> {
    state.service.failures(&problem)
}

/// Computes the mixing logic at every point of a trajectory, in one request.
///
/// The points are RFC 7386 merge patches of a base vehicle (`points`, each with its own
/// `failures` if it states them) or full vehicles (`vehicles`), in strictly increasing
/// time. Each goes through the same flight-condition cache as a single request, in parallel
/// across cores; the answer comes in request order, streamed as one JSON document
/// (`POST /v1/mixing/batch/ndjson` streams one line per point instead, and
/// `POST /v1/mixing/batch/csv` one row per point and output). Memory stays bounded whatever
/// the batch size. `?fields=` selects the members of each point (`t` and `cache_key` always
/// stay, `error` always appears on a refused point). A refused point carries its problem
/// (pointers inside that point) and spares the others. Each point after the first carries
/// its continuity with the one before; the summary gives per DOF the least authority over
/// the trajectory, the worst conditioning, the points flagged per kind and the cache
/// accounting (hits + misses + refused = points). At most 100,000 points: a longer body is
/// refused before its points are built.
///
/// For curl, `?format=` (`json`, `ndjson`, `csv`) and `Accept` still select the lines or
/// the table here; generated clients use the NDJSON and CSV operations, since a generator
/// gives an operation one decoder. Unknown query parameters and values are refused (400).
#[utoipa::path(
    post,
    path = "/v1/mixing/batch",
    tag = "mixing",
    params(PointFieldsParam),
    request_body(content = BatchRequest, content_type = "application/json",
                 description = "A base request and its trajectory."),
    responses(
        (status = 200, description = "One result per point, in order, and a summary.", body = BatchResponse),
        (status = 400, description = "The body is not JSON, or the query string is faulty (an unknown parameter, format or member of `fields`).", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 406, description = "None of JSON, NDJSON or CSV is acceptable.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The batch breaks the schema or its own rules: more than 100,000 points, times not strictly increasing (a single faulty point does not: it is answered in place).", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_batch(
    State(state): State<AppState>,
    framing: Framing,
    CheckedBatch(batch): CheckedBatch,
) -> Response {
    batch::respond(state.service.clone(), batch, framing)
}

/// Computes the mixing logic at every point of a trajectory, streamed as NDJSON.
///
/// The same batch as `POST /v1/mixing/batch`, one JSON document per line: each point in
/// order (a `PointDocument`, the members `?fields=` selects), then one `BatchSummaryLine`.
/// Memory stays bounded whatever the batch size. The body is declared a string: a client
/// reads it as text and parses each line into those schemas.
#[utoipa::path(
    post,
    path = "/v1/mixing/batch/ndjson",
    tag = "mixing",
    params(PointFieldsParam),
    request_body(content = BatchRequest, content_type = "application/json",
                 description = "A base request and its trajectory."),
    responses(
        (status = 200, description = "One `PointDocument` per line, in order, then a `BatchSummaryLine`.",
         body = String, content_type = "application/x-ndjson"),
        (status = 400, description = "The body is not JSON, or the query string is faulty (an unknown parameter or member of `fields`).", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` admits no `application/x-ndjson`.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The batch breaks the schema or its own rules: more than 100,000 points, times not strictly increasing (a single faulty point does not: it is answered in place).", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_batch_ndjson(
    State(state): State<AppState>,
    PointFields(fields): PointFields,
    _: Answers<NdJsonMedia>,
    CheckedBatch(batch): CheckedBatch,
) -> Response {
    batch::respond(state.service.clone(), batch, Framing::NdJson(fields))
}

/// Computes the mixing logic at every point of a trajectory, as a CSV table.
///
/// The same batch as `POST /v1/mixing/batch`, one row per point and output:
/// `t,output,status,<dofs>,error`, the DOF columns in canonical order; `status` is
/// `active`, `failed` (by the point's failures) or `off` (an engine at zero thrust, whose
/// gains are 0). A refused point is one row with empty output, status and gains and its
/// problem (status, title, detail, each fault at its pointer) in `error`. The table carries the matrices only: no continuity and no summary.
/// It takes no query parameter.
#[utoipa::path(
    post,
    path = "/v1/mixing/batch/csv",
    tag = "mixing",
    request_body(content = BatchRequest, content_type = "application/json",
                 description = "A base request and its trajectory."),
    responses(
        (status = 200, description = "One row per point and output, in order.",
         body = String, content_type = "text/csv"),
        (status = 400, description = "The body is not JSON, or the request has a query string.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` admits no `text/csv`.", body = ProblemDocument, content_type = "application/problem+json"),
        (status = 422, description = "The batch breaks the schema or its own rules (a single faulty point does not: it is answered in place).", body = ProblemDocument, content_type = "application/problem+json"),
    ),
)]
pub async fn post_batch_csv(
    State(state): State<AppState>,
    _: NoQuery,
    _: Answers<CsvMedia>,
    CheckedBatch(batch): CheckedBatch,
) -> Response {
    batch::respond(state.service.clone(), batch, Framing::Csv)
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
    responses((status = 200, description = "The OpenMetrics text exposition (Prometheus scrapes it).",
               body = String, content_type = "application/openmetrics-text")))]
pub async fn metrics(State(state): State<AppState>) -> Result<Response, AppError> {
    let text = state
        .metrics
        .render()
        .map_err(|error| AppError::Internal(format!("metrics exposition: {error}")))?;
    Ok(([(header::CONTENT_TYPE, super::metrics::CONTENT_TYPE)], text).into_response())
}

/// Every path that is no route.
pub async fn not_found() -> AppError {
    AppError::NotFound("no such route; see /openapi.json".to_string())
}

/// Every method a route does not answer.
pub async fn method_not_allowed() -> AppError {
    AppError::MethodNotAllowed
}
