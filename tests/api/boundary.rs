//! The layers stay apart: the solver crate depends on no HTTP, async, JSON or logging crate, and
//! `jobs` knows no axum.

use std::path::Path;

const FORBIDDEN: &[&str] = &[
    "axum", "tokio", "serde", "tracing", "hyper", "tower", "reqwest",
];

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The solver's purity is Cargo's to enforce: its manifest names no service crate, so no file in
/// it can use one. This keeps the manifest honest.
#[test]
fn the_solver_crate_depends_on_no_service_crate() {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/mtsp-solver/Cargo.toml");
    let text = std::fs::read_to_string(manifest).unwrap();
    let mut section = "";
    let mut deps = Vec::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            section = line;
        } else if section.ends_with("dependencies]") && !line.is_empty() && !line.starts_with('#') {
            deps.push(line.split(['=', ' ', '.']).next().unwrap().to_string());
        }
    }
    assert!(
        deps.iter().any(|d| d == "rayon"),
        "read the dependencies: {deps:?}"
    );
    let found: Vec<&String> = deps
        .iter()
        .filter(|d| {
            FORBIDDEN.iter().any(|f| {
                d == f || d.starts_with(&format!("{f}-")) || d.starts_with(&format!("{f}_"))
            })
        })
        .collect();
    assert!(found.is_empty(), "the solver must stay pure: {found:?}");
}

#[test]
fn the_jobs_module_does_not_use_axum() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/jobs");
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(
            !text.contains("axum::") && !text.contains("use axum"),
            "{} uses axum",
            file.display()
        );
    }
}
