//! The text renderings of every shipped example, held to golden files in `fixtures/formats/`:
//! a change in the text of the CSV table, the MATLAB assignment or the Flixan listing fails
//! here until the golden file is updated on purpose (`INSTA_UPDATE=always cargo test --test
//! integration formats`, then read the diff).

use crate::common::{fixture_bytes, fixture_names};
use mixlogic::wire::parse::parse_problem;
use mixlogic::wire::request::MixingRequest;
use mixlogic_core::compute;
use mixlogic_core::format::{Heading, TextFormat};

#[test]
fn every_fixture_renders_as_its_golden_files() {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("../fixtures/formats");
    settings.set_prepend_module_to_snapshot(false);
    settings.set_omit_expression(true);
    settings.bind(|| {
        for name in fixture_names() {
            let problem = parse_problem::<MixingRequest>(&fixture_bytes(&name))
                .unwrap_or_else(|error| panic!("{name}: {error}"));
            let report = compute(&problem).unwrap_or_else(|error| panic!("{name}: {error}"));
            let heading = Heading::of(&problem);
            for (format, extension) in [
                (TextFormat::Csv, "csv"),
                (TextFormat::Matlab, "matlab"),
                (TextFormat::Flixan, "flixan"),
            ] {
                insta::assert_snapshot!(
                    format!("{name}.{extension}"),
                    format.render(&report, &heading)
                );
            }
        }
    });
}
