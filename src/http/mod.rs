//! The HTTP service: the router with its middleware, shared by `mixlogic serve` and the
//! tests, and the OpenAPI spec derived from it.
//!
//! - [`handlers`]: thin route handlers.
//! - [`extract`]: body, representation, path and precondition extractors.
//! - [`service`]: the engine behind the cache, and the responses it makes.
//! - [`error`]: [`AppError`], the one error type, as RFC 9457 problem documents.
//! - [`examples`]: the request examples of the OpenAPI spec.
//! - [`metrics`]: request metrics and the Prometheus exposition.
//! - [`openapi`]: the spec utoipa derives, refined where utoipa cannot say it.

pub mod batch;
pub mod coding;
pub mod error;
pub mod examples;
pub mod extract;
pub mod handlers;
pub mod metrics;
pub mod openapi;
pub mod service;

pub use error::AppError;

use crate::cache::ResultCache;
use crate::config::Config;
use axum::Router;
use axum::error_handling::HandleErrorLayer;
use axum::http::{HeaderName, HeaderValue, Method, Request, header};
use axum::response::IntoResponse;
use metrics::Metrics;
use service::{MixingService, X_CACHE};
use std::sync::Arc;
use tower::ServiceBuilder;
use tower::limit::GlobalConcurrencyLimitLayer;
use tower::load_shed::LoadShedLayer;
use tower::load_shed::error::Overloaded;
use tower::timeout::TimeoutLayer;
use tower::timeout::error::Elapsed;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::compression::CompressionLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::decompression::RequestDecompressionLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::{DefaultOnFailure, DefaultOnResponse, TraceLayer};
use utoipa::OpenApi;
use utoipa::openapi::example::ExampleBuilder;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use utoipa_swagger_ui::SwaggerUi;

/// What every handler can reach.
#[derive(Debug, Clone)]
pub struct AppState {
    /// The engine behind the cache.
    pub service: MixingService,
    /// Request metrics.
    pub metrics: Arc<Metrics>,
    /// Largest accepted request body, bytes.
    pub body_limit_bytes: usize,
    /// Largest accepted batch request body, bytes.
    pub batch_body_limit_bytes: usize,
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "mixlogic",
        description = "Flight-vehicle mixing-logic (control-allocation) matrices after Flixan's \
                       effector combination logic. Units are the caller's but consistent; \
                       angles in degrees in requests, commands in radians or fractions of \
                       nominal thrust in results. Every error is an RFC 9457 \
                       `application/problem+json` document, with one exception: a request \
                       the HTTP parser cannot read (a malformed request line or header, a bad \
                       Content-Length) is answered by the server's HTTP layer itself with a \
                       400 (or 431 for headers too large) and no content, before any route. \
                       Request bodies may be gzip (`Content-Encoding: gzip`); every body \
                       limit holds after decompression. Each representation of a result is \
                       an operation of its own, so that every generated client decodes every \
                       answer into its declared type."
    ),
    tags(
        (name = "mixing", description = "Mixing-logic matrices and saturation checks."),
        (name = "allocation", description = "Constrained allocation inside every limit, attainable accelerations and failure what-ifs."),
        (name = "operations", description = "Health, readiness and metrics."),
    )
)]
struct ApiDoc;

/// The routes and the OpenAPI spec utoipa derives from them, with the shipped examples as
/// request examples of `POST /v1/mixing`: the API routes, and apart from them the probes
/// and metrics, which no load limit may refuse.
fn api() -> (Router<AppState>, Router<AppState>, utoipa::openapi::OpenApi) {
    let (router, mut spec) = OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(handlers::post_mixing))
        .routes(routes!(handlers::post_mixing_csv))
        .routes(routes!(handlers::post_mixing_matlab))
        .routes(routes!(handlers::post_mixing_flixan))
        .routes(routes!(handlers::get_mixing))
        .routes(routes!(handlers::get_mixing_csv))
        .routes(routes!(handlers::get_mixing_matlab))
        .routes(routes!(handlers::get_mixing_flixan))
        .routes(routes!(handlers::post_saturation))
        .routes(routes!(handlers::post_batch))
        .routes(routes!(handlers::post_batch_ndjson))
        .routes(routes!(handlers::post_batch_csv))
        .routes(routes!(handlers::post_failures))
        .routes(routes!(handlers::post_allocate))
        .split_for_parts();
    let (probes, probes_spec) = OpenApiRouter::new()
        .routes(routes!(handlers::healthz))
        .routes(routes!(handlers::readyz))
        .routes(routes!(handlers::metrics))
        .split_for_parts();
    spec.merge(probes_spec);
    let body = spec
        .paths
        .paths
        .get_mut("/v1/mixing")
        .and_then(|item| item.post.as_mut())
        .and_then(|operation| match operation.request_body.as_mut() {
            Some(utoipa::openapi::RefOr::T(body)) => body.content.get_mut("application/json"),
            _ => None,
        })
        .and_then(|content| match content {
            utoipa::openapi::RefOr::T(content) => Some(content),
            utoipa::openapi::RefOr::Ref(_) => None,
        });
    if let Some(content) = body {
        for (name, text) in examples::REQUEST_EXAMPLES {
            let value: serde_json::Value = serde_json::from_str(text).unwrap_or_default();
            let summary = value["vehicle"]["title"]
                .as_str()
                .unwrap_or(name)
                .to_string();
            content.examples.insert(
                name.to_string(),
                ExampleBuilder::new()
                    .summary(summary)
                    .value(Some(value))
                    .build()
                    .into(),
            );
        }
    }
    (router, probes, spec)
}

