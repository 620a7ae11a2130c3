//! The layering of ARCHITECTURE.md is the crate graph: `mixlogic-core` cannot import the
//! service's modules, since it does not depend on the `mixlogic` crate. What it may depend
//! on is checked here, from Cargo's own account of the workspace: faer, and thiserror's
//! derive for its errors, so that no HTTP, async, serialization or OpenAPI crate ever
//! enters the core.

use serde_json::Value;
use std::process::Command;

#[test]
fn the_core_depends_on_faer_and_thiserror_alone() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let output = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let metadata: Value = serde_json::from_slice(&output.stdout).expect("JSON");
    let core = metadata["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .find(|package| package["name"] == "mixlogic-core")
        .expect("the workspace has mixlogic-core");
    let mut normal: Vec<&str> = core["dependencies"]
        .as_array()
        .expect("dependencies")
        .iter()
        .filter(|dependency| dependency["kind"].is_null())
        .map(|dependency| dependency["name"].as_str().expect("a name"))
        .collect();
    normal.sort_unstable();
    assert_eq!(normal, ["faer", "thiserror"]);
}
