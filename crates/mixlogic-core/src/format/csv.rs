//! A labelled CSV table of Kmix: one row per output, one column per DOF.

use crate::MixingReport;
use std::fmt::Write;

/// Quotes a field when it holds a comma, quote or line break (RFC 4180).
fn field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// Header `output,effector,kind,min,max,unit,status,<dof>...`, then one line per row of
/// Kmix: the output's label, effector, kind, limits δmin and δmax in its unit, and status
/// (`active`, `failed` or `off`; the rows of the last two are 0). Numbers are written in
/// Rust's shortest round-trip form, so they read back bit for bit.
pub fn to_csv(report: &MixingReport) -> String {
    let mixing = &report.mixing;
    let mut text = String::from("output,effector,kind,min,max,unit,status");
    for dof in mixing.dofs().iter() {
        text.push(',');
        text.push_str(dof.name());
    }
    text.push('\n');
    for (i, output) in mixing.effectiveness.outputs.iter().enumerate() {
        let _ = write!(
            text,
            "{},{},{},{:?},{:?},{},{}",
            field(&output.label().to_string()),
            field(&output.effector_name),
            output.kind.name(),
            output.min_command(),
            output.max_command(),
            field(output.unit()),
            report.output_status(i).name()
        );
        for j in 0..mixing.matrix.ncols() {
            let _ = write!(text, ",{:?}", mixing.matrix[(i, j)]);
        }
        text.push('\n');
    }
    text
}
