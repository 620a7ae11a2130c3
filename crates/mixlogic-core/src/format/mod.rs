//! Text renderings of a mixing result: Flixan's gain-matrix listing, CSV and MATLAB.

mod csv;
mod flixan;
mod matlab;

pub use csv::to_csv;
pub use flixan::{fortran_e, to_flixan};
pub use matlab::to_matlab;

/// A text format of a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TextFormat {
    Flixan,
    Csv,
    Matlab,
}

impl TextFormat {
    /// Renders `report` in this format.
    pub fn render(self, report: &crate::MixingReport) -> String {
        match self {
            TextFormat::Flixan => to_flixan(report),
            TextFormat::Csv => to_csv(report),
            TextFormat::Matlab => to_matlab(report),
        }
    }
}
