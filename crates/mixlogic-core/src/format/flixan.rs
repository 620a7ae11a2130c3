//! Flixan's `.Qdr` gain-matrix listing, as its manual prints it (chapter 7, section 7.8).

use super::Heading;
use crate::MixingReport;
use std::fmt::Write;

/// A number in Fortran `E19.12` style, as Flixan prints it: `0.332385989120E+00`,
/// `-0.145540006956E-01`, twelve significant digits, mantissa in [0.1, 1).
pub fn fortran_e(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return if value.is_finite() {
            " 0.000000000000E+00".to_string()
        } else {
            format!("{value}")
        };
    }
    // Rust's `{:.11e}` is d.ddddddddddde±x, already rounded to twelve significant digits.
    let scientific = format!("{:.11e}", value.abs());
    let (mantissa, exponent) = scientific.split_once('e').unwrap_or((&scientific, "0"));
    let digits: String = mantissa.chars().filter(|c| c.is_ascii_digit()).collect();
    let exponent: i32 = exponent.parse().unwrap_or(0) + 1;
    let sign = if value < 0.0 { '-' } else { ' ' };
    let exponent_sign = if exponent < 0 { '-' } else { '+' };
    format!("{sign}0.{digits}E{exponent_sign}{:02}", exponent.abs())
}

/// The listing: title, matrix size, one line per row, then the input and output definitions.
pub fn to_flixan(report: &MixingReport, heading: &Heading) -> String {
    let mixing = &report.mixing;
    let matrix = &mixing.matrix;
    let dofs: Vec<_> = mixing.dofs().iter().collect();
    let mut text = String::new();
    let _ = writeln!(text, "Gain Matrix for ...");
    let _ = writeln!(text, "{}", heading.title);
    let _ = writeln!(
        text,
        "Matrix {}   Size = {} X {}",
        heading.name,
        matrix.nrows(),
        matrix.ncols()
    );
    let headings: Vec<String> = dofs
        .iter()
        .enumerate()
        .map(|(k, dof)| format!("{:>20}", format!("{}-{}", k + 1, dof.column_heading())))
        .collect();
    let _ = writeln!(text, "          {}", headings.join(""));
    for i in 0..matrix.nrows() {
        let row: String = (0..matrix.ncols())
            .map(|j| format!(" {:>19}", fortran_e(matrix[(i, j)])))
            .collect();
        let _ = writeln!(text, "{:>8}-Row{row}", i + 1);
    }
    let _ = writeln!(
        text,
        "Definitions of Matrix Inputs (Columns): {}",
        dofs.len()
    );
    for dof in &dofs {
        let _ = writeln!(text, "{}", dof.input_label());
    }
    let _ = writeln!(
        text,
        "Definitions of Matrix Outputs (Rows): {}",
        matrix.nrows()
    );
    for (i, output) in mixing.effectiveness.outputs.iter().enumerate() {
        let _ = writeln!(text, "Output: {} {}", i + 1, output.label());
    }
    text
}

#[cfg(test)]
mod tests {
    use super::fortran_e;

    #[test]
    fn matches_flixans_listing_style() {
        assert_eq!(fortran_e(-0.332385989120), "-0.332385989120E+00");
        assert_eq!(fortran_e(0.0419778734424), " 0.419778734424E-01");
        assert_eq!(fortran_e(0.0), " 0.000000000000E+00");
        assert_eq!(fortran_e(15.2007), " 0.152007000000E+02");
        assert_eq!(fortran_e(-5.81997413277e-18), "-0.581997413277E-17");
    }

    #[test]
    fn rounding_up_carries_into_the_exponent() {
        assert_eq!(fortran_e(0.9999999999999), " 0.100000000000E+01");
    }
}
