//! The result document's members, written one by one by serde_json into the cache's
//! buffer, with the byte span of each: a `?fields=` selection of a stored document is then a
//! few slices of it, never a copy or a second serialization.
//!
//! Every member is serialized by serde_json from the view [`MixingDocument`] (the document
//! the spec's schema describes) takes it from, made only when the member is selected;
//! `bench/criterion/mixing.rs` (`document/…`) keeps the measurement that decided
//! against a hand-written writer, which was within 20 % of serde_json on most fixtures.

use super::fields::{Fields, Members as _, ResultMember};
use super::mixing::{DiagnosticsDocument, MixingDocument, Rows};
use mixlogic_core::MixingReport;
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
    let mixing = &report.mixing;
    let mut writer = MemberWriter {
        out,
        spans,
        fields,
        first: true,
    };
    // In the document's order; each member's view is made only when it is selected
    // (`?fields=matrix` makes no outputs and no diagnostics). The match names every member,
    // so that a member added to the document fails to compile here until it is written.
    for &member in ResultMember::ALL {
        match member {
            // The request's (`name`, `title`) and the response's (`cache_key`, `cached`),
            // written per response.
            ResultMember::Name
            | ResultMember::Title
            | ResultMember::CacheKey
            | ResultMember::Cached => {}
            ResultMember::Dofs => writer.member(member, || MixingDocument::dofs_of(report))?,
            ResultMember::Inputs => writer.member(member, || MixingDocument::inputs_of(report))?,
            ResultMember::Outputs => {
                writer.member(member, || MixingDocument::outputs_of(report))?;
            }
            ResultMember::Matrix => writer.member(member, || Rows(&mixing.matrix))?,
            ResultMember::NormalizedMatrix => {
                writer.member(member, || Rows(&mixing.normalized))?;
            }
            ResultMember::Effectiveness => {
                writer.member(member, || Rows(&mixing.effectiveness.matrix))?;
            }
            ResultMember::Diagnostics => {
                writer.member(member, || DiagnosticsDocument::new(mixing))?;
            }
            ResultMember::Warnings => writer.member(member, || &report.warnings)?,
            ResultMember::Saturation => {
                writer.optional_member(member, || MixingDocument::saturation_of(report))?;
            }
            ResultMember::Reconfiguration => {
                writer.optional_member(member, || MixingDocument::reconfiguration_of(report))?;
            }
        }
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
    /// Writes `member` with the value `view` makes, when it is selected.
    fn member<T: Serialize>(
        &mut self,
        member: ResultMember,
        view: impl FnOnce() -> T,
    ) -> serde_json::Result<()> {
        if !self.fields.contains(member) {
            return Ok(());
        }
        self.write(member, &view())
    }

    /// Writes `member` with the value `view` makes, when it is selected and the value is
    /// there (an absent optional member is left out, as in the document).
    fn optional_member<T: Serialize>(
        &mut self,
        member: ResultMember,
        view: impl FnOnce() -> Option<T>,
    ) -> serde_json::Result<()> {
        if !self.fields.contains(member) {
            return Ok(());
        }
        match view() {
            Some(value) => self.write(member, &value),
            None => Ok(()),
        }
    }

    fn write(&mut self, member: ResultMember, value: &impl Serialize) -> serde_json::Result<()> {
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
    use mixlogic_core::format::Heading;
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
