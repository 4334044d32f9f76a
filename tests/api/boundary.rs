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

/// The solver's purity is Cargo's to enforce: nothing in its dependency graph, direct or
/// transitive, is a service crate (kiddo's default `tracing` feature once slipped one in), so
/// no file in it can use one. This asks Cargo for that graph.
#[test]
fn the_solver_crate_depends_on_no_service_crate() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args([
            "tree",
            "-p",
            "mtsp-solver",
            "-e",
            "normal",
            "--prefix",
            "none",
            "--offline",
        ])
        .arg("--manifest-path")
        .arg(root.join("Cargo.toml"))
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let crates: Vec<&str> = text.lines().filter_map(|l| l.split(' ').next()).collect();
    assert!(crates.contains(&"rayon"), "read the graph: {crates:?}");
    let found: Vec<&&str> = crates
        .iter()
        .filter(|c| {
            FORBIDDEN.iter().any(|f| {
                *c == f || c.starts_with(&format!("{f}-")) || c.starts_with(&format!("{f}_"))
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
