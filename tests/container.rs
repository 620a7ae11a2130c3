//! The Dockerfile and the Kubernetes manifests build and run what this repository really
//! builds: the same binary, the same features, the same port, subcommands that exist.

use std::path::Path;
use std::process::Command;

fn read(relative: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(relative))
        .expect("file exists")
}

/// The Dockerfile with line continuations joined.
fn dockerfile() -> String {
    read("Dockerfile").replace("\\\n", " ")
}

fn binary() -> &'static str {
    env!("CARGO_BIN_EXE_mixlogic")
}

/// The port of the `MIXLOGIC_ADDR=host:port` setting in `text`.
fn addr_port(text: &str) -> u16 {
    let at = text.find("MIXLOGIC_ADDR").expect("MIXLOGIC_ADDR is set");
    let rest = &text[at..];
    // The first `:` followed by a digit ends the host (a YAML key's colon is followed by a
    // space).
    let colon = rest
        .match_indices(':')
        .map(|(at, _)| at)
        .find(|&at| rest[at + 1..].starts_with(|c: char| c.is_ascii_digit()))
        .expect("an address has a port");
    let digits: String = rest[colon + 1..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    digits.parse().expect("a port number")
}

#[test]
fn the_image_builds_the_crates_binary_with_its_features() {
    let dockerfile = dockerfile();
    let build = dockerfile
        .lines()
        .find(|line| line.contains("cargo build"))
        .expect("the Dockerfile runs cargo build");
    assert!(
        build.contains("--release") && build.contains("--locked"),
        "{build}"
    );
    let bin = build
        .split("--bin")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next());
    assert_eq!(bin, Some("mixlogic"), "{build}");
    assert!(
        binary().ends_with("mixlogic"),
        "the crate's binary is `mixlogic`"
    );
    let manifest = read("Cargo.toml");
    for flag in ["--features", "-F "] {
        if let Some(rest) = build.split(flag).nth(1) {
            for feature in rest.split_whitespace().next().unwrap_or("").split(',') {
                assert!(
                    manifest.contains(&format!("\n{feature} =")),
                    "unknown feature {feature}"
                );
            }
        }
    }
    assert!(
        dockerfile
            .contains("COPY --from=builder /build/target/release/mixlogic /usr/local/bin/mixlogic"),
        "the runtime stage copies the binary that was built"
    );
}

#[test]
fn the_image_listens_where_it_exposes_and_checks_its_health_without_curl() {
    let dockerfile = dockerfile();
    let exposed: u16 = dockerfile
        .lines()
        .find_map(|line| line.trim().strip_prefix("EXPOSE "))
        .and_then(|port| port.trim().parse().ok())
        .expect("EXPOSE a port");
    assert_eq!(addr_port(&dockerfile), exposed);
    assert!(dockerfile.contains(r#"CMD ["/usr/local/bin/mixlogic", "healthcheck"]"#));
    assert!(dockerfile.contains(r#"CMD ["serve"]"#));
    assert!(
        dockerfile.contains("USER nonroot"),
        "the image runs as a non-root user"
    );
    for subcommand in ["serve", "healthcheck"] {
        let status = Command::new(binary())
            .args([subcommand, "--help"])
            .output()
            .expect("runs");
        assert!(status.status.success(), "`mixlogic {subcommand}` exists");
    }
    let serve_help = Command::new(binary())
        .args(["serve", "--help"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&serve_help.stdout).contains("MIXLOGIC_ADDR"));
}

#[test]
fn the_kubernetes_deployment_matches_the_image() {
    let deployment = read("deploy/kubernetes/deployment.yaml");
    let exposed = addr_port(&dockerfile());
    assert!(deployment.contains(&format!("containerPort: {exposed}")));
    assert_eq!(addr_port(&deployment), exposed);
    assert!(deployment.contains("path: /readyz") && deployment.contains("path: /healthz"));
    for manifest in ["service.yaml", "hpa.yaml", "pdb.yaml", "kustomization.yaml"] {
        assert!(!read(&format!("deploy/kubernetes/{manifest}")).is_empty());
    }
}

/// The `name:tag` after `marker` in `text`.
fn image_after(text: &str, marker: &str) -> String {
    let at = text
        .find(marker)
        .unwrap_or_else(|| panic!("{marker} is in the file"));
    text[at + marker.len()..]
        .split_whitespace()
        .next()
        .unwrap_or("")
        .to_string()
}

/// The image the README builds is the one the Deployment runs and the Dockerfile names, and
/// its tag is the crate's version.
#[test]
fn the_readme_builds_the_image_the_deployment_runs() {
    let built = image_after(&read("README.md"), "docker build -t ");
    let run = image_after(&read("README.md"), "docker run --rm -p 8080:8080 ");
    let deployed = image_after(&read("deploy/kubernetes/deployment.yaml"), "image: ");
    let documented = image_after(&dockerfile(), "docker build -t ");
    assert_eq!(
        built, deployed,
        "README builds {built}, the Deployment runs {deployed}"
    );
    assert_eq!(run, deployed);
    assert_eq!(documented, deployed);
    assert_eq!(
        deployed,
        format!("mixlogic:{}", env!("CARGO_PKG_VERSION")),
        "the image's tag is the crate's version"
    );
}

/// A plain `docker build` in an air-gapped network that mirrors only the base images and
/// the crates: no `syntax` directive (BuildKit would fetch that frontend image from a
/// registry), nothing that needs a newer frontend or the network beyond those.
///
/// What this cannot check without a Docker engine: that the build itself succeeds.
#[test]
fn the_dockerfile_builds_without_a_registry_beyond_its_base_images() {
    let text = read("Dockerfile");
    for line in text.lines().take_while(|line| line.starts_with('#')) {
        let directive = line.trim_start_matches('#').trim().to_ascii_lowercase();
        assert!(
            !directive.starts_with("syntax") && !directive.starts_with("check"),
            "a parser directive that makes BuildKit fetch a frontend: {line}"
        );
    }
    let instructions = dockerfile();
    let stages: Vec<&str> = instructions
        .lines()
        .filter_map(|line| line.trim().strip_prefix("FROM "))
        .filter_map(|from| from.split(" AS ").nth(1))
        .map(str::trim)
        .collect();
    for from in instructions
        .lines()
        .filter_map(|line| line.trim().strip_prefix("FROM "))
    {
        let image = from.split_whitespace().next().unwrap_or("");
        let base =
            image.starts_with("rust:") || image.starts_with("gcr.io/distroless/cc-debian12:");
        assert!(
            base || stages.contains(&image),
            "FROM {image}: neither a base image nor an earlier stage"
        );
    }
    for line in instructions.lines().map(str::trim) {
        assert!(
            !line.starts_with("ADD http")
                && !line.contains("--mount=")
                && !line.contains("curl ")
                && !line.contains("wget "),
            "needs the network or a newer frontend: {line}"
        );
    }
}
