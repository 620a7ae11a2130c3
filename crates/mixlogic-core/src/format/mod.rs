//! Text renderings of a mixing result: Flixan's gain-matrix listing, CSV and MATLAB.

mod csv;
mod flixan;
mod matlab;

pub use csv::to_csv;
pub use flixan::{fortran_e, to_flixan};
pub use matlab::to_matlab;

/// The labels a rendering is headed with: the matrix's short name and its title, those of
/// the request being answered (a report is shared by every request of its flight condition).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Heading {
    /// The matrix's short name (`Kmix`).
    pub name: String,
    /// The matrix's title.
    pub title: String,
}

impl Heading {
    /// The heading of `problem`'s answer.
    pub fn of(problem: &crate::MixingProblem) -> Self {
        Self {
            name: problem.name.clone(),
            title: problem.title.clone(),
        }
    }
}

/// A text format of a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TextFormat {
    Flixan,
    Csv,
    Matlab,
}

impl TextFormat {
    /// Renders `report` in this format, headed by `heading` where the format has one.
    pub fn render(self, report: &crate::MixingReport, heading: &Heading) -> String {
        match self {
            TextFormat::Flixan => to_flixan(report, heading),
            TextFormat::Csv => to_csv(report),
            TextFormat::Matlab => to_matlab(report, heading),
        }
    }
}
