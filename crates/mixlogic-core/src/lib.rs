//! mixlogic-core: the pure core of mixlogic. Vehicle model → effectiveness matrix →
//! mixing logic, diagnostics, saturation, constrained allocation, trajectory continuity and
//! the text renderings of a result. No I/O, no HTTP, no serialization: requests arrive as
//! [`ProblemSpec`] and leave as [`MixingReport`] or [`MixingError`](mixing::MixingError).
//!
//! Equations are cited as `eq. 6.4 in docs/method.md`: the numbers of `docs/method.md`, which
//! follows Flixan's chapter 7, *Effector Combination Logic*.

// No unsafe code in the core, ever (the workspace only denies it: the service makes one
// exception for its allocator's setting).
#![forbid(unsafe_code)]

pub mod allocation;
pub mod canonical;
pub mod dof;
pub mod effectiveness;
pub mod format;
pub mod heap_size;
pub mod input_error;
pub mod linalg;
pub mod mixing;
pub mod plant;
mod problem;
pub mod saturation;
pub mod tolerances;
pub mod trajectory;
pub mod vehicle;

pub use problem::{
    Adjustments, MixingProblem, MixingReport, OptionsSpec, OutputStatus, ProblemSpec, Reconfigured,
    compute, heading_faults, unread_dof_weights,
};
