//! Between the handlers and the engine: computes or fetches a result through the cache and
//! writes it in the negotiated representation with its cache headers.

use super::coding::Coding;
use super::error::AppError;
use super::extract::{IfNoneMatch, Representation};
use crate::cache::{BodyDigest, CacheKey, CachedResult, Lookup, ResultCache};
use crate::wire::parse::parse_checked;
use crate::wire::request::MixingRequest;
use crate::wire::response::allocation::{AllocateResponse, FailureWhatIfResponse};
use crate::wire::response::mixing::SaturationResponse;
use crate::wire::response::writer::write_result_document;
use axum::Json;
use axum::body::Body;
use axum::http::{HeaderName, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use bytes::Bytes;
use http_body::{Frame, SizeHint};
use mixlogic_core::allocation::problem::{
    AllocateError, AllocationProblem, WhatIfProblem, allocate, what_if,
};
use mixlogic_core::mixing::MixingError;
use mixlogic_core::{MixingProblem, compute};
use std::convert::Infallible;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};

/// `X-Cache`: `hit` or `miss`.
pub const X_CACHE: HeaderName = HeaderName::from_static("x-cache");

/// The results service: the engine behind the cache.
///
/// Every request clones the state that holds it several times (middleware, extractors), and
/// a clone of the cache touches fifteen reference counts shared by all workers; behind an
/// `Arc`, one.
#[derive(Debug, Clone)]
pub struct MixingService {
    cache: Arc<ResultCache<CachedResult>>,
}

impl MixingService {
    /// A service over `cache`.
    pub fn new(cache: ResultCache<CachedResult>) -> Self {
        Self {
            cache: Arc::new(cache),
        }
    }

    /// The cache, for its metrics.
    pub fn cache(&self) -> &ResultCache<CachedResult> {
        &self.cache
    }

    /// The result of the mixing request `body` in `representation`, from the cache or
    /// computed once; 412 when `if_none_match` names it already (RFC 9110 section 13.1.2:
    /// a POST is not answered 304).
    ///
    /// A body whose result was served from the cache before (byte for byte the same body) is
    /// not parsed again: its digest names its key. A body is remembered from its second
    /// request on, when its result is a hit: most bodies are new flight conditions sent once,
    /// and remembering each of those would evict a remembered body per request.
    pub async fn mixing(
        &self,
        body: &[u8],
        representation: Representation,
        coding: Coding,
        if_none_match: &IfNoneMatch,
    ) -> Result<Response, AppError> {
        let digest = BodyDigest::of(body);
        if let Some(key) = self.cache.key_of_body(&digest) {
            let etag = entity_tag(&key, representation, coding);
            if if_none_match.matches(&etag) {
                return Err(AppError::PreconditionFailed);
            }
            if let Some(result) = self.cache.hit(&key) {
                return represent(&key, &result, true, representation, etag);
            }
        }
        let problem = parse_checked::<MixingRequest>(body)?;
        let key = CacheKey::of(&problem);
        let etag = entity_tag(&key, representation, coding);
        if if_none_match.matches(&etag) {
            return Err(AppError::PreconditionFailed);
        }
        let lookup = self
            .cache
            .get_or_compute(key, || compute_entry(&problem))
            .await?;
        let (result, cached) = lookup.into_parts();
        if cached {
            self.cache.remember_body(digest, key);
        }
        represent(&key, &result, cached, representation, etag)
    }

    /// The cached result under `key` in `representation`, or 404.
    pub async fn cached(
        &self,
        key: CacheKey,
        representation: Representation,
        coding: Coding,
        if_none_match: &IfNoneMatch,
    ) -> Result<Response, AppError> {
        let result = self.cache.get(&key).ok_or_else(|| {
            AppError::NotFound(format!("no result is cached under {key} (or no longer)"))
        })?;
        let etag = entity_tag(&key, representation, coding);
        if if_none_match.matches(&etag) {
            return Ok(not_modified(&etag));
        }
        represent(&key, &result, true, representation, etag)
    }

    /// The cached result of `problem`, or the one computed for it now (once, however many
    /// ask at the same time), with its key. A refusal (rank deficiency) comes with the key.
    pub async fn lookup(
        &self,
        problem: &MixingProblem,
    ) -> Result<(CacheKey, Lookup<CachedResult>), (CacheKey, MixingError)> {
        let key = CacheKey::of(problem);
        match self
            .cache
            .get_or_compute(key, || compute_entry(problem))
            .await
        {
            Ok(lookup) => Ok((key, lookup)),
            Err(error) => Err((key, error)),
        }
    }

