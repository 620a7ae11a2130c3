//! Extractors: the request's body as a checked problem, its wanted representation (from
//! the query string and `Accept`), its cache-key path segment and its `If-None-Match`. Each
//! rejects with an [`AppError`], so that axum's own rejections never reach a client in their
//! plain-text form.
//!
//! The query string is percent-decoded and read by serde (axum's `Query`): every parameter
//! but those an endpoint names is refused with 400, and so is every value it does not know.
//! `Accept` is read with its quality values by `headers-accept`; `?format=` wins over it.

use super::AppState;
use super::error::{AppError, PROBLEM_MEDIA_TYPE};
use crate::cache::CacheKey;
use crate::wire::batch::{Batch, parse_batch};
use crate::wire::parse::{Checkable, parse_checked};
use crate::wire::response::fields::{Fields, Members, PointMember, ResultMember};
use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Path, Query, Request};
use axum::http::{HeaderMap, Uri, header, request::Parts};
use headers_accept::Accept;
use http_body_util::{BodyExt, LengthLimitError, Limited};
use mediatype::{MediaType, ReadParams as _, names};
use mixlogic_core::format::TextFormat;
use serde::Deserialize;
use serde::de::DeserializeOwned;
use std::str::FromStr;
use std::sync::LazyLock;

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

/// A batch request read within the batch body limit, parsed and checked: on the blocking
/// pool when it is long (a batch body can be tens of megabytes), inline when it is short
/// enough to take no longer than a single request (a blocking thread each would hold its
/// stack and allocator pages for nothing).
#[derive(Debug)]
pub struct CheckedBatch(pub Batch);

/// Batch bodies up to this size are parsed inline on the async worker: tens of
/// microseconds, as a single request is.
const INLINE_BATCH_BYTES: usize = 64 * 1024;

impl FromRequest<AppState> for CheckedBatch {
    type Rejection = AppError;

    async fn from_request(request: Request, state: &AppState) -> Result<Self, AppError> {
        let body = read_json(request, state.batch_body_limit_bytes).await?;
        if body.len() <= INLINE_BATCH_BYTES {
            return Ok(Self(parse_batch(&body)?));
        }
        let checked = tokio::task::spawn_blocking(move || parse_batch(&body))
            .await
            .map_err(|error| AppError::Internal(format!("batch parsing: {error}")))?;
        Ok(Self(checked?))
    }
}

/// How a batch answer is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Framing {
    /// One JSON document `{"results": [...], "summary": {...}}`, each point carrying the
    /// selected members.
    Json(Fields<PointMember>),
    /// One JSON document per line: the points in order (the selected members), then
    /// `{"summary": {...}}`.
    NdJson(Fields<PointMember>),
    /// CSV: `t,output,status,<dofs>,error`, one row per point and output.
    Csv,
}

