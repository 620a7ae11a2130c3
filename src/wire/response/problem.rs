//! RFC 9457 problem documents: the body of every error response. Which problem a refusal is
//! and how it is worded is decided in one place, `AppError` in the service's `http::error`;
//! the kinds of problem, their types, titles and statuses are listed here, once, and the
//! OpenAPI spec gives each its own schema from this list.

use super::mixing::RankDeficiencyDocument;
use serde::Serialize;
use serde_json::{Value, json};
use utoipa::ToSchema;

/// One kind of problem: its `type` URI, `title` and HTTP status are fixed per kind, so a
/// client tells problems apart by `type` alone (the spec's discriminator).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProblemKind {
    /// 400: the body is not JSON.
    NotJson,
    /// 400: the query string names an unknown parameter or value.
    BadQuery,
    /// 400: the body could not be read or decoded.
    BodyUnreadable,
    /// 404: no such route, or no such cached result.
    NotFound,
    /// 405: the route does not answer the method.
    MethodNotAllowed,
    /// 406: none of the accepted media types can be produced.
    NotAcceptable,
    /// 408: the request took longer than the request timeout.
    Timeout,
    /// 412: `If-None-Match` matched on a method other than GET or HEAD.
    PreconditionFailed,
    /// 413: the body, as sent or decompressed, exceeds the limit.
    PayloadTooLarge,
    /// 415: the body is not declared JSON, or has a content coding the service cannot decode.
    UnsupportedMediaType,
    /// 422: the request breaks the schema or the rules.
    InvalidRequest,
    /// 422: the effectors cannot reach every demanded direction.
    RankDeficient,
    /// 503: too many requests at once.
    Overloaded,
    /// 500: a bug.
    Internal,
}

impl ProblemKind {
    /// Every kind, in order of status.
    pub const ALL: [ProblemKind; 14] = [
        ProblemKind::NotJson,
        ProblemKind::BadQuery,
        ProblemKind::BodyUnreadable,
        ProblemKind::NotFound,
        ProblemKind::MethodNotAllowed,
        ProblemKind::NotAcceptable,
        ProblemKind::Timeout,
        ProblemKind::PreconditionFailed,
        ProblemKind::PayloadTooLarge,
        ProblemKind::UnsupportedMediaType,
        ProblemKind::InvalidRequest,
        ProblemKind::RankDeficient,
        ProblemKind::Overloaded,
        ProblemKind::Internal,
    ];

