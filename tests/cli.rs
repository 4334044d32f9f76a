//! The CLI's `solve` on JSON problems, through the real binary: it reads a problem with the
//! same decoder, caps and pointers as the API, and reports every fault the same way.

use std::path::PathBuf;
use std::process::{Command, Output};

/// Writes `body` to a fresh file and runs `mtsp solve --quiet` on it.
fn solve(name: &str, body: &str) -> Output {
    run(&["solve", "--quiet"], name, body)
}

/// Writes `body` to a fresh file and runs `mtsp solve --evaluate` on it.
fn evaluate(name: &str, body: &str) -> Output {
    run(&["solve", "--evaluate"], name, body)
}

/// Writes `body` to a fresh file named for `name` and runs `mtsp ARGS FILE`.
fn run(args: &[&str], name: &str, body: &str) -> Output {
    let dir = std::env::temp_dir().join(format!("mtsp-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path: PathBuf = dir.join(format!("{name}.json"));
    std::fs::write(&path, body).unwrap();
    Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args(args)
        .arg(&path)
        .output()
        .unwrap()
}

/// The refusal's `at "POINTER": MESSAGE` lines, as pointers and messages.
fn faults(out: &Output) -> Vec<(String, String)> {
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .filter_map(|l| l.trim().strip_prefix("at \""))
        .map(|l| {
            let (pointer, message) = l.split_once("\": ").unwrap();
            (pointer.to_string(), message.to_string())
        })
        .collect()
}

fn pointers(out: &Output) -> Vec<String> {
    faults(out).into_iter().map(|(p, _)| p).collect()
}

#[test]
fn a_valid_problem_is_solved_with_its_ids_echoed_as_given() {
    let out = solve(
        "valid",
        r#"{"agents": [{"id": 7, "depot": [0, 0]}], "tasks": [{"id": 1, "location": [1, 1]}, {"id": "1b", "location": [2, 2]}]}"#,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["routes"][0]["agent"], 7);
    let tasks = s["routes"][0]["tasks"].as_array().unwrap();
    assert!(tasks.contains(&serde_json::json!(1)), "{s}");
    assert!(tasks.contains(&serde_json::json!("1b")), "{s}");
}

#[test]
fn the_cli_applies_the_coordinate_cap_as_the_api_does() {
    let out = solve(
        "huge",
        r#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1e300, 1]}]}"#,
    );
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(pointers(&out), ["/tasks/0/location"]);
}

#[test]
fn the_cli_refuses_an_array_body() {
    let out = solve("array", r#"[[{"depot":[0,0]}],[{"location":[3,4]}]]"#);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        faults(&out),
        [(
            "".to_string(),
            "expected an object (a problem), found an array".to_string()
        )]
    );
}

#[test]
fn the_cli_reports_every_fault_at_its_pointer() {
    let out = solve(
        "faults",
        r#"{"agents": [{"depot": "x"}], "tasks": [{"location": [1, 1], "colour": "red"}],
            "options": {"iterations": "many", "time_limit_s": 1e12}}"#,
    );
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        pointers(&out),
        [
            "/agents/0/depot",
            "/tasks/0/colour",
            "/options/iterations",
            "/options/time_limit_s"
        ],
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn malformed_json_is_reported_as_such() {
    let out = solve("malformed", r#"{"agents": ["#);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("malformed JSON"), "{err}");
}

/// Asserts the exit status and returns the JSON written to standard output.
fn exited_with(out: &Output, status: i32) -> serde_json::Value {
    assert_eq!(
        out.status.code(),
        Some(status),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn evaluate_measures_the_routes_and_exits_3_on_violations() {
    let plan = r#"{"agents": [{"id": 1, "depot": [0, 0], "route": [10, 11, 10]}, {"id": 2, "depot": [10, 0], "route": []}],
        "tasks": [{"id": 10, "location": [3, 4]}, {"id": 11, "location": [6, 8]}, {"id": 12, "location": [9, 0]}]}"#;
    let out = evaluate("broken-plan", plan);
    let s = exited_with(&out, 3);
    let codes: Vec<(&str, &serde_json::Value)> = s["violations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| (v["code"].as_str().unwrap(), &v["task"]))
        .collect();
    assert_eq!(
        codes,
        [
            ("repeated", &serde_json::json!(10)),
            ("missing", &serde_json::json!(12))
        ],
        "{s}"
    );
    // 0 → 10 → 11 → 10 → 0: 5 + 5 + 5 + 5.
    assert!((s["max_cost"].as_f64().unwrap() - 20.0).abs() < 1e-9, "{s}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("violations"));

    let fixed = plan
        .replace("[10, 11, 10]", "[10, 11]")
        .replace(r#""route": []"#, r#""route": [12]"#);
    let s = exited_with(&evaluate("good-plan", &fixed), 0);
    assert_eq!(s["violations"], serde_json::json!([]), "{s}");
    assert_eq!(s["routes"][1]["tasks"], serde_json::json!([12]));

    // The file's own `options.mode` asks for the same without the flag.
    let with_mode = format!(
        r#"{}, "options": {{"mode": "evaluate"}}}}"#,
        plan.strip_suffix('}').unwrap()
    );
    let s = exited_with(&solve("mode-plan", &with_mode), 3);
    assert_eq!(
        s["routes"][0]["tasks"],
        serde_json::json!([10, 11, 10]),
        "{s}"
    );

    // An unknown id is refused as the API refuses it: exit 1, at its pointer.
    let out = evaluate("unknown-plan", &plan.replace("[10, 11, 10]", "[10, 99]"));
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(pointers(&out), ["/agents/0/route/1"]);
}

#[test]
fn keys_new_prints_a_fresh_key_and_the_line_with_its_sha256() {
    let run = || {
        let out = Command::new(env!("CARGO_BIN_EXE_mtsp"))
            .args(["keys", "new", "x"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8(out.stdout).unwrap();
        let lines: Vec<String> = stdout.lines().map(str::to_string).collect();
        assert_eq!(lines.len(), 2, "{stdout}");
        (lines[0].clone(), lines[1].clone())
    };
    let (key, line) = run();
    assert!(key.starts_with("mtsp_") && key.len() == 5 + 64, "{key}");
    use sha2::Digest;
    let hash = hex::encode(sha2::Sha256::digest(key.as_bytes()));
    assert_eq!(line, format!("x:{hash}"));
    assert_ne!(run().0, key, "each run draws a new key");
    let out = Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args(["keys", "new", "a:b"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stdout.is_empty(), "no key for a bad name");
}

#[test]
fn serve_refuses_a_malformed_keys_file_naming_the_file_and_line() {
    let dir = std::env::temp_dir().join(format!("mtsp-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad-keys");
    std::fs::write(
        &path,
        format!("# keys\nci:{}\nops:not-a-hash\n", "0f".repeat(32)),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args(["serve", "--listen", "127.0.0.1:0", "--api-keys-file"])
        .env("MTSP_DATABASE_URL", "sqlite::memory:")
        .arg(&path)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(out.stdout.is_empty(), "it never listened");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("{} line 3: ", path.display())),
        "{err}"
    );
    assert!(err.contains("\"ops\""), "{err}");
}

#[test]
fn gen_from_a_tsplib_file_places_seeded_depots_and_keeps_every_node_a_task() {
    let tsp = concat!(env!("CARGO_MANIFEST_DIR"), "/instances/tsplib/eil51.tsp");
    let gen = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_mtsp"))
            .args(["gen", "--from", tsp])
            .args(args)
            .output()
            .unwrap();
        (out.status.code(), out.stdout, out.stderr)
    };
    let (code, text, err) = gen(&["--depots", "4", "--seed", "3"]);
    assert_eq!(code, Some(0), "{}", String::from_utf8_lossy(&err));
    let p: serde_json::Value = serde_json::from_slice(&text).unwrap();
    let agents = p["agents"].as_array().unwrap();
    assert_eq!(agents.len(), 4);
    assert_eq!(
        p["tasks"].as_array().unwrap().len(),
        51,
        "node 1 is a task too"
    );
    assert_eq!(p["tasks"][0]["location"], serde_json::json!([37.0, 52.0]));
    let depots: Vec<&serde_json::Value> = agents.iter().map(|a| &a["depot"]).collect();
    assert!(depots.windows(2).all(|w| w[0] != w[1]), "{depots:?}");
    assert_eq!(gen(&["--depots", "4", "--seed", "3"]).1, text, "seeded");
    assert_ne!(gen(&["--depots", "4", "--seed", "4"]).1, text);
    // Without --depots: the literature's problem, every agent at node 1.
    let (code, text, _) = gen(&["-k", "3"]);
    assert_eq!(code, Some(0));
    let p: serde_json::Value = serde_json::from_slice(&text).unwrap();
    assert_eq!(p["tasks"].as_array().unwrap().len(), 50);
    assert!(p["agents"]
        .as_array()
        .unwrap()
        .iter()
        .all(|a| a["depot"] == serde_json::json!([37.0, 52.0])));
    // ATT coordinates are another metric: refused, not silently made Euclidean.
    let att = concat!(env!("CARGO_MANIFEST_DIR"), "/instances/tsplib/att532.tsp");
    let out = Command::new(env!("CARGO_BIN_EXE_mtsp"))
        .args(["gen", "--from", att, "--depots", "3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("ATT"));
}
