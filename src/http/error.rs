//! The one error type of the API and its RFC 9457 `application/problem+json` body. Every
//! refusal of the service, axum's own rejections included, is made here.

use crate::wire::parse::RequestError;
use crate::wire::response::mixing::RankDeficiencyDocument;
use crate::wire::response::problem::{
    FieldError, ProblemBody, ProblemDocument, ProblemKind, RankDeficientProblem,
};
use axum::Json;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use mixlogic_core::input_error::InputErrors;
use mixlogic_core::mixing::{Direction, MixingError, RankReport, describe_rank_deficiency};

/// The media type of every error answer (RFC 9457).
pub const PROBLEM_MEDIA_TYPE: &str = "application/problem+json";

/// Seconds a client is asked to wait after a 503 before it tries again.
pub const RETRY_AFTER_SECONDS: u32 = 1;

/// Why a request was not answered with a result. Its `Display` is the problem document's
/// `detail`.
#[derive(Debug, Clone, thiserror::Error)]
pub enum AppError {
    /// 400: the body is not JSON at all.
    #[error("not valid JSON at line {line} column {column}: {message}")]
    NotJson {
        /// What the JSON parser said.
        message: String,
        /// Line of the fault, from 1.
        line: usize,
        /// Column of the fault, from 1.
        column: usize,
    },
    /// 400: the query string names an unknown parameter or value.
    #[error("{0}")]
    BadQuery(String),
    /// 400: the body could not be read (the client stopped sending it, or its gzip is
    /// corrupt).
    #[error(
        "the body could not be read whole: the connection ended early or its content coding is corrupt"
    )]
    BodyUnreadable,
    /// 404: no such route, or no such cached result.
    #[error("{0}")]
    NotFound(String),
    /// 405: the route exists, the method does not.
    #[error("this route does not answer this method; see the Allow header")]
    MethodNotAllowed,
    /// 406: none of the `Accept`ed media types can be produced; `media_types` are those
    /// that can.
    #[error("the answer is available as {media_types}")]
    NotAcceptable { media_types: &'static str },
    /// 408: the request took longer than the request timeout.
    #[error("the request was not complete within the request timeout")]
    Timeout,
    /// 412: `If-None-Match` names the current result of a method other than GET or HEAD
    /// (RFC 9110 section 13.1.2).
    #[error(
        "If-None-Match names the current result; a POST with it is refused (RFC 9110 13.1.2): \
         send it without If-None-Match, or fetch the result by GET /v1/mixing/{{cache_key}}"
    )]
    PreconditionFailed,
    /// 413: the body, as sent or once decompressed, exceeds the limit, in bytes.
    #[error("the body exceeds the limit of {limit} bytes (a gzip body's, once decompressed)")]
    PayloadTooLarge { limit: usize },
    /// 415: the body is not declared as JSON.
    #[error("{}", unsupported_media_type(found.as_deref()))]
    UnsupportedMediaType { found: Option<String> },
    /// 415: the body has a content coding the service does not decode.
    #[error("the body's Content-Encoding `{0}` is not supported; send it as gzip or identity")]
    UnsupportedContentEncoding(String),
    /// 422: the JSON breaks the schema or the rules.
    #[error("{} fault(s) in the request; see `errors`", .0.len())]
    Invalid(InputErrors),
    /// 422: the effectors cannot reach every demanded direction.
    #[error("{}", describe_rank_deficiency(&.0.report, &.0.unreachable))]
    RankDeficient(Box<RankDeficiency>),
    /// 503: too many requests at once.
    #[error("too many requests at once; try again in {RETRY_AFTER_SECONDS} second(s)")]
    Overloaded,
    /// 500: a bug. The cause is logged, never sent: it is not part of the `Display`.
    #[error("the service failed on this request; the failure was logged")]
    Internal(String),
}

/// The rank facts of a rank-deficient request.
#[derive(Debug, Clone)]
pub struct RankDeficiency {
    /// The singular values and the rank they give.
    pub report: RankReport,
    /// A basis of the directions no effector reaches.
    pub unreachable: Vec<Direction>,
}

fn unsupported_media_type(found: Option<&str>) -> String {
    match found {
        Some(found) => format!("the body must be application/json, not `{found}`"),
        None => "the body must be application/json; the request has no Content-Type".to_string(),
    }
}

/// A rank deficiency is the client's (422, with the diagnostics); a decomposition that does
/// not converge is a bug (500).
impl From<MixingError> for AppError {
    fn from(error: MixingError) -> Self {
        match error {
            MixingError::RankDeficient {
                report,
                unreachable,
            } => AppError::RankDeficient(Box::new(RankDeficiency {
                report,
                unreachable,
            })),
            MixingError::NoConvergence => AppError::Internal(error.to_string()),
        }
    }
}

impl From<RequestError> for AppError {
    fn from(error: RequestError) -> Self {
        match error {
            RequestError::Syntax {
                message,
                line,
                column,
            } => AppError::NotJson {
                message,
                line,
                column,
            },
            RequestError::Invalid(errors) => AppError::Invalid(errors),
        }
    }
}

