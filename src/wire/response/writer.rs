//! The result document written straight into a byte buffer: the bytes serde_json writes for
//! a [`MixingDocument`], in about half the instructions.
//!
//! A cache miss spends more time writing its result document than computing it. Its numbers
//! are formatted by zmij, as serde_json formats them, but serde_json also escapes every key
//! and string byte by byte and formats each label through `core::fmt`. Here keys are written
//! as they are, strings that need no escape are copied whole, and the three matrices are
//! written row by row. The small members (diagnostics, warnings, saturation checks,
//! reconfiguration) are left to serde_json. A test holds the two writers to the same bytes.

use super::fields::{Fields, Members as _, ResultMember};
use super::mixing::{MixingDocument, OutputDocument};
use faer::Mat;
use mixlogic_core::MixingReport;
use mixlogic_core::format::Heading;
use std::fmt::Write as _;
use std::ops::Range;

/// Where one top-level member lies in a written document: its bytes `"name":value`.
pub type Span = (ResultMember, Range<usize>);

/// Writes into `out` every member of `report`'s result document that depends on the flight
/// condition alone (see [`write_members`]): the writer of the cache's entries.
pub fn write_result_document(
    report: &MixingReport,
    out: &mut Vec<u8>,
    spans: &mut Vec<Span>,
) -> serde_json::Result<()> {
    write_members(report, Fields::all(), out, spans)
}

/// Writes into `out` the members of `report`'s result document that `fields` selects, among
/// those that depend on the flight condition alone (all but `name` and `title`, which are
/// the request's, and `cache_key` and `cached`, which are the response's): separated by
/// commas, without braces, each member's span recorded in `spans`. The writer of the
/// cache's entries (with every field: [`write_result_document`]), and of the members a
/// `?fields=` request asks of an entry whose document is not written yet.
pub fn write_members(
    report: &MixingReport,
    fields: Fields<ResultMember>,
    out: &mut Vec<u8>,
    spans: &mut Vec<Span>,
) -> serde_json::Result<()> {
    // The document's name and title are not written here: an empty heading allocates
    // nothing.
    let heading = Heading {
        name: String::new(),
        title: String::new(),
    };
    members(out, &MixingDocument::new(report, &heading), fields, spans)
}

/// Writes `document` into `out` as compact JSON, byte for byte what
/// `serde_json::to_writer(out, document)` writes.
pub fn write_document(out: &mut Vec<u8>, document: &MixingDocument<'_>) -> serde_json::Result<()> {
    out.extend_from_slice(b"{\"name\":");
    string(out, document.name)?;
    out.extend_from_slice(b",\"title\":");
    string(out, document.title)?;
    out.push(b',');
    members(out, document, Fields::all(), &mut Vec::new())?;
    out.push(b'}');
    Ok(())
}

/// Writes the selected members of `document` after its title, comma-separated, recording
/// their spans.
fn members(
    out: &mut Vec<u8>,
    document: &MixingDocument<'_>,
    fields: Fields<ResultMember>,
    spans: &mut Vec<Span>,
) -> serde_json::Result<()> {
    // Every member is named, so that a member added to the document fails to compile here
    // until it is written.
    let MixingDocument {
        // The request's, written per response.
        name: _,
        title: _,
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
    let mut member = Member {
        out,
        spans,
        fields,
        first: true,
        start: None,
    };
    if member.begin(ResultMember::Dofs) {
        strings(member.out, dofs)?;
        member.end();
    }
    if member.begin(ResultMember::Inputs) {
        strings(member.out, inputs)?;
        member.end();
    }
    if member.begin(ResultMember::Outputs) {
        let out = &mut *member.out;
        out.push(b'[');
        let mut label = String::new();
        for (index, output) in outputs.iter().enumerate() {
            if index > 0 {
                out.push(b',');
            }
            write_output(out, output, &mut label)?;
        }
        out.push(b']');
        member.end();
    }
    for (name, written) in [
        (ResultMember::Matrix, matrix),
        (ResultMember::NormalizedMatrix, normalized_matrix),
        (ResultMember::Effectiveness, effectiveness),
    ] {
        if member.begin(name) {
            rows(member.out, written.0);
            member.end();
        }
    }
    if member.begin(ResultMember::Diagnostics) {
        serde_json::to_writer(&mut *member.out, diagnostics)?;
        member.end();
    }
    if member.begin(ResultMember::Warnings) {
        serde_json::to_writer(&mut *member.out, warnings)?;
        member.end();
    }
    if let Some(saturation) = saturation
        && member.begin(ResultMember::Saturation)
    {
        serde_json::to_writer(&mut *member.out, saturation)?;
        member.end();
    }
    if let Some(reconfiguration) = reconfiguration
        && member.begin(ResultMember::Reconfiguration)
    {
        serde_json::to_writer(&mut *member.out, reconfiguration)?;
        member.end();
    }
    Ok(())
}

/// Writes members one after another: the separator and key, then (by the caller) the
/// value, then the span.
struct Member<'a> {
    out: &'a mut Vec<u8>,
    spans: &'a mut Vec<Span>,
    fields: Fields<ResultMember>,
    /// Whether no member was written yet (it takes no separator).
    first: bool,
    /// The member being written and where it began.
    start: Option<(ResultMember, usize)>,
}