    /// The kind's `type`, a stable URI for programs to switch on.
    pub fn uri(self) -> &'static str {
        match self {
            ProblemKind::NotJson => "urn:mixlogic:problem:not-json",
            ProblemKind::BadQuery => "urn:mixlogic:problem:bad-query",
            ProblemKind::BodyUnreadable => "urn:mixlogic:problem:body-unreadable",
            ProblemKind::NotFound => "urn:mixlogic:problem:not-found",
            ProblemKind::MethodNotAllowed => "urn:mixlogic:problem:method-not-allowed",
            ProblemKind::NotAcceptable => "urn:mixlogic:problem:not-acceptable",
            ProblemKind::Timeout => "urn:mixlogic:problem:timeout",
            ProblemKind::PreconditionFailed => "urn:mixlogic:problem:precondition-failed",
            ProblemKind::PayloadTooLarge => "urn:mixlogic:problem:payload-too-large",
            ProblemKind::UnsupportedMediaType => "urn:mixlogic:problem:unsupported-media-type",
            ProblemKind::InvalidRequest => "urn:mixlogic:problem:invalid-request",
            ProblemKind::RankDeficient => "urn:mixlogic:problem:rank-deficient",
            ProblemKind::Overloaded => "urn:mixlogic:problem:overloaded",
            ProblemKind::Internal => "urn:mixlogic:problem:internal",
        }
    }

    /// A short summary of the kind, the same for every occurrence.
    pub fn title(self) -> &'static str {
        match self {
            ProblemKind::NotJson => "The body is not JSON",
            ProblemKind::BadQuery => "Bad query string",
            ProblemKind::BodyUnreadable => "The body could not be read",
            ProblemKind::NotFound => "Not found",
            ProblemKind::MethodNotAllowed => "Method not allowed",
            ProblemKind::NotAcceptable => "Not acceptable",
            ProblemKind::Timeout => "Request timeout",
            ProblemKind::PreconditionFailed => "Precondition failed",
            ProblemKind::PayloadTooLarge => "Payload too large",
            ProblemKind::UnsupportedMediaType => "Unsupported media type",
            ProblemKind::InvalidRequest => "The request breaks the schema or the rules",
            ProblemKind::RankDeficient => "The effectors cannot reach every demanded direction",
            ProblemKind::Overloaded => "Service overloaded",
            ProblemKind::Internal => "Internal server error",
        }
    }

    /// The HTTP status of every problem of this kind.
    pub fn status(self) -> u16 {
        match self {
            ProblemKind::NotJson | ProblemKind::BadQuery | ProblemKind::BodyUnreadable => 400,
            ProblemKind::NotFound => 404,
            ProblemKind::MethodNotAllowed => 405,
            ProblemKind::NotAcceptable => 406,
            ProblemKind::Timeout => 408,
            ProblemKind::PreconditionFailed => 412,
            ProblemKind::PayloadTooLarge => 413,
            ProblemKind::UnsupportedMediaType => 415,
            ProblemKind::InvalidRequest | ProblemKind::RankDeficient => 422,
            ProblemKind::Overloaded => 503,
            ProblemKind::Internal => 500,
        }
    }

    /// The name of the kind's schema in the OpenAPI spec (`NotJsonProblem`).
    pub fn schema_name(self) -> &'static str {
        match self {
            ProblemKind::NotJson => "NotJsonProblem",
            ProblemKind::BadQuery => "BadQueryProblem",
            ProblemKind::BodyUnreadable => "BodyUnreadableProblem",
            ProblemKind::NotFound => "NotFoundProblem",
            ProblemKind::MethodNotAllowed => "MethodNotAllowedProblem",
            ProblemKind::NotAcceptable => "NotAcceptableProblem",
            ProblemKind::Timeout => "TimeoutProblem",
            ProblemKind::PreconditionFailed => "PreconditionFailedProblem",
            ProblemKind::PayloadTooLarge => "PayloadTooLargeProblem",
            ProblemKind::UnsupportedMediaType => "UnsupportedMediaTypeProblem",
            ProblemKind::InvalidRequest => "InvalidRequestProblem",
            ProblemKind::RankDeficient => "RankDeficientProblem",
            ProblemKind::Overloaded => "OverloadedProblem",
            ProblemKind::Internal => "InternalProblem",
        }
    }

    /// The kinds a response of `status` can carry.
    pub fn of_status(status: u16) -> impl Iterator<Item = ProblemKind> {
        Self::ALL
            .into_iter()
            .filter(move |kind| kind.status() == status)
    }

    /// The JSON Schema of this kind's documents: `type`, `title` and `status` as constants,
    /// `detail`, `errors` and, for a rank deficiency, the rank diagnostics. `schemas` are
    /// the spec's component schemas, where [`ProblemDocument`] and
    /// [`RankDeficiencyDocument`] are.
    pub fn schema(self, schemas: &serde_json::Map<String, Value>) -> Value {
        let base = &schemas[ProblemDocument::name().as_ref()];
        let mut properties = base["properties"].clone();
        let mut required = base["required"].clone();
        let constant = |value: Value, kind: &str, description: &str| json!({"type": kind, "const": value, "description": description});
        properties["type"] = constant(
            json!(self.uri()),
            "string",
            "The kind of problem, for programs to switch on.",
        );
        properties["title"] = constant(
            json!(self.title()),
            "string",
            "A short summary of the kind of problem.",
        );
        properties["status"] = constant(json!(self.status()), "integer", "The HTTP status.");
        if self == ProblemKind::RankDeficient {
            let diagnostics = &schemas[RankDeficiencyDocument::name().as_ref()];
            if let (Some(into), Some(from)) = (
                properties.as_object_mut(),
                diagnostics["properties"].as_object(),
            ) {
                into.extend(from.clone());
            }
            if let (Some(into), Some(from)) =
                (required.as_array_mut(), diagnostics["required"].as_array())
            {
                into.extend(from.iter().cloned());
            }
        }
        json!({
            "type": "object",
            "description": format!("The problem document of `{}` ({}).", self.uri(), self.status()),
            "properties": properties,
            "required": required,
        })
    }
}

