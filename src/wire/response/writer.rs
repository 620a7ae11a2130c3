//! The result document written straight into a byte buffer: the bytes serde_json writes for
//! a [`MixingDocument`], in about half the instructions.
//!
//! A cache miss spends more time writing its result document than computing it. Its numbers
//! are formatted by zmij, as serde_json formats them, but serde_json also escapes every key
//! and string byte by byte and formats each label through `core::fmt`. Here keys are written
//! as they are, strings that need no escape are copied whole, and the three matrices are
//! written row by row. The small members (diagnostics, warnings, saturation checks,
//! reconfiguration) are left to serde_json. A test holds the two writers to the same bytes.

use super::mixing::{MixingDocument, OutputDocument};
use faer::Mat;
use mixlogic_core::MixingReport;
use std::fmt::Write as _;

/// Writes the JSON result document of `report` into `out`: the writer of the cache's
/// entries.
pub fn write_result_document(report: &MixingReport, out: &mut Vec<u8>) -> serde_json::Result<()> {
    write_document(out, &MixingDocument::new(report))
}

/// Writes `document` into `out` as compact JSON, byte for byte what
/// `serde_json::to_writer(out, document)` writes.
pub fn write_document(out: &mut Vec<u8>, document: &MixingDocument<'_>) -> serde_json::Result<()> {
    // Every member is named, so that a member added to the document fails to compile here
    // until it is written.
    let MixingDocument {
        name,
        title,
        dofs,
        inputs,
        outputs,
        matrix,
        normalized_matrix,
        effectiveness,
        diagnostics,
        warnings,
        saturation,
        reconfiguration,
    } = document;
    out.extend_from_slice(b"{\"name\":");
    string(out, name)?;
    out.extend_from_slice(b",\"title\":");
    string(out, title)?;
    out.extend_from_slice(b",\"dofs\":");
    strings(out, dofs)?;
    out.extend_from_slice(b",\"inputs\":");
    strings(out, inputs)?;
    out.extend_from_slice(b",\"outputs\":[");
    let mut label = String::new();
    for (index, output) in outputs.iter().enumerate() {
        if index > 0 {
            out.push(b',');
        }
        write_output(out, output, &mut label)?;
    }
    out.extend_from_slice(b"],\"matrix\":");
    rows(out, matrix.0);
    out.extend_from_slice(b",\"normalized_matrix\":");
    rows(out, normalized_matrix.0);
    out.extend_from_slice(b",\"effectiveness\":");
    rows(out, effectiveness.0);
    out.extend_from_slice(b",\"diagnostics\":");
    serde_json::to_writer(&mut *out, diagnostics)?;
    out.extend_from_slice(b",\"warnings\":");
    serde_json::to_writer(&mut *out, warnings)?;
    if let Some(saturation) = saturation {
        out.extend_from_slice(b",\"saturation\":");
        serde_json::to_writer(&mut *out, saturation)?;
    }
    if let Some(reconfiguration) = reconfiguration {
        out.extend_from_slice(b",\"reconfiguration\":");
        serde_json::to_writer(&mut *out, reconfiguration)?;
    }
    out.push(b'}');
    Ok(())
}

/// One member of `outputs`; `label` is a scratch buffer for the output's label.
fn write_output(
    out: &mut Vec<u8>,
    output: &OutputDocument,
    label: &mut String,
) -> serde_json::Result<()> {
    let OutputDocument {
        label: output_label,
        effector,
        kind,
        max,
        min,
        unit,
        failed,
    } = output;
    label.clear();
    // Writing into a String cannot fail.
    let _ = write!(label, "{}", output_label.0);
    out.extend_from_slice(b"{\"label\":");
    string(out, label)?;
    out.extend_from_slice(b",\"effector\":");
    string(out, effector)?;
    out.extend_from_slice(b",\"kind\":");
    string(out, kind)?;
    out.extend_from_slice(b",\"max\":");
    number(out, *max);
    if let Some(min) = min {
        out.extend_from_slice(b",\"min\":");
        number(out, *min);
    }
    out.extend_from_slice(b",\"unit\":");
    string(out, unit)?;
    if *failed {
        out.extend_from_slice(b",\"failed\":true");
    }
    out.push(b'}');
    Ok(())
}

/// `text` as a JSON string: copied whole when no byte of it needs an escape, else written by
/// serde_json.
fn string(out: &mut Vec<u8>, text: &str) -> serde_json::Result<()> {
    let plain = text
        .bytes()
        .all(|byte| byte >= 0x20 && byte != b'"' && byte != b'\\');
    if plain {
        out.push(b'"');
        out.extend_from_slice(text.as_bytes());
        out.push(b'"');
        Ok(())
    } else {
        serde_json::to_writer(out, text)
    }
}