impl AppError {
    /// The HTTP status of this error.
    pub fn status(&self) -> StatusCode {
        StatusCode::from_u16(self.kind().status()).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR)
    }

    /// The kind of problem this error is.
    pub fn kind(&self) -> ProblemKind {
        match self {
            AppError::NotJson { .. } => ProblemKind::NotJson,
            AppError::BadQuery(_) => ProblemKind::BadQuery,
            AppError::BodyUnreadable => ProblemKind::BodyUnreadable,
            AppError::NotFound(_) => ProblemKind::NotFound,
            AppError::MethodNotAllowed => ProblemKind::MethodNotAllowed,
            AppError::NotAcceptable { .. } => ProblemKind::NotAcceptable,
            AppError::Timeout => ProblemKind::Timeout,
            AppError::PreconditionFailed => ProblemKind::PreconditionFailed,
            AppError::PayloadTooLarge { .. } => ProblemKind::PayloadTooLarge,
            AppError::UnsupportedMediaType { .. } | AppError::UnsupportedContentEncoding(_) => {
                ProblemKind::UnsupportedMediaType
            }
            AppError::Invalid(_) => ProblemKind::InvalidRequest,
            AppError::RankDeficient(_) => ProblemKind::RankDeficient,
            AppError::Overloaded => ProblemKind::Overloaded,
            AppError::Internal(_) => ProblemKind::Internal,
        }
    }

    /// The problem document of this error.
    pub fn document(&self) -> ProblemBody {
        let errors = match self {
            AppError::Invalid(errors) => errors
                .iter()
                .map(|error| FieldError {
                    pointer: error.path.to_string(),
                    message: error.message.clone(),
                })
                .collect(),
            _ => Vec::new(),
        };
        let problem = ProblemDocument::new(self.kind(), self.to_string(), errors);
        match self {
            AppError::RankDeficient(deficiency) => {
                ProblemBody::RankDeficient(RankDeficientProblem {
                    problem,
                    diagnostics: RankDeficiencyDocument::new(
                        &deficiency.report,
                        &deficiency.unreachable,
                    ),
                })
            }
            _ => ProblemBody::Plain(problem),
        }
    }
}

impl IntoResponse for AppError {
    fn into_response(self) -> Response {
        if let AppError::Internal(cause) = &self {
            tracing::error!(%cause, "internal error");
        }
        let status = self.status();
        let mut response = (status, Json(self.document())).into_response();
        let headers = response.headers_mut();
        headers.insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static(PROBLEM_MEDIA_TYPE),
        );
        if let AppError::Overloaded = self {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(RETRY_AFTER_SECONDS));
        }
        if let AppError::UnsupportedContentEncoding(_) = self {
            // RFC 9110 section 15.5.16: say which codings a request may use.
            headers.insert(
                header::ACCEPT_ENCODING,
                HeaderValue::from_static("gzip, identity"),
            );
        }
        if let AppError::PayloadTooLarge { .. } = self {
            // The rest of the body is left unread, so the connection cannot carry another
            // request: say so, or a keep-alive client sends its next one into a closing
            // socket.
            headers.insert(header::CONNECTION, HeaderValue::from_static("close"));
        }
        response
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use http_body_util::BodyExt;

    async fn body_of(error: AppError) -> (StatusCode, String, serde_json::Value) {
        let response = error.into_response();
        let status = response.status();
        let content_type = response.headers()[header::CONTENT_TYPE]
            .to_str()
            .unwrap()
            .to_string();
        let bytes = response.into_body().collect().await.unwrap().to_bytes();
        (
            status,
            content_type,
            serde_json::from_slice(&bytes).unwrap(),
        )
    }

    #[tokio::test]
    async fn internal_errors_do_not_leak_their_cause() {
        let (status, content_type, body) =
            body_of(AppError::Internal("secret path /etc/x".to_string())).await;
        assert_eq!(status, StatusCode::INTERNAL_SERVER_ERROR);
        assert_eq!(content_type, "application/problem+json");
        assert_eq!(body["status"], 500);
        assert_eq!(body["type"], "urn:mixlogic:problem:internal");
        assert!(!body.to_string().contains("secret"));
        assert_eq!(body["errors"], serde_json::json!([]));
    }

    #[tokio::test]
    async fn every_problem_has_its_own_type() {
        let errors = [
            AppError::NotJson {
                message: String::new(),
                line: 1,
                column: 1,
            },
            AppError::BadQuery(String::new()),
            AppError::BodyUnreadable,
            AppError::NotFound(String::new()),
            AppError::MethodNotAllowed,
            AppError::NotAcceptable { media_types: "" },
            AppError::Timeout,
            AppError::PreconditionFailed,
            AppError::PayloadTooLarge { limit: 1 },
            AppError::UnsupportedMediaType { found: None },
            AppError::Invalid(Vec::new()),
            AppError::RankDeficient(Box::new(RankDeficiency {
                report: RankReport {
                    rank: 0,
                    singular_values: vec![0.0],
                    rank_threshold: 1.0,
                    condition_number: None,
                },
                unreachable: Vec::new(),
            })),
            AppError::Overloaded,
            AppError::Internal(String::new()),
        ];
        let mut types: Vec<&str> = errors
            .iter()
            .map(|e| e.document().problem().problem_type)
            .collect();
        types.sort_unstable();
        types.dedup();
        assert_eq!(types.len(), errors.len());
        assert_eq!(types.len(), ProblemKind::ALL.len());
        for error in &errors {
            let document = error.document();
            assert_eq!(document.problem().status, error.status().as_u16());
            assert_eq!(document.problem().title, error.kind().title());
        }
    }
}
