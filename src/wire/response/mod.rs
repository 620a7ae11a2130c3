//! Every response document of the v1 contract, in one place: what the endpoints answer,
//! each type also the schema the OpenAPI spec gives for it.
//!
//! - [`mixing`]: the result of a mixing request, its saturation checks and a
//!   rank-deficiency refusal's diagnostics.
//! - [`writer`]: the result document's members written one by one, with the byte span of
//!   each, as the cache stores them.
//! - [`batch`]: trajectory points, their continuity and the summary.
//! - [`fields`]: `?fields=`, the members an answer carries.
//! - [`problem`]: RFC 9457 problem documents, the body of every refusal.
//! - [`allocation`]: constrained allocation and the failure what-if.

pub mod allocation;
pub mod batch;
pub mod fields;
pub mod mixing;
pub mod problem;
pub mod writer;

use serde::Serialize;
use utoipa::ToSchema;

/// `GET /healthz` and `GET /readyz`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct StatusDocument {
    /// `ok` (alive) or `ready` (serving requests).
    pub status: &'static str,
}
