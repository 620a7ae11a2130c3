//! A MATLAB `.m` assignment of Kmix with its labels as comments.

use super::Heading;
use crate::MixingReport;
use crate::OutputStatus;
use std::fmt::Write;

/// MATLAB's keywords (`iskeyword`), which no variable may be named.
const KEYWORDS: [&str; 20] = [
    "break",
    "case",
    "catch",
    "classdef",
    "continue",
    "else",
    "elseif",
    "end",
    "for",
    "function",
    "global",
    "if",
    "otherwise",
    "parfor",
    "persistent",
    "return",
    "spmd",
    "switch",
    "try",
    "while",
];

/// A valid MATLAB identifier made from `name` (letters, digits, underscores, starting with a
/// letter, and no keyword): other characters become `_`, and `K_` goes before a name that
/// would not start with a letter or would be a keyword.
fn identifier(name: &str) -> String {
    let mut text: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if !text.starts_with(|c: char| c.is_ascii_alphabetic()) || KEYWORDS.contains(&text.as_str()) {
        text.insert_str(0, "K_");
    }
    text
}

/// `% title`, `% columns: ...`, then `Kmix = [ ... ];` with each row's label and effector as
/// a comment, and `off` or `failed` after the effector where its row is 0 for that reason.
pub fn to_matlab(report: &MixingReport, heading: &Heading) -> String {
    let mixing = &report.mixing;
    let matrix = &mixing.matrix;
    let name = identifier(&heading.name);
    let mut text = String::new();
    let _ = writeln!(text, "% {}", heading.title.replace('\n', " "));
    let _ = writeln!(
        text,
        "% {name}: {} outputs x {} inputs",
        matrix.nrows(),
        matrix.ncols()
    );
    let columns: Vec<&str> = mixing.dofs().iter().map(|dof| dof.name()).collect();
    let _ = writeln!(text, "% columns: {}", columns.join(", "));
    let _ = writeln!(text, "{name} = [");
    for (i, output) in mixing.effectiveness.outputs.iter().enumerate() {
        let row: Vec<String> = (0..matrix.ncols())
            .map(|j| format!("{:?}", matrix[(i, j)]))
            .collect();
        let status = match report.output_status(i) {
            OutputStatus::Active => "",
            OutputStatus::Failed => ", failed",
            OutputStatus::Off => ", off",
        };
        let _ = writeln!(
            text,
            "  {};  % {} ({}{status})",
            row.join(" "),
            output.label(),
            output.effector_name
        );
    }
    let _ = writeln!(text, "];");
    text
}

#[cfg(test)]
mod tests {
    use super::identifier;

    #[test]
    fn a_name_becomes_a_variable_matlab_accepts() {
        for (name, variable) in [
            ("Kmix", "Kmix"),
            ("Kmix-1 ascent", "Kmix_1_ascent"),
            ("1abc", "K_1abc"),
            ("", "K_"),
            ("end", "K_end"),
            ("function", "K_function"),
            ("endgame", "endgame"),
            ("End", "End"),
        ] {
            assert_eq!(identifier(name), variable, "{name:?}");
        }
    }
}
