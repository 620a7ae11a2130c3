//! Between the handlers and the engine: computes or fetches a result through the cache and
//! writes it in the negotiated representation with its cache headers.

use super::coding::Coding;
use super::error::AppError;
use super::extract::{IfNoneMatch, Representation};
use crate::cache::{CacheKey, CachedResult, Lookup, ResultCache};
use crate::wire::parse::parse_checked;
use crate::wire::request::MixingRequest;
use crate::wire::response::allocation::{AllocateResponse, FailureWhatIfResponse};
use crate::wire::response::fields::{Fields, Members as _, ResultMember};
use crate::wire::response::mixing::SaturationResponse;
use crate::wire::response::writer::{write_members, write_result_document};
use axum::Json;
use axum::body::Body;
use axum::http::{HeaderName, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use bytes::Bytes;
use http_body::{Frame, SizeHint};
use mixlogic_core::allocation::problem::{
    AllocateError, AllocationProblem, WhatIfProblem, allocate, what_if,
};
use mixlogic_core::effectiveness::Output;
use mixlogic_core::format::Heading;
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
    cache: Arc<ResultCache<CachedResult, Remembered>>,
}

impl MixingService {
    /// A service over `cache`.
    pub fn new(cache: ResultCache<CachedResult, Remembered>) -> Self {
        Self {
            cache: Arc::new(cache),
        }
    }

    /// The cache, for its metrics.
    pub fn cache(&self) -> &ResultCache<CachedResult, Remembered> {
        &self.cache
    }

    /// The result of the mixing request `body` in `representation`, from the cache or
    /// computed once, under the request's own name and title; 412 when `if_none_match`
    /// names it already (RFC 9110 section 13.1.2: a POST is not answered 304).
    ///
    /// A body whose result was served from the cache before (byte for byte the same body) is
    /// not parsed again: the cache keeps it, with its key and its heading. A body is
    /// remembered from its second request on, when its result is a hit: most bodies are new
    /// flight conditions sent once, and remembering each of those would evict a remembered
    /// body per request.
    pub async fn mixing(
        &self,
        body: &[u8],
        representation: Representation,
        coding: Coding,
        if_none_match: &IfNoneMatch,
    ) -> Result<Response, AppError> {
        if let Some(Remembered {
            key,
            heading,
            heading_tag,
        }) = self.cache.remembered_body(body)
        {
            let etag = entity_tag(&key, &heading_tag, representation, coding);
            if if_none_match.matches(&etag, || self.cache.contains(&key)) {
                return Err(AppError::PreconditionFailed);
            }
            if let Some(result) = self.cache.hit(&key) {
                return represent(
                    &self.cache,
                    &key,
                    &result,
                    &heading,
                    true,
                    representation,
                    etag,
                );
            }
        }
        let problem = parse_checked::<MixingRequest>(body)?;
        let key = CacheKey::of(&problem);
        let heading_tag = HeadingTag::of(&problem.name, &problem.title);
        let etag = entity_tag(&key, &heading_tag, representation, coding);
        if if_none_match.matches(&etag, || self.cache.contains(&key)) {
            return Err(AppError::PreconditionFailed);
        }
        let lookup = self
            .cache
            .get_or_compute(key, || compute_entry(&problem))
            .await?;
        let (result, cached) = lookup.into_parts();
        // The request's own heading, moved out of the problem it is done with.
        let heading = Heading {
            name: problem.name,
            title: problem.title,
        };
        let response = represent(
            &self.cache,
            &key,
            &result,
            &heading,
            cached,
            representation,
            etag,
        );
        if cached {
            let heading = Arc::new(heading);
            self.cache.remember_body(
                body,
                Remembered {
                    key,
                    heading,
                    heading_tag,
                },
            );
        }
        response
    }