impl Framing {
    /// Every framing, in order of preference when a client accepts several equally.
    const NAMES: [&'static str; 3] = ["json", "ndjson", "csv"];

    /// The media types of the framings, in the order of `NAMES`.
    const MEDIA_TYPES: [&'static str; 3] = ["application/json", "application/x-ndjson", "text/csv"];

    /// `Content-Type` of the answer.
    pub fn content_type(self) -> &'static str {
        match self {
            Framing::Json(_) => "application/json",
            Framing::NdJson(_) => "application/x-ndjson",
            Framing::Csv => "text/csv; charset=utf-8",
        }
    }

    /// The members each point carries (every one in CSV, which has its own columns).
    pub fn fields(self) -> Fields<PointMember> {
        match self {
            Framing::Json(fields) | Framing::NdJson(fields) => fields,
            Framing::Csv => Fields::all(),
        }
    }

    /// The framing `?format=` names, else the one `Accept` prefers, else JSON; with the
    /// members `?fields=` selects.
    fn negotiate(query: FormatQuery, accept: Option<&str>) -> Result<Self, AppError> {
        let FormatQuery { format, fields } = query;
        let position = match format {
            Some(name) => Self::NAMES
                .iter()
                .position(|known| *known == name)
                .ok_or_else(|| unknown_format(&name, &Self::NAMES))?,
            None => preferred(accept, &BATCH_TYPES, BATCH_MEDIA_TYPES)?,
        };
        let fields = selection::<PointMember>(fields.as_deref())?;
        match position {
            0 => Ok(Framing::Json(fields.unwrap_or_default())),
            1 => Ok(Framing::NdJson(fields.unwrap_or_default())),
            _ if fields.is_some() => Err(fields_without_members("csv")),
            _ => Ok(Framing::Csv),
        }
    }
}

/// How the client wants a batch written, from `?format=` (`json`, `ndjson`, `csv`), else
/// from `Accept`, and which members of each point `?fields=` selects.
impl<S: Send + Sync> FromRequestParts<S> for Framing {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, AppError> {
        Framing::negotiate(query(&parts.uri)?, accept(&parts.headers))
    }
}

/// The media types of a batch, for a 406.
const BATCH_MEDIA_TYPES: &str = "application/json, application/x-ndjson or text/csv";

/// The media types of a result, for a 406.
const RESULT_MEDIA_TYPES: &str =
    "application/json, text/csv, text/x-matlab or text/plain (Flixan listing)";

/// The media types `Accept` is matched against, each with the position of its
/// representation.
type Available = LazyLock<Vec<(MediaType<'static>, usize)>>;

/// The media types of a result, with positions in [`Representation::ALL`].
static RESULT_TYPES: Available = LazyLock::new(|| available(&Representation::MEDIA_TYPES));

/// The media types of a batch, with positions in [`Framing::NAMES`].
static BATCH_TYPES: Available = LazyLock::new(|| available(&Framing::MEDIA_TYPES));

/// The parsed media types of `listed`, with their positions.
fn available(listed: &[&'static str]) -> Vec<(MediaType<'static>, usize)> {
    listed
        .iter()
        .enumerate()
        .filter_map(|(position, text)| Some((MediaType::parse(text).ok()?, position)))
        .collect()
}

/// The query string of the result and batch endpoints: `format` and `fields`, each once,
/// checked against the endpoint's own formats and members.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FormatQuery {
    format: Option<String>,
    fields: Option<String>,
}

/// The query string of `uri`, percent-decoded and read as a `T` (400 naming an unknown or
/// repeated parameter).
fn query<T: DeserializeOwned>(uri: &Uri) -> Result<T, AppError> {
    Query::<T>::try_from_uri(uri)
        .map(|Query(query)| query)
        .map_err(|rejection| {
            let text = rejection.body_text();
            let reason = text
                .strip_prefix("Failed to deserialize query string: ")
                .unwrap_or(&text);
            AppError::BadQuery(format!("the query string is refused: {reason}"))
        })
}

/// The `Accept` header, when it is text.
fn accept(headers: &HeaderMap) -> Option<&str> {
    headers
        .get(header::ACCEPT)
        .and_then(|value| value.to_str().ok())
}

/// The position of the representation whose media type `accept` prefers among
/// `available` (quality first, then the more specific range, then the order of
/// `available`); 0 without `Accept`, or with one none of whose ranges can be read (RFC 9110
/// section 12.5.1 lets a server disregard it). 406 naming `media_types` when none is
/// acceptable.
fn preferred(
    accept: Option<&str>,
    available: &[(MediaType<'static>, usize)],
    media_types: &'static str,
) -> Result<usize, AppError> {
    let Some(accept) = accept.and_then(readable_ranges) else {
        return Ok(0);
    };
    let not_acceptable = || AppError::NotAcceptable { media_types };
    let chosen = accept
        .negotiate(available.iter().map(|(media_type, _)| media_type))
        .ok_or_else(not_acceptable)?;
    available
        .iter()
        .find(|(media_type, _)| std::ptr::eq(media_type, chosen))
        .map(|(_, position)| *position)
        .ok_or_else(not_acceptable)
}

/// The ranges of `accept` that can be read, each with every parameter but the quality left
/// out; `None` when there is none. A range that cannot be read (the bare `*` of Java's
/// default `text/html, image/gif, image/jpeg, *; q=.2, */*; q=.2`) is skipped rather than
/// failing the header. Parameters go because every answer is UTF-8 whatever `charset` a
/// range names, and a range with parameters matches only a media type with the same ones,
/// so `text/plain; charset=utf-8` would match nothing.
fn readable_ranges(accept: &str) -> Option<Accept> {
    let ranges: Vec<String> = accept
        .split(',')
        .filter_map(|range| Accept::from_str(range.trim()).ok())
        .flat_map(|range| {
            range
                .media_types()
                .filter_map(|range| match range.get_param(names::Q) {
                    Some(quality) if is_qvalue(quality.as_str()) => {
                        Some(format!("{}; q={}", range.essence(), quality.as_str()))
                    }
                    Some(_) => None,
                    None => Some(range.essence().to_string()),
                })
                .collect::<Vec<_>>()
        })
        .collect();
    if ranges.is_empty() {
        return None;
    }
    Accept::from_str(&ranges.join(", ")).ok()
}

/// Whether `text` is a quality value of RFC 9110 section 12.4.2: `0` to `1` with at most
/// three decimals (`0.5`, `1.000`), or the decimals alone (`.2`, as Java's default `Accept`
/// writes them); a range with any other (`q=2`, `q=abc`, `q=0.0001`) cannot be read.
fn is_qvalue(text: &str) -> bool {
    let (whole, decimals) = text.split_once('.').unwrap_or((text, ""));
    decimals.len() <= 3
        && decimals.bytes().all(|digit| digit.is_ascii_digit())
        && match whole {
            "0" => true,
            "" => !decimals.is_empty(),
            "1" => decimals.bytes().all(|digit| digit == b'0'),
            _ => false,
        }
}

/// The selection `?fields=` makes, if any (400 naming an unknown member).
fn selection<M: Members>(fields: Option<&str>) -> Result<Option<Fields<M>>, AppError> {
    fields
        .map(Fields::parse)
        .transpose()
        .map_err(AppError::BadQuery)
}

fn unknown_format(name: &str, known: &[&str]) -> AppError {
    AppError::BadQuery(format!(
        "unknown format `{name}` in `format`; expected one of {}",
        known.join(", ")
    ))
}

fn fields_without_members(format: &str) -> AppError {
    AppError::BadQuery(format!(
        "`fields` selects members of a JSON document; the {format} format has none"
    ))
}

/// The one media type an operation answers in (its errors aside, which are always
/// `application/problem+json`).
pub trait MediaTypeOf {
    const MEDIA_TYPE: &'static str;
}

/// Declares marker types of [`MediaTypeOf`].
macro_rules! media_types {
    ($($(#[$doc:meta])* $name:ident = $media_type:literal;)*) => {$(
        $(#[$doc])*
        #[derive(Debug, Clone, Copy)]
        pub enum $name {}

        impl MediaTypeOf for $name {
            const MEDIA_TYPE: &'static str = $media_type;
        }
    )*};
}

media_types! {
    /// A JSON document.
    JsonMedia = "application/json";
    /// Lines of JSON.
    NdJsonMedia = "application/x-ndjson";
    /// A CSV table.
    CsvMedia = "text/csv";
    /// A MATLAB script.
    MatlabMedia = "text/x-matlab";
    /// Flixan's listing.
    FlixanMedia = "text/plain";
}

/// A request to an operation of one representation, `M`, whose `Accept` admits it, or admits
/// `application/problem+json` (what a generated client that decodes the errors' JSON asks
/// for, the answer's type aside): 406 naming `M`'s media type otherwise, as an operation of
/// several representations answers when it admits none of them. No `Accept` (or none that
/// can be read) admits everything. Checked before the body is read.
#[derive(Debug, Clone, Copy)]
pub struct Answers<M>(std::marker::PhantomData<M>);

impl<S: Send + Sync, M: MediaTypeOf> FromRequestParts<S> for Answers<M> {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, AppError> {
        let offered: Vec<(MediaType<'static>, usize)> = [M::MEDIA_TYPE, PROBLEM_MEDIA_TYPE]
            .iter()
            .filter_map(|media_type| MediaType::parse(media_type).ok())
            .map(|media_type| (media_type, 0))
            .collect();
        preferred(accept(&parts.headers), &offered, M::MEDIA_TYPE)?;
        Ok(Self(std::marker::PhantomData))
    }
}

/// A request that takes no query parameter, as the operations of one representation: any
/// parameter is refused (400).
#[derive(Debug, Clone, Copy)]
pub struct NoQuery;

impl<S: Send + Sync> FromRequestParts<S> for NoQuery {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, AppError> {
        match parts.uri.query().filter(|query| !query.is_empty()) {
            None => Ok(NoQuery),
            Some(query) => {
                let first = query.split('&').next().unwrap_or(query);
                let name = first.split_once('=').map_or(first, |(name, _)| name);
                Err(AppError::BadQuery(format!(
                    "the query string is refused: this operation takes no query parameter, \
                     got `{name}`"
                )))
            }
        }
    }
}

/// The members of each batch point that `?fields=` selects, the only query parameter of the
/// NDJSON batch (every member without it).
#[derive(Debug, Clone, Copy)]
pub struct PointFields(pub Fields<PointMember>);

/// The query string of the NDJSON batch.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FieldsQuery {
    fields: Option<String>,
}

impl<S: Send + Sync> FromRequestParts<S> for PointFields {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, AppError> {
        let FieldsQuery { fields } = query(&parts.uri)?;
        Ok(Self(
            selection::<PointMember>(fields.as_deref())?.unwrap_or_default(),
        ))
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
    // The type nearly every client sends, exactly: no parse.
    if value.as_bytes().eq_ignore_ascii_case(b"application/json") {
        return Ok(());
    }
    let text = String::from_utf8_lossy(value.as_bytes());
    let json = MediaType::parse(&text).is_ok_and(|media_type| {
        media_type.ty == names::APPLICATION
            && (media_type.subty == names::JSON || media_type.suffix == Some(names::JSON))
    });
    if json {
        Ok(())
    } else {
        Err(AppError::UnsupportedMediaType {
            found: Some(text.into_owned()),
        })
    }
}

/// How a result is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Representation {
    /// The JSON result document, the members `?fields=` selects.
    Json(Fields<ResultMember>),
    /// A text rendering.
    Text(TextFormat),
}

impl Representation {
    /// Every representation but the selection, in order of preference when a client
    /// accepts several equally; each appears twice in [`Representation::MEDIA_TYPES`].
    const ALL: [Representation; 4] = [
        Representation::Json(Fields::ALL),
        Representation::Text(TextFormat::Csv),
        Representation::Text(TextFormat::Matlab),
        Representation::Text(TextFormat::Flixan),
    ];

    /// The media types of [`Representation::ALL`], in its order.
    const MEDIA_TYPES: [&'static str; 4] = [
        "application/json",
        "text/csv",
        "text/x-matlab",
        "text/plain",
    ];

    /// The `?format=` value.
    pub fn name(self) -> &'static str {
        match self {
            Representation::Json(_) => "json",
            Representation::Text(TextFormat::Csv) => "csv",
            Representation::Text(TextFormat::Matlab) => "matlab",
            Representation::Text(TextFormat::Flixan) => "flixan",
        }
    }

    /// The representation `?format=` names, else the one `Accept` prefers, else JSON; JSON
    /// with the members `?fields=` selects.
    fn negotiate(query: FormatQuery, accept: Option<&str>) -> Result<Self, AppError> {
        let FormatQuery { format, fields } = query;
        let names = Self::ALL.map(Representation::name);
        let chosen = match format {
            Some(name) => names
                .iter()
                .position(|known| *known == name)
                .map(|position| Self::ALL[position])
                .ok_or_else(|| unknown_format(&name, &names))?,
            None => Self::ALL[preferred(accept, &RESULT_TYPES, RESULT_MEDIA_TYPES)?],
        };
        match (chosen, selection::<ResultMember>(fields.as_deref())?) {
            (Representation::Json(_), Some(fields)) => Ok(Representation::Json(fields)),
            (Representation::Text(_), Some(_)) => Err(fields_without_members(chosen.name())),
            (chosen, None) => Ok(chosen),
        }
    }
}

impl<S: Send + Sync> FromRequestParts<S> for Representation {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, AppError> {
        Representation::negotiate(query(&parts.uri)?, accept(&parts.headers))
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
    /// Whether the header names the result tagged `etag` (quoted, as sent in `ETag`): the
    /// tag is among those listed, weakly compared, or the header is `*` and `exists` says
    /// that the result has a current representation (RFC 9110 section 13.1.2: `*` names any
    /// current representation, so a result not yet computed is not named by it).
    pub fn matches(&self, etag: &str, exists: impl FnOnce() -> bool) -> bool {
        // Most requests send none: the tag is then not parsed.
        let Some(tags) = &self.0 else {
            return false;
        };
        if *tags == headers::IfNoneMatch::any() {
            return exists();
        }
        etag.parse::<headers::ETag>()
            .is_ok_and(|etag| !tags.precondition_passes(&etag))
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

    fn uri(query: &str) -> Uri {
        format!("/v1/mixing?{query}").parse().expect("a URI")
    }

    fn negotiate(query: &str, accept: Option<&str>) -> Result<Representation, AppError> {
        Representation::negotiate(super::query(&uri(query))?, accept)
    }

    fn named(query: &str, accept: Option<&str>) -> Option<&'static str> {
        negotiate(query, accept).ok().map(Representation::name)
    }

    fn framing(query: &str, accept: Option<&str>) -> Result<Framing, AppError> {
        Framing::negotiate(super::query(&uri(query))?, accept)
    }

    #[test]
    fn the_query_wins_over_accept_and_is_percent_decoded() {
        assert_eq!(named("format=csv", Some("application/json")), Some("csv"));
        assert_eq!(named("format=flixan", None), Some("flixan"));
        assert_eq!(named("format=%63sv", None), Some("csv"));
        assert_eq!(named("%66ormat=csv", None), Some("csv"));
        assert_eq!(named("", None), Some("json"));
        for refused in [
            "format=xml",
            "page=2",
            "format=",
            "format=csv&format=json",
            "bogus",
        ] {
            assert!(
                matches!(negotiate(refused, None), Err(AppError::BadQuery(_))),
                "{refused}"
            );
        }
    }

    #[test]
    fn accept_picks_the_best_quality() {
        assert_eq!(named("", Some("*/*")), Some("json"));
        assert_eq!(named("", Some("text/csv")), Some("csv"));
        assert_eq!(named("", Some("text/x-matlab")), Some("matlab"));
        assert_eq!(named("", Some("text/plain; charset=utf-8")), Some("flixan"));
        assert_eq!(
            named("", Some("application/json;q=0.5, text/csv;q=0.9")),
            Some("csv")
        );
        assert_eq!(named("", Some("text/*")), Some("csv"));
        assert_eq!(named("", Some("*/*, application/json;q=0")), Some("csv"));
        assert!(matches!(
            negotiate("", Some("image/png")),
            Err(AppError::NotAcceptable { .. })
        ));
    }

    /// A range whose quality is not a qvalue of RFC 9110 (0 to 1, at most three decimals)
    /// cannot be read, and is skipped like any other such range.
    #[test]
    fn a_range_with_an_unreadable_quality_is_skipped() {
        for quality in ["abc", "2", "-1", "", ".", "0.0001", "1.5", "1.001"] {
            let accept = format!("text/csv;q={quality}, application/json;q=0.001");
            assert_eq!(named("", Some(&accept)), Some("json"), "{accept}");
        }
        for quality in ["0", "0.5", "1", "1.000", "0.999", ".2"] {
            assert!(is_qvalue(quality), "{quality}");
        }
        assert_eq!(named("", Some("text/csv;q=1.000")), Some("csv"));
    }

    #[test]
    fn fields_select_json_members_only() {
        let Ok(Representation::Json(fields)) = negotiate("fields=matrix,diagnostics", None) else {
            panic!("a JSON selection");
        };
        assert!(fields.contains(ResultMember::Matrix));
        assert!(fields.contains(ResultMember::CacheKey), "always kept");
        assert!(!fields.contains(ResultMember::Outputs));
        for refused in ["fields=matrix,bogus", "fields=matrix&format=csv"] {
            assert!(
                matches!(negotiate(refused, None), Err(AppError::BadQuery(_))),
                "{refused}"
            );
        }
    }

    #[test]
    fn a_batch_has_its_own_formats_and_query() {
        assert_eq!(framing("", None).ok(), Some(Framing::Json(Fields::ALL)));
        assert_eq!(framing("format=csv", None).ok(), Some(Framing::Csv));
        assert_eq!(framing("format=%63sv", None).ok(), Some(Framing::Csv));
        assert_eq!(
            framing("", Some("application/x-ndjson")).ok(),
            Some(Framing::NdJson(Fields::ALL))
        );
        assert_eq!(framing("", Some("text/csv")).ok(), Some(Framing::Csv));
        let Ok(Framing::NdJson(fields)) = framing("format=ndjson&fields=matrix", None) else {
            panic!("NDJSON with a selection");
        };
        assert!(fields.contains(PointMember::T) && !fields.contains(PointMember::Warnings));
        for refused in [
            "format=nonsense",
            "bogus=1",
            "format=matlab",
            "format=csv&fields=t",
        ] {
            assert!(
                matches!(framing(refused, None), Err(AppError::BadQuery(_))),
                "{refused}"
            );
        }
        match framing("", Some("text/x-matlab")) {
            Err(error @ AppError::NotAcceptable { .. }) => {
                let detail = error.to_string();
                assert!(
                    detail.contains("x-ndjson") && !detail.contains("matlab"),
                    "{detail}"
                );
            }
            other => panic!("{other:?}"),
        }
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
        assert!(tags.matches(r#""a""#, || true));
        assert!(tags.matches(r#""b""#, || false));
        assert!(!tags.matches(r#""c""#, || true));
        assert!(if_none_match("*").matches(r#""c""#, || true));
        assert!(!if_none_match("*").matches(r#""c""#, || false));
        assert!(!IfNoneMatch(None).matches(r#""a""#, || true));
        assert!(!if_none_match("not a tag").matches(r#""a""#, || true));
    }
}