/// A JSON array of strings.
fn strings(out: &mut Vec<u8>, texts: &[&str]) -> serde_json::Result<()> {
    out.push(b'[');
    for (index, text) in texts.iter().enumerate() {
        if index > 0 {
            out.push(b',');
        }
        string(out, text)?;
    }
    out.push(b']');
    Ok(())
}

/// A number as serde_json writes an `f64`: its shortest round-trip form by zmij, `null` when
/// it is not finite.
fn number(out: &mut Vec<u8>, value: f64) {
    if value.is_finite() {
        let mut buffer = zmij::Buffer::new();
        out.extend_from_slice(buffer.format_finite(value).as_bytes());
    } else {
        out.extend_from_slice(b"null");
    }
}

/// A matrix as the array of its rows, each an array of numbers.
fn rows(out: &mut Vec<u8>, matrix: &Mat<f64>) {
    out.push(b'[');
    for i in 0..matrix.nrows() {
        if i > 0 {
            out.push(b',');
        }
        out.push(b'[');
        for j in 0..matrix.ncols() {
            if j > 0 {
                out.push(b',');
            }
            number(out, matrix[(i, j)]);
        }
        out.push(b']');
    }
    out.push(b']');
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::parse::parse_problem;
    use crate::wire::request::MixingRequest;
    use mixlogic_core::compute;
    use serde_json::{Value, json};

    /// The document of `request` by both writers.
    fn both(request: &Value) -> (String, String) {
        let problem = parse_problem::<MixingRequest>(&serde_json::to_vec(request).unwrap())
            .expect("a valid request");
        let report = compute(&problem).expect("full rank");
        let document = MixingDocument::new(&report);
        let mut direct = Vec::new();
        write_document(&mut direct, &document).expect("writes");
        let reference = serde_json::to_string(&document).expect("serializes");
        (String::from_utf8(direct).expect("UTF-8"), reference)
    }

    fn fixture(name: &str) -> Value {
        let path = format!(
            "{}/fixtures/{name}.request.json",
            env!("CARGO_MANIFEST_DIR")
        );
        serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("JSON")
    }

    #[test]
    fn every_fixture_is_written_as_serde_json_writes_it() {
        let directory = format!("{}/fixtures", env!("CARGO_MANIFEST_DIR"));
        let mut names: Vec<String> = std::fs::read_dir(directory)
            .expect("fixtures/")
            .filter_map(|entry| {
                let name = entry.ok()?.file_name().into_string().ok()?;
                Some(name.strip_suffix(".request.json")?.to_string())
            })
            .collect();
        names.sort();
        assert!(names.len() >= 9, "{names:?}");
        for name in names {
            let (direct, reference) = both(&fixture(&name));
            assert_eq!(direct, reference, "{name}");
        }
    }

    #[test]
    fn names_that_need_escapes_saturation_and_failures_are_written_as_serde_json_writes_them() {
        let mut request = fixture("multi_boost_6dof");
        request["name"] = json!("K\"mix\\1\u{7}");
        request["title"] = json!("Mixing \u{e9}\u{1f680} \n logic");
        request["vehicle"]["engines"][0]["name"] = json!("SSME \"1\"\t\u{0}");
        request["demands"] = json!([
            [0.1, 0.2, 0.3, 0.0, 0.0, 1.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ]);
        request["failures"] = json!([{"effector": "SSME \"1\"\t\u{0}", "mode": "off"}]);
        let (direct, reference) = both(&request);
        assert!(reference.contains("\"saturation\""), "{reference}");
        assert!(reference.contains("\"reconfiguration\""), "{reference}");
        assert!(reference.contains("\\\"1\\\"\\t\\u0000"), "{reference}");
        assert_eq!(direct, reference);
    }

    #[test]
    fn numbers_are_written_as_serde_json_writes_them() {
        for value in [
            0.0,
            -0.0,
            1.0,
            -1.5e-300,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            0.1 + 0.2,
            1e21,
            1e-7,
            123_456_789.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            let mut direct = Vec::new();
            number(&mut direct, value);
            let reference = serde_json::to_string(&value).expect("serializes");
            assert_eq!(
                String::from_utf8(direct).expect("UTF-8"),
                reference,
                "{value:e}"
            );
        }
    }
}