    /// The cached result under `key` in `representation`, or 404; under the name and title
    /// of the request that computed it.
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
        let heading = &result.heading;
        let heading_tag = HeadingTag::of(&heading.name, &heading.title);
        let etag = entity_tag(&key, &heading_tag, representation, coding);
        if if_none_match.matches(&etag, || true) {
            return Ok(not_modified(&etag));
        }
        represent(
            &self.cache,
            &key,
            &result,
            &result.heading,
            true,
            representation,
            etag,
        )
    }

    /// Whether a result is cached under `key` now (not counted as a hit).
    pub fn is_cached(&self, key: &CacheKey) -> bool {
        self.cache.contains(key)
    }

    /// The cached result of `problem`, whose key is `key`, or the one computed for it now
    /// (once, however many ask at the same time). A result computed now whose outputs equal
    /// `outputs` holds those instead of its own list: the points of a trajectory mostly
    /// have the same outputs, and one list is a third of a `multi_boost_6dof` entry.
    pub async fn lookup(
        &self,
        key: CacheKey,
        problem: &MixingProblem,
        outputs: Option<&Arc<[Output]>>,
    ) -> Result<Lookup<CachedResult>, MixingError> {
        self.cache
            .get_or_compute(key, || {
                compute_entry(problem).map(|mut entry| {
                    if let Some(outputs) = outputs {
                        entry.report.mixing.effectiveness.share_outputs(outputs);
                    }
                    entry
                })
            })
            .await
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
        Ok(Json(AllocateResponse::new(&report)))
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

/// What a request body seen before names: its key, its heading and the heading's part of
/// the entity tag.
#[derive(Debug, Clone)]
pub struct Remembered {
    key: CacheKey,
    heading: Arc<Heading>,
    heading_tag: HeadingTag,
}

/// Eight hex digits of a BLAKE3 hash of a heading (name, a zero byte, title): the part of
/// an entity tag that tells apart two answers that differ only in their heading.
#[derive(Debug, Clone, Copy)]
struct HeadingTag([u8; 8]);

impl HeadingTag {
    fn of(name: &str, title: &str) -> Self {
        let mut hasher = blake3::Hasher::new();
        hasher.update(name.as_bytes());
        hasher.update(&[0]);
        hasher.update(title.as_bytes());
        let hex = hasher.finalize().to_hex();
        let mut digits = [0; 8];
        digits.copy_from_slice(&hex.as_bytes()[..8]);
        Self(digits)
    }

    fn as_str(&self) -> &str {
        // Hex digits are ASCII.
        std::str::from_utf8(&self.0).unwrap_or_default()
    }
}

/// The cache entry of `problem`. A computation takes microseconds, less than handing it to a
/// blocking thread would cost, so it runs inline on the async worker without stalling it.
fn compute_entry(problem: &MixingProblem) -> Result<CachedResult, MixingError> {
    compute(problem).map(|report| CachedResult::new(report, Heading::of(problem)))
}

/// The entity tag of a result's representation whose heading has `heading_tag`: the cache
/// key, then the heading's eight hex digits (two answers that differ only in their heading
/// never share a tag), then the selected members for a selection of the JSON document or
/// the format's name for a text rendering, and `-gzip` for a gzip body.
///
/// A JSON answer with its `cached` member is weakly tagged (`W/`): the same result reads
/// `"cached": false` when computed and `true` when served again, two bodies that are the
/// same result but not the same bytes, which a strong tag must tell apart (RFC 9110 §8.8.1).
/// Every other representation is the same bytes whenever it is the same result.
fn entity_tag(
    key: &CacheKey,
    heading_tag: &HeadingTag,
    representation: Representation,
    coding: Coding,
) -> String {
    let mut tag = String::with_capacity(96);
    if let Representation::Json(fields) = representation
        && fields.contains(ResultMember::Cached)
    {
        tag.push_str("W/");
    }
    tag.push('"');
    tag.push_str(&key.hex());
    tag.push('-');
    tag.push_str(heading_tag.as_str());
    match representation {
        Representation::Json(fields) if fields.is_all() => {}
        Representation::Json(fields) => {
            tag.push_str("-fields-");
            tag.push_str(&fields.names('.'));
        }
        Representation::Text(_) => {
            tag.push('-');
            tag.push_str(representation.name());
        }
    }
    tag.push('"');
    coding.tag(tag)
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

/// `result` (held in `cache` under `key`) in `representation`, with its cache headers. When
/// its JSON document is written for this answer, the cache counts it from then on.
fn represent(
    cache: &ResultCache<CachedResult, Remembered>,
    key: &CacheKey,
    result: &Arc<CachedResult>,
    heading: &Heading,
    cached: bool,
    representation: Representation,
    etag: String,
) -> Result<Response, AppError> {
    let (content_type, body) = match representation {
        Representation::Json(fields) => {
            let unwritten = result.written().is_none();
            let body = document_body(result, heading, key, cached, fields)?;
            if unwritten && result.written().is_some() {
                cache.reweigh(key);
            }
            ("application/json", Body::new(body))
        }
        Representation::Text(format) => (
            match format {
                mixlogic_core::format::TextFormat::Csv => "text/csv; charset=utf-8",
                mixlogic_core::format::TextFormat::Matlab => "text/x-matlab; charset=utf-8",
                mixlogic_core::format::TextFormat::Flixan => "text/plain; charset=utf-8",
            },
            Body::from(format.render(&result.report, heading)),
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

/// The JSON answer of `result`: the members `fields` selects, `name` and `title` from
/// `heading`, then `cache_key` and `cached`. The document's stored members are sent as they
/// are (the whole document, or slices of it for a selection), without copying; a selection
/// of an entry whose document is not written yet is written alone, and the document is left
/// for a request that wants it whole.
pub fn document_body(
    result: &CachedResult,
    heading: &Heading,
    key: &CacheKey,
    cached: bool,
    fields: Fields<ResultMember>,
) -> Result<DocumentBody, AppError> {
    let failed = |error: serde_json::Error| AppError::Internal(format!("result document: {error}"));
    let mut head = Vec::with_capacity(32 + heading.name.len() + heading.title.len());
    head.push(b'{');
    let mut first = true;
    for (member, text) in [
        (ResultMember::Name, &heading.name),
        (ResultMember::Title, &heading.title),
    ] {
        if fields.contains(member) {
            if !first {
                head.push(b',');
            }
            first = false;
            head.push(b'"');
            head.extend_from_slice(member.name().as_bytes());
            head.extend_from_slice(b"\":");
            serde_json::to_writer(&mut head, text).map_err(failed)?;
        }
    }
    let mut parts = vec![Bytes::from(head)];
    let mut members = |bytes: Bytes| {
        if !bytes.is_empty() {
            if !first {
                parts.push(Bytes::from_static(b","));
            }
            first = false;
            parts.push(bytes);
        }
    };
    if fields.is_all() {
        members(
            result
                .document(write_result_document)
                .map_err(failed)?
                .bytes
                .clone(),
        );
    } else if let Some(written) = result.written() {
        for (member, span) in &written.spans {
            if fields.contains(*member) {
                members(written.bytes.slice(span.clone()));
            }
        }
    } else {
        let mut out = Vec::with_capacity(result.selection_estimate(fields));
        write_members(&result.report, fields, &mut out, &mut Vec::new()).map_err(failed)?;
        members(Bytes::from(out));
    }
    let mut tail = String::with_capacity(96);
    if !first {
        tail.push(',');
    }
    tail.push_str("\"cache_key\":\"");
    tail.push_str(&key.hex());
    tail.push('"');
    if fields.contains(ResultMember::Cached) {
        tail.push_str(if cached {
            ",\"cached\":true"
        } else {
            ",\"cached\":false"
        });
    }
    tail.push('}');
    parts.push(Bytes::from(tail));
    Ok(DocumentBody { parts, next: 0 })
}

/// A response body of parts of known length, sent in order.
#[derive(Debug)]
pub struct DocumentBody {
    parts: Vec<Bytes>,
    /// The part to send next.
    next: usize,
}

impl http_body::Body for DocumentBody {
    type Data = Bytes;
    type Error = Infallible;

    fn poll_frame(
        self: Pin<&mut Self>,
        _context: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, Infallible>>> {
        let this = self.get_mut();
        let part = this.parts.get_mut(this.next).map(std::mem::take);
        this.next += 1;
        Poll::Ready(part.map(|part| Ok(Frame::data(part))))
    }

    fn is_end_stream(&self) -> bool {
        self.next >= self.parts.len()
    }

    fn size_hint(&self) -> SizeHint {
        let length = self.parts[self.next.min(self.parts.len())..]
            .iter()
            .map(Bytes::len)
            .sum::<usize>();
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

    async fn collected(body: DocumentBody) -> Value {
        let length = http_body::Body::size_hint(&body).exact();
        let bytes = body.collect().await.unwrap().to_bytes();
        assert_eq!(length, Some(bytes.len() as u64));
        serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{e}: {bytes:?}"))
    }

    /// A result computed with the outputs of another that has the same holds those, and one
    /// whose outputs differ keeps its own; a result found in the cache is the one stored.
    #[tokio::test]
    async fn a_computed_result_shares_equal_outputs() {
        let service = MixingService::new(ResultCache::new(crate::cache::CacheLimits {
            max_entries: 16,
            max_bytes: 1 << 24,
            time_to_live: None,
        }));
        let request: Value = serde_json::from_str(REQUEST_EXAMPLES[0].1).expect("example");
        let problem_of = |mass: f64| {
            let mut request = request.clone();
            request["vehicle"]["mass"] = mass.into();
            parse_problem::<MixingRequest>(request.to_string().as_bytes()).expect("valid")
        };
        /// The outputs of `problem`'s result, computed with `like` to share.
        async fn outputs(
            service: &MixingService,
            problem: &MixingProblem,
            like: Option<&Arc<[Output]>>,
        ) -> Arc<[Output]> {
            let lookup = service.lookup(CacheKey::of(problem), problem, like).await;
            let (result, _) = lookup.expect("a result").into_parts();
            Arc::clone(&result.report.mixing.effectiveness.outputs)
        }
        let (first, second, third) = (problem_of(1000.0), problem_of(1001.0), problem_of(1002.0));
        let shared = outputs(&service, &first, None).await;
        let found = outputs(&service, &second, Some(&shared)).await;
        assert!(Arc::ptr_eq(&shared, &found), "equal outputs are shared");
        let mut fewer = shared.to_vec();
        fewer.pop();
        let fewer: Arc<[Output]> = fewer.into();
        let own = outputs(&service, &third, Some(&fewer)).await;
        assert!(!Arc::ptr_eq(&own, &fewer) && *own == *shared);
        let again = outputs(&service, &second, Some(&fewer)).await;
        assert!(Arc::ptr_eq(&again, &shared), "the stored result");
    }

    /// The answer is the response schema's JSON under the asking request's heading (not the
    /// heading of the request that computed the entry), whole or as any selection, whether
    /// the entry's document was written before or not.
    #[tokio::test]
    async fn the_answer_equals_the_response_schema_under_its_own_heading() {
        for (name, request) in REQUEST_EXAMPLES {
            let problem = parse_problem::<MixingRequest>(request.as_bytes()).expect(name);
            let report = compute(&problem).expect(name);
            let key = CacheKey::of(&problem);
            let asking = Heading {
                name: "K\"2".to_string(),
                title: "another title".to_string(),
            };
            let typed = |cached| {
                serde_json::to_value(MixingResponse {
                    document: MixingDocument::new(&report, &asking),
                    cache_key: key.to_string(),
                    cached,
                })
                .unwrap()
            };
            for selection in [
                "matrix",
                "name,diagnostics,cached",
                "title,warnings",
                "cached",
            ] {
                let fields = Fields::<ResultMember>::parse(selection).unwrap();
                let expected: serde_json::Map<String, Value> = typed(true)
                    .as_object()
                    .unwrap()
                    .iter()
                    .filter(|(member, _)| {
                        ResultMember::ALL
                            .iter()
                            .any(|m| fields.contains(*m) && m.name() == member.as_str())
                    })
                    .map(|(member, value)| (member.clone(), value.clone()))
                    .collect();
                let entry = CachedResult::new(report.clone(), Heading::of(&problem));
                let unwritten = document_body(&entry, &asking, &key, true, fields).unwrap();
                assert_eq!(collected(unwritten).await, Value::Object(expected.clone()));
                assert!(entry.written().is_none(), "a selection writes no document");
                document_body(&entry, &asking, &key, true, Fields::all()).unwrap();
                let sliced = document_body(&entry, &asking, &key, true, fields).unwrap();
                assert_eq!(collected(sliced).await, Value::Object(expected), "{name}");
            }
            let entry = CachedResult::new(report.clone(), Heading::of(&problem));
            for cached in [false, true] {
                let body = document_body(&entry, &asking, &key, cached, Fields::all()).unwrap();
                assert_eq!(collected(body).await, typed(cached), "{name}");
            }
        }
    }
}
