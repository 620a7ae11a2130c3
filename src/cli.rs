//! The `mixlogic compute` command: request files in, result documents out.

use crate::wire::parse::{RequestError, parse_problem};
use crate::wire::request::MixingRequest;
use crate::wire::response::mixing::MixingDocument;
use mixlogic_core::compute;
use mixlogic_core::format::{Heading, TextFormat};
use mixlogic_core::mixing::MixingError;

/// Output formats of `mixlogic compute`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ComputeFormat {
    /// The result document (pretty JSON).
    Json,
    /// Flixan's gain-matrix listing.
    Flixan,
    /// A labelled CSV table of Kmix.
    Csv,
    /// A MATLAB assignment of Kmix.
    Matlab,
}

/// Why a request could not be turned into a result.
#[derive(Debug, thiserror::Error)]
pub enum ComputeFailure {
    /// The request is not JSON, or breaks the schema or the rules.
    #[error(transparent)]
    Request(#[from] RequestError),
    /// No mixing matrix exists for it.
    #[error("no mixing matrix: {0}")]
    Mixing(#[from] MixingError),
    /// The result document could not be written.
    #[error("cannot write the result document: {0}")]
    Document(#[from] serde_json::Error),
}

/// Computes the request in `bytes` and renders it in `format`.
pub fn compute_text(bytes: &[u8], format: ComputeFormat) -> Result<String, ComputeFailure> {
    let problem = parse_problem::<MixingRequest>(bytes)?;
    let report = compute(&problem)?;
    let heading = Heading::of(&problem);
    Ok(match format {
        ComputeFormat::Json => {
            let document = MixingDocument::new(&report, &heading);
            let mut text = serde_json::to_string_pretty(&document)?;
            text.push('\n');
            text
        }
        ComputeFormat::Flixan => TextFormat::Flixan.render(&report, &heading),
        ComputeFormat::Csv => TextFormat::Csv.render(&report, &heading),
        ComputeFormat::Matlab => TextFormat::Matlab.render(&report, &heading),
    })
}
