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

/// Header `output,effector,kind,max,unit,<dof>...`, then one line per row of Kmix. Numbers
/// are written in Rust's shortest round-trip form, so they read back bit for bit.
pub fn to_csv(report: &MixingReport) -> String {
    let mixing = &report.mixing;
    let mut text = String::from("output,effector,kind,max,unit");
    for dof in mixing.dofs().iter() {
        text.push(',');
        text.push_str(dof.name());
    }
    text.push('\n');
    for (i, output) in mixing.effectiveness.outputs.iter().enumerate() {
        let _ = write!(
            text,
            "{},{},{},{:?},{}",
            field(&output.label().to_string()),
            field(&output.effector_name),
            output.kind.name(),
            output.max,
            output.kind.unit()
        );
        for j in 0..mixing.matrix.ncols() {
            let _ = write!(text, ",{:?}", mixing.matrix[(i, j)]);
        }
        text.push('\n');
    }
    text
}
