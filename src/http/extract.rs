//! Extractors: the request's body as a checked problem, its wanted representation, its
//! cache-key path segment and its `If-None-Match`. Each rejects with an [`AppError`], so
//! that axum's own rejections never reach a client in their plain-text form.

use super::AppState;
use super::error::AppError;
use crate::cache::CacheKey;
use crate::wire::batch::{Batch, BatchRequest};
use crate::wire::parse::{Checkable, parse_checked, parse_document};
use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Path, Request};
use axum::http::{HeaderMap, header, request::Parts};
use http_body_util::{BodyExt, LengthLimitError, Limited};
use mixlogic_core::format::TextFormat;

/// The body of a request declared JSON, read within the body limit.
#[derive(Debug)]
pub struct JsonBody(pub Bytes);

impl FromRequest<AppState> for JsonBody {
    type Rejection = AppError;

    async fn from_request(request: Request, state: &AppState) -> Result<Self, AppError> {
        read_json(request, state.body_limit_bytes).await.map(Self)
    }
}

/// Reads the body of a request declared JSON, refusing more than `limit` bytes.
async fn read_json(request: Request, limit: usize) -> Result<Bytes, AppError> {
    require_json(request.headers())?;
    // A gzip body arrives decompressed, its Content-Encoding removed.
    if let Some(coding) = request.headers().get(header::CONTENT_ENCODING)
        && !coding.as_bytes().eq_ignore_ascii_case(b"identity")
    {
        return Err(AppError::UnsupportedContentEncoding(
            String::from_utf8_lossy(coding.as_bytes()).into_owned(),
        ));
    }
    let declared = request
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|value| value.to_str().ok())
        .and_then(|value| value.parse::<u64>().ok());
    if declared.is_some_and(|length| length > limit as u64) {
        return Err(AppError::PayloadTooLarge { limit });
    }
    let body = Limited::new(request.into_body(), limit)
        .collect()
        .await
        .map_err(|error| {
            if error.downcast_ref::<LengthLimitError>().is_some() {
                AppError::PayloadTooLarge { limit }
            } else {
                AppError::BodyUnreadable
            }
        })?
        .to_bytes();
    Ok(body)
}

/// A batch request read within the batch body limit, parsed and checked on the blocking
/// pool (a batch body can be tens of megabytes).
#[derive(Debug)]
pub struct CheckedBatch(pub Batch);

impl FromRequest<AppState> for CheckedBatch {
    type Rejection = AppError;

    async fn from_request(request: Request, state: &AppState) -> Result<Self, AppError> {
        let body = read_json(request, state.batch_body_limit_bytes).await?;
        let checked = tokio::task::spawn_blocking(move || {
            let document: BatchRequest = parse_document(&body)?;
            Batch::new(document)
        })
        .await
        .map_err(|error| AppError::Internal(format!("batch parsing: {error}")))?;
        Ok(Self(checked?))
    }
}

/// How a batch answer is framed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Framing {
    /// One JSON document `{"results": [...], "summary": {...}}`.
    Json,
    /// One JSON document per line: the points in order, then `{"summary": {...}}`.
    NdJson,
}

impl Framing {
    pub fn content_type(self) -> &'static str {
        match self {
            Framing::Json => "application/json",
            Framing::NdJson => "application/x-ndjson",
        }
    }
}

/// How the client wants a batch framed, from `Accept`: `application/x-ndjson` streams one
/// point per line; `application/json`, `*/*` or no `Accept` give one document.
impl<S: Send + Sync> FromRequestParts<S> for Framing {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, AppError> {
        let Some(accept) = parts.headers.get(header::ACCEPT) else {
            return Ok(Framing::Json);
        };
        let accept = String::from_utf8_lossy(accept.as_bytes()).to_ascii_lowercase();
        let ranges: Vec<&str> = accept
            .split(',')
            .map(|range| range.split(';').next().unwrap_or("").trim())
            .collect();
        if ranges.contains(&"application/x-ndjson") {
            Ok(Framing::NdJson)
        } else if ranges
            .iter()
            .any(|range| matches!(*range, "application/json" | "application/*" | "*/*"))
        {
            Ok(Framing::Json)
        } else {
            Err(AppError::NotAcceptable)
        }
    }
}

/// The body parsed as a `T` document and checked into its domain request.
#[derive(Debug)]
pub struct Checked<T: Checkable>(pub T::Checked);

impl<T: Checkable> FromRequest<AppState> for Checked<T> {
    type Rejection = AppError;

    async fn from_request(request: Request, state: &AppState) -> Result<Self, AppError> {
        let JsonBody(body) = JsonBody::from_request(request, state).await?;
        Ok(Self(parse_checked::<T>(&body)?))
    }
}

