//! RFC 9457 problem documents: the body of every error response. Which problem a refusal is
//! and how it is worded is decided in one place, `AppError` in the service's `http::error`.

use super::mixing::RankDeficiencyDocument;
use serde::Serialize;
use utoipa::openapi::RefOr;
use utoipa::openapi::schema::{AnyOfBuilder, Ref, Schema};
use utoipa::{PartialSchema, ToSchema};

/// One input fault.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct FieldError {
    /// RFC 6901 JSON pointer to the faulty value in the request body (`/vehicle/mass`);
    /// the empty string is the whole body.
    pub pointer: String,
    /// What is wrong, as a sentence fragment a user can act on (`must be > 0, got -3`).
    pub message: String,
}

/// An RFC 9457 problem document: the body of every error response.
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

/// The problem document of `urn:mixlogic:problem:rank-deficient`: the problem members and
/// the rank diagnostics with the directions no effector reaches.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct RankDeficientProblem {
    /// The problem members.
    #[serde(flatten)]
    pub problem: ProblemDocument,
    /// The rank diagnostics.
    #[serde(flatten)]
    pub diagnostics: RankDeficiencyDocument,
}

/// The body of an error response.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum ProblemBody {
    /// Every problem but rank deficiency.
    Plain(ProblemDocument),
    /// A rank-deficient request.
    RankDeficient(RankDeficientProblem),
}

/// `anyOf` rather than the `oneOf` an untagged enum derives: a rank-deficient problem is a
/// problem document too, so it matches both.
impl PartialSchema for ProblemBody {
    fn schema() -> RefOr<Schema> {
        AnyOfBuilder::new()
            .item(Ref::from_schema_name(ProblemDocument::name()))
            .item(Ref::from_schema_name(RankDeficientProblem::name()))
            .description(Some(
                "A problem document; a rank-deficient request's also carries the rank \
                 diagnostics.",
            ))
            .into()
    }
}

impl ToSchema for ProblemBody {
    fn schemas(schemas: &mut Vec<(String, RefOr<Schema>)>) {
        schemas.push((ProblemDocument::name().into(), ProblemDocument::schema()));
        <ProblemDocument as ToSchema>::schemas(schemas);
        schemas.push((
            RankDeficientProblem::name().into(),
            RankDeficientProblem::schema(),
        ));
        <RankDeficientProblem as ToSchema>::schemas(schemas);
    }
}

impl ProblemBody {
    /// The problem members.
    pub fn problem(&self) -> &ProblemDocument {
        match self {
            ProblemBody::Plain(problem) => problem,
            ProblemBody::RankDeficient(document) => &document.problem,
        }
    }
}