/// The schema of a problem of one of `kinds`: the kind's schema itself, or a `oneOf` of them
/// told apart by the `type` discriminator.
pub fn problem_schema(kinds: &[ProblemKind]) -> Value {
    let reference = |kind: &ProblemKind| format!("#/components/schemas/{}", kind.schema_name());
    match kinds {
        [kind] => json!({"$ref": reference(kind)}),
        _ => json!({
            "oneOf": kinds.iter().map(|kind| json!({"$ref": reference(kind)})).collect::<Vec<_>>(),
            "discriminator": {
                "propertyName": "type",
                "mapping": kinds
                    .iter()
                    .map(|kind| (kind.uri().to_string(), json!(reference(kind))))
                    .collect::<serde_json::Map<_, _>>(),
            },
        }),
    }
}

/// One input fault.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct FieldError {
    /// RFC 6901 JSON pointer to the faulty value in the request body (`/vehicle/mass`);
    /// the empty string is the whole body.
    pub pointer: String,
    /// What is wrong, as a sentence fragment a user can act on (`must be > 0, got -3`).
    pub message: String,
}

/// An RFC 9457 problem document: the members of every error response. The spec gives each
/// [`ProblemKind`] its own schema of these members.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ProblemDocument {
    /// A URI naming the kind of problem (`urn:mixlogic:problem:invalid-request`); stable,
    /// for programs to switch on.
    #[serde(rename = "type")]
    pub problem_type: &'static str,
    /// A short summary of the kind of problem, the same for every occurrence.
    pub title: &'static str,
    /// The HTTP status code.
    pub status: u16,
    /// What went wrong in this request.
    pub detail: String,
    /// The input faults, each located by JSON pointer; empty when the problem is not
    /// about a field.
    pub errors: Vec<FieldError>,
}

impl ProblemDocument {
    /// A problem of `kind` saying `detail`, with the input faults `errors`.
    pub fn new(kind: ProblemKind, detail: String, errors: Vec<FieldError>) -> Self {
        Self {
            problem_type: kind.uri(),
            title: kind.title(),
            status: kind.status(),
            detail,
            errors,
        }
    }
}

/// The problem document of `urn:mixlogic:problem:rank-deficient`: the problem members and
/// the rank diagnostics with the directions no effector reaches.
#[derive(Debug, Clone, Serialize)]
pub struct RankDeficientProblem {
    /// The problem members.
    #[serde(flatten)]
    pub problem: ProblemDocument,
    /// The rank diagnostics.
    #[serde(flatten)]
    pub diagnostics: RankDeficiencyDocument,
}

/// The body of an error response. In the spec, a batch point's `error`: `invalid-request`,
/// `rank-deficient` or `internal`, told apart by `type`.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum ProblemBody {
    /// Every problem but rank deficiency.
    Plain(ProblemDocument),
    /// A rank-deficient request.
    RankDeficient(RankDeficientProblem),
}

/// A placeholder the spec's builder replaces by [`problem_schema`] of
/// [`ProblemBody::POINT_PROBLEMS`]; it brings in the schemas the kinds' schemas are made of.
impl utoipa::PartialSchema for ProblemBody {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        utoipa::openapi::schema::ObjectBuilder::new().into()
    }
}

impl ToSchema for ProblemBody {
    fn schemas(
        schemas: &mut Vec<(
            String,
            utoipa::openapi::RefOr<utoipa::openapi::schema::Schema>,
        )>,
    ) {
        use utoipa::PartialSchema;
        for (name, schema) in [
            (ProblemDocument::name(), ProblemDocument::schema()),
            (
                RankDeficiencyDocument::name(),
                RankDeficiencyDocument::schema(),
            ),
        ] {
            schemas.push((name.into(), schema));
        }
        <ProblemDocument as ToSchema>::schemas(schemas);
        <RankDeficiencyDocument as ToSchema>::schemas(schemas);
    }
}

impl ProblemBody {
    /// The kinds a batch point's problem is one of: its request refused, or (a bug, logged)
    /// its computation failed.
    pub const POINT_PROBLEMS: [ProblemKind; 3] = [
        ProblemKind::InvalidRequest,
        ProblemKind::RankDeficient,
        ProblemKind::Internal,
    ];

    /// The problem members.
    pub fn problem(&self) -> &ProblemDocument {
        match self {
            ProblemBody::Plain(problem) => problem,
            ProblemBody::RankDeficient(document) => &document.problem,
        }
    }
}