/// Accepts `application/json` and any `application/*+json`, with parameters.
fn require_json(headers: &HeaderMap) -> Result<(), AppError> {
    let Some(value) = headers.get(header::CONTENT_TYPE) else {
        return Err(AppError::UnsupportedMediaType { found: None });
    };
    let text = String::from_utf8_lossy(value.as_bytes());
    let essence = text
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    let json = essence == "application/json"
        || essence
            .strip_prefix("application/")
            .is_some_and(|subtype| subtype.ends_with("+json"));
    if json {
        Ok(())
    } else {
        Err(AppError::UnsupportedMediaType {
            found: Some(text.into_owned()),
        })
    }
}

/// The values of `?format=`, for the spec: any other is refused with 400.
#[derive(Debug, Clone, Copy, serde::Serialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum FormatName {
    /// The JSON result document.
    Json,
    /// A labelled table, one row per output.
    Csv,
    /// A MATLAB `.m` assignment.
    Matlab,
    /// The Flixan gain-matrix listing.
    Flixan,
}

/// How a result is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Representation {
    /// The JSON result document.
    Json,
    /// A text rendering.
    Text(TextFormat),
}

impl Representation {
    /// Every representation, in order of preference when a client accepts several equally.
    const ALL: [Representation; 4] = [
        Representation::Json,
        Representation::Text(TextFormat::Csv),
        Representation::Text(TextFormat::Matlab),
        Representation::Text(TextFormat::Flixan),
    ];

    /// The media type, without parameters.
    pub fn media_type(self) -> &'static str {
        match self {
            Representation::Json => "application/json",
            Representation::Text(TextFormat::Csv) => "text/csv",
            Representation::Text(TextFormat::Matlab) => "text/x-matlab",
            Representation::Text(TextFormat::Flixan) => "text/plain",
        }
    }

    /// The `?format=` value.
    pub fn name(self) -> &'static str {
        match self {
            Representation::Json => "json",
            Representation::Text(TextFormat::Csv) => "csv",
            Representation::Text(TextFormat::Matlab) => "matlab",
            Representation::Text(TextFormat::Flixan) => "flixan",
        }
    }

    /// The quality the `Accept` header gives this representation: that of the most specific
    /// matching media range (exact, then `type/*`, then `*/*`); 0 when none matches.
    fn quality(self, accept: &str) -> f64 {
        let media_type = self.media_type();
        let (kind, _) = media_type.split_once('/').unwrap_or((media_type, ""));
        let mut best: Option<(u8, f64)> = None;
        for range in accept.split(',') {
            let mut parts = range.split(';');
            let name = parts.next().unwrap_or("").trim().to_ascii_lowercase();
            let specificity = if name == media_type {
                3
            } else if name.strip_suffix("/*") == Some(kind) {
                2
            } else if name == "*/*" {
                1
            } else {
                continue;
            };
            let quality = parts
                .filter_map(|parameter| parameter.trim().strip_prefix("q="))
                .find_map(|q| q.trim().parse::<f64>().ok())
                .unwrap_or(1.0);
            if best.is_none_or(|(known, _)| specificity > known) {
                best = Some((specificity, quality));
            }
        }
        best.map_or(0.0, |(_, quality)| quality)
    }

    /// The representation `?format=` names, else the one `Accept` prefers, else JSON.
    fn negotiate(query: Option<&str>, accept: Option<&str>) -> Result<Self, AppError> {
        let mut named = None;
        for pair in query
            .unwrap_or("")
            .split('&')
            .filter(|pair| !pair.is_empty())
        {
            let (name, value) = pair.split_once('=').unwrap_or((pair, ""));
            if name != "format" {
                return Err(AppError::BadQuery(format!(
                    "unknown query parameter `{name}`; the only one is `format`"
                )));
            }
            named = Some(
                Self::ALL
                    .into_iter()
                    .find(|representation| representation.name() == value)
                    .ok_or_else(|| {
                        AppError::BadQuery(format!(
                            "unknown format `{value}`; expected json, csv, matlab or flixan"
                        ))
                    })?,
            );
        }
        if let Some(representation) = named {
            return Ok(representation);
        }
        let Some(accept) = accept.filter(|accept| !accept.trim().is_empty()) else {
            return Ok(Representation::Json);
        };
        let mut best = None;
        for representation in Self::ALL {
            let quality = representation.quality(accept);
            if quality > 0.0 && best.is_none_or(|(_, known)| quality > known) {
                best = Some((representation, quality));
            }
        }
        best.map(|(representation, _)| representation)
            .ok_or(AppError::NotAcceptable)
    }
}

