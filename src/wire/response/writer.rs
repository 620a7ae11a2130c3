//! The result document's members, written one by one by serde_json into the cache's
//! buffer, with the byte span of each: a `?fields=` selection of a stored document is then a
//! few slices of it, never a copy or a second serialization.
//!
//! Every member is serialized by serde_json from the [`MixingDocument`] the spec's schema
//! describes; `bench/criterion/mixing.rs` (`document/…`) keeps the measurement that decided
//! against a hand-written writer, which was within 20 % of serde_json on most fixtures.

use super::fields::{Fields, Members as _, ResultMember};
use super::mixing::MixingDocument;
use mixlogic_core::MixingReport;
use mixlogic_core::format::Heading;
use serde::Serialize;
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
    let mut writer = MemberWriter {
        out,
        spans,
        fields,
        first: true,
    };
    writer.member(ResultMember::Dofs, dofs)?;
    writer.member(ResultMember::Inputs, inputs)?;
    writer.member(ResultMember::Outputs, outputs)?;
    writer.member(ResultMember::Matrix, matrix)?;
    writer.member(ResultMember::NormalizedMatrix, normalized_matrix)?;
    writer.member(ResultMember::Effectiveness, effectiveness)?;
    writer.member(ResultMember::Diagnostics, diagnostics)?;
    writer.member(ResultMember::Warnings, warnings)?;
    if let Some(saturation) = saturation {
        writer.member(ResultMember::Saturation, saturation)?;
    }
    if let Some(reconfiguration) = reconfiguration {
        writer.member(ResultMember::Reconfiguration, reconfiguration)?;
    }
    Ok(())
}

/// Writes the selected members one after another, each its separator, key and value, and
/// records their spans.
struct MemberWriter<'a> {
    out: &'a mut Vec<u8>,
    spans: &'a mut Vec<Span>,
    fields: Fields<ResultMember>,
    /// Whether no member was written yet (it takes no separator).
    first: bool,
}

impl MemberWriter<'_> {
    /// Writes `member` with its `value` when it is selected.
    fn member(&mut self, member: ResultMember, value: &impl Serialize) -> serde_json::Result<()> {
        if !self.fields.contains(member) {
            return Ok(());
        }
        if !self.first {
            self.out.push(b',');
        }
        self.first = false;
        let start = self.out.len();
        serde_json::to_writer(&mut *self.out, member.name())?;
        self.out.push(b':');
        serde_json::to_writer(&mut *self.out, value)?;
        self.spans.push((member, start..self.out.len()));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::parse::parse_problem;
    use crate::wire::request::MixingRequest;
    use mixlogic_core::compute;
    use serde_json::{Value, json};

    fn fixture(name: &str) -> Value {
        let path = format!(
            "{}/fixtures/{name}.request.json",
            env!("CARGO_MANIFEST_DIR")
        );
        serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("JSON")
    }

    /// Every member written for the cache, with the request's heading, is the document the
    /// spec's schema describes, member for member and in its order.
    #[test]
    fn the_members_of_every_fixture_are_its_document() {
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
            let request = fixture(&name);
            let problem = parse_problem::<MixingRequest>(&serde_json::to_vec(&request).unwrap())
                .expect("a valid request");
            let report = compute(&problem).expect("full rank");
            let heading = Heading::of(&problem);
            let (mut out, mut spans) = (Vec::new(), Vec::new());
            write_result_document(&report, &mut out, &mut spans).expect("writes");
            let mut whole = br#"{"name":"#.to_vec();
            serde_json::to_writer(&mut whole, &heading.name).unwrap();
            whole.extend_from_slice(br#","title":"#);
            serde_json::to_writer(&mut whole, &heading.title).unwrap();
            whole.push(b',');
            whole.extend_from_slice(&out);
            whole.push(b'}');
            let reference = serde_json::to_string(&MixingDocument::new(&report, &heading)).unwrap();
            assert_eq!(
                String::from_utf8(whole).expect("UTF-8"),
                reference,
                "{name}"
            );
        }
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
}