    /// The saturation checks of `problem`'s demands; not cached, as a saturation request is
    /// usually one of a kind.
    pub fn saturation(
        &self,
        problem: &MixingProblem,
    ) -> Result<Json<SaturationResponse>, AppError> {
        let report = compute(problem)?;
        Ok(Json(SaturationResponse::new(&report)))
    }

    /// The allocations of `problem`'s demands; not cached, like saturation checks.
    pub fn allocate(
        &self,
        problem: &AllocationProblem,
    ) -> Result<Json<AllocateResponse>, AppError> {
        let report = allocate(problem).map_err(|error| match error {
            AllocateError::Mixing(error) => AppError::from(error),
            AllocateError::Allocation(error) => AppError::Internal(error.to_string()),
        })?;
        Ok(Json(AllocateResponse::new(
            &report,
            problem.problem.adjustments.is_some(),
        )))
    }

    /// Every failure case of `problem`'s vehicle, worst first; not cached.
    pub fn failures(
        &self,
        problem: &WhatIfProblem,
    ) -> Result<Json<FailureWhatIfResponse>, AppError> {
        let dofs = problem.problem.dofs;
        let cases = what_if(problem)?;
        Ok(Json(FailureWhatIfResponse::new(dofs, &cases)))
    }
}

/// The cache entry of `problem`. A computation takes microseconds, less than handing it to a
/// blocking thread would cost, so it runs inline on the async worker without stalling it.
fn compute_entry(problem: &MixingProblem) -> Result<CachedResult, MixingError> {
    compute(problem).map(CachedResult::new)
}

/// The entity tag of a result's representation: the cache key for JSON, the key and the
/// format's name for a text rendering, and `-gzip` for a gzip body.
fn entity_tag(key: &CacheKey, representation: Representation, coding: Coding) -> String {
    coding.tag(&match representation {
        Representation::Json => format!("\"{key}\""),
        Representation::Text(_) => format!("\"{key}-{}\"", representation.name()),
    })
}

fn not_modified(etag: &str) -> Response {
    let mut response = StatusCode::NOT_MODIFIED.into_response();
    set_entity_headers(&mut response, etag);
    response
}

fn set_entity_headers(response: &mut Response, etag: &str) {
    let headers = response.headers_mut();
    if let Ok(value) = HeaderValue::from_str(etag) {
        headers.insert(header::ETAG, value);
    }
    headers.insert(
        header::VARY,
        HeaderValue::from_static("accept, accept-encoding"),
    );
}

fn represent(
    key: &CacheKey,
    result: &Arc<CachedResult>,
    cached: bool,
    representation: Representation,
    etag: String,
) -> Result<Response, AppError> {
    let (content_type, body) = match representation {
        Representation::Json => {
            let document = result
                .document(write_result_document)
                .map_err(|error| AppError::Internal(format!("result document: {error}")))?;
            (
                "application/json",
                Body::new(with_cache_fields(document, key, cached)),
            )
        }
        Representation::Text(format) => (
            match format {
                mixlogic_core::format::TextFormat::Csv => "text/csv; charset=utf-8",
                mixlogic_core::format::TextFormat::Matlab => "text/x-matlab; charset=utf-8",
                mixlogic_core::format::TextFormat::Flixan => "text/plain; charset=utf-8",
            },
            Body::from(format.render(&result.report)),
        ),
    };
    let mut response = ([(header::CONTENT_TYPE, content_type)], body).into_response();
    set_entity_headers(&mut response, &etag);
    response.headers_mut().insert(
        X_CACHE,
        HeaderValue::from_static(if cached { "hit" } else { "miss" }),
    );
    Ok(response)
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

impl http_body::Body for DocumentBody {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::http::examples::REQUEST_EXAMPLES;
    use crate::wire::parse::parse_problem;
    use crate::wire::response::mixing::{MixingDocument, MixingResponse};
    use http_body_util::BodyExt;
    use serde_json::Value;

    #[tokio::test]
    async fn the_stored_body_equals_the_response_schema() {
        for (name, request) in REQUEST_EXAMPLES {
            let problem = parse_problem::<MixingRequest>(request.as_bytes()).expect(name);
            let report = compute(&problem).expect(name);
            let key = CacheKey::of(&problem);
            let document = Bytes::from(serde_json::to_vec(&MixingDocument::new(&report)).unwrap());
            for cached in [false, true] {
                let body = with_cache_fields(&document, &key, cached);
                let length = http_body::Body::size_hint(&body).exact();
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
}