impl Member<'_> {
    /// Starts `member` when it is selected: its separator and key. Returns whether it is.
    fn begin(&mut self, member: ResultMember) -> bool {
        if !self.fields.contains(member) {
            return false;
        }
        if !self.first {
            self.out.push(b',');
        }
        self.first = false;
        let start = self.out.len();
        self.out.push(b'"');
        self.out.extend_from_slice(member.name().as_bytes());
        self.out.extend_from_slice(b"\":");
        self.start = Some((member, start));
        true
    }

    /// Ends the member begun last, recording its span.
    fn end(&mut self) {
        if let Some((member, start)) = self.start.take() {
            self.spans.push((member, start..self.out.len()));
        }
    }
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
        off,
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
    if *off {
        out.extend_from_slice(b",\"off\":true");
    }
    out.push(b'}');
    Ok(())
}

/// `text` as a JSON string: copied whole when no byte of it needs an escape, else written by
/// serde_json.
pub fn string(out: &mut Vec<u8>, text: &str) -> serde_json::Result<()> {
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
        let heading = Heading::of(&problem);
        let document = MixingDocument::new(&report, &heading);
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

    /// Each recorded span is one member as serde_json writes it, and a selection writes the
    /// selected members only, in document order, kept or not.
    #[test]
    fn members_and_their_spans_are_the_documents_members() {
        let mut request = fixture("multi_boost_6dof");
        request["demands"] = json!([[0.1, 0.2, 0.3, 0.0, 0.0, 1.0]]);
        request["failures"] = json!([{"effector": "SSME-1", "mode": "off"}]);
        let problem = parse_problem::<MixingRequest>(&serde_json::to_vec(&request).unwrap())
            .expect("a valid request");
        let report = compute(&problem).expect("full rank");
        let heading = Heading::of(&problem);
        let reference = serde_json::to_value(MixingDocument::new(&report, &heading)).unwrap();
        for fields in [
            "matrix",
            "diagnostics,matrix,saturation",
            "outputs,reconfiguration",
        ] {
            let fields = Fields::parse(fields).expect("known members");
            let (mut out, mut spans) = (Vec::new(), Vec::new());
            write_members(&report, fields, &mut out, &mut spans).expect("writes");
            let written: serde_json::Map<String, Value> =
                serde_json::from_slice(&[b"{", out.as_slice(), b"}"].concat()).expect("JSON");
            let expected: Vec<&String> = reference
                .as_object()
                .unwrap()
                .keys()
                .filter(|name| {
                    ResultMember::ALL
                        .iter()
                        .any(|m| fields.contains(*m) && m.name() == *name)
                })
                .collect();
            assert_eq!(written.keys().collect::<Vec<_>>(), expected);
            for (member, span) in &spans {
                let text = std::str::from_utf8(&out[span.clone()]).unwrap();
                let one: serde_json::Map<String, Value> =
                    serde_json::from_str(&format!("{{{text}}}")).expect("one member");
                assert_eq!(one[member.name()], reference[member.name()], "{text}");
            }
        }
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
