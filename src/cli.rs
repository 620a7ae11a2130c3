//! The `mixlogic compute` command: request files in, result documents out.

use crate::wire::parse::{RequestError, parse_problem};
use crate::wire::request::MixingRequest;
use crate::wire::result::{MixingDocument, RankDeficiencyDocument};
use mixlogic_core::compute;
use mixlogic_core::format::TextFormat;
use mixlogic_core::mixing::MixingError;
use std::fmt;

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
#[derive(Debug)]
pub enum ComputeFailure {
    Request(RequestError),
    Mixing(MixingError, usize),
}

impl fmt::Display for ComputeFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ComputeFailure::Request(RequestError::Syntax {
                message,
                line,
                column,
            }) => {
                write!(
                    f,
                    "not valid JSON at line {line} column {column}: {message}"
                )
            }
            ComputeFailure::Request(RequestError::Invalid(errors)) => {
                let lines: Vec<String> = errors.iter().map(ToString::to_string).collect();
                write!(f, "invalid request:\n  {}", lines.join("\n  "))
            }
            ComputeFailure::Mixing(
                MixingError::RankDeficient {
                    report,
                    unreachable,
                },
                required,
            ) => {
                let document = RankDeficiencyDocument::new(report, unreachable, *required);
                write!(
                    f,
                    "rank deficient: rank {} of {} required; unreachable: {}; singular values {:?}",
                    document.rank,
                    document.required_rank,
                    document.unreachable.join(", "),
                    document.singular_values
                )
            }
            ComputeFailure::Mixing(MixingError::NoConvergence, _) => {
                write!(f, "the singular value decomposition did not converge")
            }
        }
    }
}

/// Computes the request in `bytes` and renders it in `format`.
pub fn compute_text(bytes: &[u8], format: ComputeFormat) -> Result<String, ComputeFailure> {
    let problem = parse_problem::<MixingRequest>(bytes).map_err(ComputeFailure::Request)?;
    let report =
        compute(&problem).map_err(|error| ComputeFailure::Mixing(error, problem.dofs.len()))?;
    Ok(match format {
        ComputeFormat::Json => {
            let mut text = serde_json::to_string_pretty(&MixingDocument::new(&report))
                .unwrap_or_else(|error| format!("{{\"error\": \"{error}\"}}"));
            text.push('\n');
            text
        }
        ComputeFormat::Flixan => TextFormat::Flixan.render(&report),
        ComputeFormat::Csv => TextFormat::Csv.render(&report),
        ComputeFormat::Matlab => TextFormat::Matlab.render(&report),
    })
}