impl<S: Send + Sync> FromRequestParts<S> for Representation {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, AppError> {
        let accept = parts
            .headers
            .get(header::ACCEPT)
            .and_then(|value| value.to_str().ok());
        Representation::negotiate(parts.uri.query(), accept)
    }
}

/// The `{cache_key}` path segment; anything but a well-formed key is a 404, as no result
/// can be cached under it.
#[derive(Debug, Clone, Copy)]
pub struct KeyPath(pub CacheKey);

impl<S: Send + Sync> FromRequestParts<S> for KeyPath {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, AppError> {
        let not_found = || AppError::NotFound("no result is cached under that key".to_string());
        let Path(text) = Path::<String>::from_request_parts(parts, state)
            .await
            .map_err(|_| not_found())?;
        text.parse().map(KeyPath).map_err(|_| not_found())
    }
}

/// The request's `If-None-Match` precondition, read by the `headers` crate.
#[derive(Debug, Clone, Default)]
pub struct IfNoneMatch(Option<headers::IfNoneMatch>);

impl IfNoneMatch {
    /// Whether `etag` (quoted, as sent in `ETag`) is among the tags, weakly compared, or the
    /// header is `*`.
    pub fn matches(&self, etag: &str) -> bool {
        let Ok(etag) = etag.parse::<headers::ETag>() else {
            return false;
        };
        self.0
            .as_ref()
            .is_some_and(|tags| !tags.precondition_passes(&etag))
    }
}

/// A tag that is not a well-formed entity tag matches nothing, so a malformed header is
/// answered as if it were absent (the result, never a 304 or 412 it does not ask for).
impl<S: Send + Sync> FromRequestParts<S> for IfNoneMatch {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, AppError> {
        let mut values = parts
            .headers
            .get_all(header::IF_NONE_MATCH)
            .iter()
            .peekable();
        if values.peek().is_none() {
            return Ok(IfNoneMatch(None));
        }
        Ok(IfNoneMatch(
            <headers::IfNoneMatch as headers::Header>::decode(&mut values).ok(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn negotiate(query: Option<&str>, accept: Option<&str>) -> Option<&'static str> {
        Representation::negotiate(query, accept)
            .ok()
            .map(Representation::name)
    }

    #[test]
    fn the_query_wins_over_accept() {
        assert_eq!(
            negotiate(Some("format=csv"), Some("application/json")),
            Some("csv")
        );
        assert_eq!(negotiate(Some("format=flixan"), None), Some("flixan"));
        assert_eq!(negotiate(Some("format=xml"), None), None);
        assert_eq!(negotiate(Some("page=2"), None), None);
    }

    #[test]
    fn accept_picks_the_best_quality() {
        assert_eq!(negotiate(None, None), Some("json"));
        assert_eq!(negotiate(None, Some("*/*")), Some("json"));
        assert_eq!(negotiate(None, Some("text/csv")), Some("csv"));
        assert_eq!(negotiate(None, Some("text/x-matlab")), Some("matlab"));
        assert_eq!(
            negotiate(None, Some("text/plain; charset=utf-8")),
            Some("flixan")
        );
        assert_eq!(
            negotiate(None, Some("application/json;q=0.5, text/csv;q=0.9")),
            Some("csv")
        );
        assert_eq!(negotiate(None, Some("text/*")), Some("csv"));
        assert_eq!(
            negotiate(None, Some("*/*, application/json;q=0")),
            Some("csv")
        );
        assert_eq!(negotiate(None, Some("image/png")), None);
    }

    fn if_none_match(value: &str) -> IfNoneMatch {
        let (mut parts, ()) = axum::http::Request::builder()
            .header(header::IF_NONE_MATCH, value)
            .body(())
            .expect("request")
            .into_parts();
        futures_executor(IfNoneMatch::from_request_parts(&mut parts, &())).expect("never refused")
    }

    /// Runs an extractor's future, which never waits.
    fn futures_executor<T>(future: impl std::future::Future<Output = T>) -> T {
        tokio::runtime::Builder::new_current_thread()
            .build()
            .expect("runtime")
            .block_on(future)
    }

    #[test]
    fn if_none_match_compares_weakly() {
        let tags = if_none_match(r#""a", W/"b""#);
        assert!(tags.matches(r#""a""#));
        assert!(tags.matches(r#""b""#));
        assert!(!tags.matches(r#""c""#));
        assert!(if_none_match("*").matches(r#""c""#));
        assert!(!IfNoneMatch(None).matches(r#""a""#));
        assert!(!if_none_match("not a tag").matches(r#""a""#));
    }
}
