//! The solver stays pure: nothing under `src/solver/` names the HTTP, async, JSON or logging
//! crates.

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

#[test]
fn the_solver_names_no_service_crate() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/solver");
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    assert!(files.len() > 5, "found the solver's files");
    let mut found = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        for (n, line) in text.lines().enumerate() {
            let words = line.split(|c: char| !(c.is_alphanumeric() || c == '_'));
            for word in words {
                if FORBIDDEN
                    .iter()
                    .any(|f| word == *f || word.starts_with(&format!("{f}_")))
                {
                    found.push(format!("{}:{}: {}", file.display(), n + 1, line.trim()));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "the solver must stay pure:\n{}",
        found.join("\n")
    );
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