/// The spec as utoipa derives it from the router, before [`openapi::refine`].
pub fn derived_openapi() -> utoipa::openapi::OpenApi {
    api().2
}

/// The OpenAPI spec of the service.
pub fn openapi() -> serde_json::Value {
    openapi::refine(derived_openapi())
}

/// The OpenAPI spec as committed in `openapi/openapi.json`: pretty JSON and a final newline.
pub fn openapi_json() -> Result<String, serde_json::Error> {
    let mut text = serde_json::to_string_pretty(&openapi())?;
    text.push('\n');
    Ok(text)
}

/// The service's router: the API, `/openapi.json`, `/docs` (Swagger UI, assets built in),
/// problem-document fallbacks for unknown routes and methods, and the middleware.
pub fn app(config: &Config) -> Router {
    let service = MixingService::new(ResultCache::new(config.cache));
    let scraped = service.clone();
    let state = AppState {
        metrics: Arc::new(Metrics::new(move || scraped.cache().snapshot())),
        service,
        body_limit_bytes: config.body_limit_bytes,
        batch_body_limit_bytes: config.batch_body_limit_bytes,
    };
    let (router, probes, spec) = api();
    let spec = openapi::refine(spec);
    let x_request_id = HeaderName::from_static("x-request-id");
    let middleware = ServiceBuilder::new()
        .layer(SetRequestIdLayer::new(
            x_request_id.clone(),
            MakeRequestUuid,
        ))
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(|request: &Request<_>| {
                    let request_id = request
                        .headers()
                        .get("x-request-id")
                        .and_then(|value| value.to_str().ok())
                        .unwrap_or("");
                    tracing::info_span!(
                        "request",
                        method = %request.method(),
                        uri = %request.uri(),
                        request_id
                    )
                })
                .on_response(DefaultOnResponse::new().level(tracing::Level::INFO))
                // A 5xx is logged at WARN: a 503 is load shedding doing its job, and a 500 is
                // logged with its cause at ERROR where it is made (`AppError::Internal`).
                .on_failure(DefaultOnFailure::new().level(tracing::Level::WARN)),
        )
        .layer(PropagateRequestIdLayer::new(x_request_id.clone()))
        .option_layer(cors(&config.cors_allow_origins, &x_request_id))
        .map_response(coding::tag_by_coding)
        .layer(CompressionLayer::new())
        // A gzip body is read decompressed, so the body limit holds after decompression; any
        // other coding reaches the body extractor, which refuses it.
        .map_request(coding::lower_content_coding)
        .layer(RequestDecompressionLayer::new().pass_through_unaccepted(true))
        .map_request(|request: Request<_>| request.map(axum::body::Body::new))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            metrics::track,
        ))
        .layer(CatchPanicLayer::custom(|_| {
            AppError::Internal("a handler panicked".to_string()).into_response()
        }));
    // Load shedding, the concurrency limit and the request timeout apply to the API and the
    // docs, never to the probes: a liveness probe refused under load would restart a busy
    // but healthy replica.
    let limits = ServiceBuilder::new()
        .layer(HandleErrorLayer::new(|error: tower::BoxError| async move {
            if error.is::<Overloaded>() {
                AppError::Overloaded
            } else if error.is::<Elapsed>() {
                AppError::Timeout
            } else {
                AppError::Internal(format!("middleware: {error}"))
            }
        }))
        .layer(LoadShedLayer::new())
        .layer(GlobalConcurrencyLimitLayer::new(
            config.max_concurrent_requests,
        ))
        .layer(TimeoutLayer::new(config.request_timeout));
    router
        .merge(SwaggerUi::new("/docs").external_url_unchecked("/openapi.json", spec))
        .layer(limits)
        .merge(probes)
        .fallback(handlers::not_found)
        .method_not_allowed_fallback(handlers::method_not_allowed)
        .layer(middleware)
        .with_state(state)
}

/// The CORS layer for `origins` (`*`: any); none when no origin is allowed.
fn cors(origins: &[String], x_request_id: &HeaderName) -> Option<CorsLayer> {
    if origins.is_empty() {
        return None;
    }
    let allow = if origins.iter().any(|origin| origin == "*") {
        AllowOrigin::any()
    } else {
        AllowOrigin::list(origins.iter().filter_map(|origin| {
            let value = HeaderValue::from_str(origin);
            if value.is_err() {
                tracing::warn!(%origin, "ignoring a CORS origin that is no header value");
            }
            value.ok()
        }))
    };
    Some(
        CorsLayer::new()
            .allow_origin(allow)
            .allow_methods([Method::GET, Method::POST])
            .allow_headers([
                header::CONTENT_TYPE,
                header::CONTENT_ENCODING,
                header::ACCEPT,
                header::IF_NONE_MATCH,
                x_request_id.clone(),
            ])
            .expose_headers([
                header::ETAG,
                X_CACHE,
                x_request_id.clone(),
                header::RETRY_AFTER,
                header::ALLOW,
            ]),
    )
}
