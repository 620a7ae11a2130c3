//! Content codings: a gzip response is another representation than its identity body, so
//! it has its own entity tag (`"<key>-gzip"`, weak as the identity body's is, RFC 9110
//! section 8.8.3).
//!
//! The compression layer decides the coding after the handler has answered. The handler
//! tags its answer by the coding it expects ([`Coding`], read from `Accept-Encoding`), so that
//! a 304 carries the tag a 200 would; [`tag_by_coding`], outside the compression layer, then
//! sets every tag to the coding the body was really sent in.

use axum::extract::FromRequestParts;
use axum::http::{HeaderMap, HeaderValue, Response, StatusCode, header, request::Parts};
use std::convert::Infallible;

/// The request with its `Content-Encoding` in lower case. Content codings are
/// case-insensitive (RFC 9110 section 8.4.1), but the decompression layer knows `gzip` in
/// lower case only, and passes `GZIP` on undecoded.
pub fn lower_content_coding<B>(mut request: axum::http::Request<B>) -> axum::http::Request<B> {
    let headers = request.headers_mut();
    if let Some(coding) = headers.get(header::CONTENT_ENCODING)
        && coding.as_bytes().iter().any(u8::is_ascii_uppercase)
        && let Ok(lowered) = HeaderValue::from_bytes(&coding.as_bytes().to_ascii_lowercase())
    {
        headers.insert(header::CONTENT_ENCODING, lowered);
    }
    request
}

/// The suffix of a gzip representation's entity tag, inside its quotes.
const GZIP_SUFFIX: &str = "-gzip";

/// The content coding a response to this request is expected to have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Coding {
    /// The body as it is.
    Identity,
    /// gzip, which the client accepts and the compression layer applies.
    Gzip,
}

impl Coding {
    /// The coding `Accept-Encoding` leads to: gzip when it names gzip (or `x-gzip`, or `*`
    /// without naming gzip) with a quality above 0.
    pub fn of(headers: &HeaderMap) -> Self {
        let mut gzip = None;
        let mut any = None;
        for value in headers.get_all(header::ACCEPT_ENCODING) {
            let Ok(text) = value.to_str() else { continue };
            for item in text.split(',') {
                let mut parts = item.split(';');
                let name = parts.next().unwrap_or("").trim().to_ascii_lowercase();
                let quality = parts
                    .filter_map(|parameter| parameter.trim().strip_prefix("q="))
                    .find_map(|q| q.trim().parse::<f64>().ok())
                    .unwrap_or(1.0);
                match name.as_str() {
                    "gzip" | "x-gzip" => gzip = Some(quality > 0.0),
                    "*" => any = Some(quality > 0.0),
                    _ => {}
                }
            }
        }
        if gzip.or(any).unwrap_or(false) {
            Coding::Gzip
        } else {
            Coding::Identity
        }
    }

    /// `tag` (quoted, the identity body's) for this coding.
    pub fn tag(self, mut tag: String) -> String {
        if matches!(self, Coding::Gzip) && tag.ends_with('"') {
            tag.pop();
            tag.push_str(GZIP_SUFFIX);
            tag.push('"');
        }
        tag
    }
}

impl<S: Send + Sync> FromRequestParts<S> for Coding {
    type Rejection = Infallible;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, Infallible> {
        Ok(Coding::of(&parts.headers))
    }
}

/// Outside the compression layer (a response map, no boxing): the `ETag` of every answer
/// with a body names the coding the body is sent in.
pub fn tag_by_coding<B>(mut response: Response<B>) -> Response<B> {
    if response.status() == StatusCode::NOT_MODIFIED {
        return response;
    }
    let gzip = response
        .headers()
        .get(header::CONTENT_ENCODING)
        .is_some_and(|coding| coding.as_bytes().eq_ignore_ascii_case(b"gzip"));
    let Some(tag) = response
        .headers()
        .get(header::ETAG)
        .and_then(|tag| tag.to_str().ok())
    else {
        return response;
    };
    let gzip_tagged = tag
        .strip_suffix('"')
        .and_then(|open| open.strip_suffix(GZIP_SUFFIX));
    let identity = match (gzip_tagged, gzip) {
        // Tagged as the coding it is sent in: the usual case, left as it is.
        (Some(_), true) | (None, false) => return response,
        (Some(open), false) => format!("{open}\""),
        (None, true) => tag.to_string(),
    };
    let coding = if gzip { Coding::Gzip } else { Coding::Identity };
    if let Ok(value) = HeaderValue::from_str(&coding.tag(identity)) {
        response.headers_mut().insert(header::ETAG, value);
    }
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coding(accept: &str) -> Coding {
        let mut headers = HeaderMap::new();
        headers.insert(
            header::ACCEPT_ENCODING,
            HeaderValue::from_str(accept).unwrap(),
        );
        Coding::of(&headers)
    }

    #[test]
    fn gzip_is_expected_when_accepted() {
        let cases = [
            ("gzip", Coding::Gzip),
            ("br, gzip;q=0.5", Coding::Gzip),
            ("GZIP", Coding::Gzip),
            ("*", Coding::Gzip),
            ("gzip;q=0", Coding::Identity),
            ("*, gzip;q=0", Coding::Identity),
            ("br", Coding::Identity),
            ("identity", Coding::Identity),
        ];
        for (accept, expected) in cases {
            assert_eq!(coding(accept), expected, "{accept}");
        }
        assert_eq!(Coding::of(&HeaderMap::new()), Coding::Identity);
    }

    #[test]
    fn a_gzip_tag_is_its_own() {
        assert_eq!(Coding::Gzip.tag("\"k\"".to_string()), "\"k-gzip\"");
        assert_eq!(Coding::Identity.tag("\"k\"".to_string()), "\"k\"");
        assert_eq!(Coding::Gzip.tag("W/\"k\"".to_string()), "W/\"k-gzip\"");
    }
}
