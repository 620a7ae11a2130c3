//! The layering of ARCHITECTURE.md, checked: the domain core knows nothing of HTTP, async,
//! JSON, OpenAPI or I/O.

use std::path::{Path, PathBuf};

fn sources(directory: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(directory).expect("a source directory") {
        let path = entry.expect("an entry").path();
        if path.is_dir() {
            found.extend(sources(&path));
        } else if path.extension().is_some_and(|extension| extension == "rs") {
            found.push(path);
        }
    }
    found
}

#[test]
fn the_domain_core_imports_no_io_http_or_serialization() {
    let core = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/domain");
    let forbidden = [
        "axum",
        "tokio",
        "utoipa",
        "serde",
        "hyper",
        "tower",
        "lru",
        "tracing",
        "std::fs",
        "std::net",
        "std::io",
        "crate::wire",
        "crate::http",
        "crate::cache",
    ];
    let files = sources(&core);
    assert!(files.len() > 10, "the core's files were found");
    for file in files {
        let text = std::fs::read_to_string(&file).expect("readable");
        for line in text
            .lines()
            .filter(|line| !line.trim_start().starts_with("//"))
        {
            for name in forbidden {
                assert!(
                    !line.contains(&format!("{name}::")) && !line.contains(&format!("use {name}")),
                    "{} uses {name}: {line}",
                    file.display()
                );
            }
        }
    }
}
