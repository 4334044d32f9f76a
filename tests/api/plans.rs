//! Re-planning through the real server (issue 14): routes, locks, pins and availability in the
//! request, warm starts with `warm_start` and `changes` in the answer, and evaluate mode.

use mtsp::jobs::JobStatus;
use serde_json::{json, Value};

use crate::helpers::*;

/// POSTs `body` to `/v1/solve`; its status and JSON.
async fn solve(app: &TestApp, body: &Value) -> (u16, Value) {
    let res = app.post_json("/v1/solve", body).await;
    (res.status().as_u16(), res.json().await.unwrap())
}

/// Seven tasks `t0`…`t6` on a line, two agents `a` and `b`, with `agents` and `tasks` fields
/// merged into each element (by index).
fn line(agents: &[Value], tasks: &[(usize, Value)], options: Value) -> Value {
    let mut a: Vec<Value> = ["a", "b"]
        .iter()
        .enumerate()
        .map(|(g, id)| json!({"id": id, "depot": [10.0 * g as f64, 0]}))
        .collect();
    for (g, extra) in agents.iter().enumerate() {
        for (k, v) in extra.as_object().unwrap() {
            a[g][k] = v.clone();
        }
    }
    let mut t: Vec<Value> = (0..7)
        .map(|i| json!({"id": format!("t{i}"), "location": [i as f64, 1]}))
        .collect();
    for (i, extra) in tasks {
        for (k, v) in extra.as_object().unwrap() {
            t[*i][k] = v.clone();
        }
    }
    json!({"agents": a, "tasks": t, "options": options})
}

#[tokio::test]
async fn every_replanning_fault_is_a_422_at_its_pointer() {
    let app = spawn_app().await;
    let none = json!({});
    let cases = [
        (
            line(&[json!({"route": ["t0", "t1", "zz"]})], &[], json!({})),
            "/agents/0/route/2",
        ),
        (
            line(&[], &[(6, json!({"agent": "c"}))], json!({})),
            "/tasks/6/agent",
        ),
        (
            line(&[json!({"route": ["t0", "t1", "t0"]})], &[], json!({})),
            "/agents/0/route/2",
        ),
        (
            line(
                &[json!({"route": ["t0"]}), json!({"route": ["t1", "t0"]})],
                &[],
                json!({}),
            ),
            "/agents/1/route/1",
        ),
        (
            line(&[json!({"route": ["t0"], "locked": 2})], &[], json!({})),
            "/agents/0/locked",
        ),
        (
            line(
                &[none.clone(), json!({"available": false})],
                &[(6, json!({"agent": "b"}))],
                json!({}),
            ),
            "/tasks/6/agent",
        ),
        (
            line(
                &[json!({"route": ["t0"], "locked": 1})],
                &[],
                json!({"algorithm": "paper"}),
            ),
            "/options/algorithm",
        ),
        (line(&[], &[], json!({"mode": "validate"})), "/options/mode"),
        (
            line(
                &[json!({"route": ["t0", "t0", "zz"]})],
                &[],
                json!({"mode": "evaluate"}),
            ),
            "/agents/0/route/2",
        ),
    ];
    for (body, pointer) in cases {
        let (status, p) = solve(&app, &body).await;
        assert_eq!(status, 422, "{body} -> {p}");
        assert_eq!(pointers(&p), [pointer], "{body} -> {p}");
        assert_eq!(p["errors"][0]["pointer"], pointer);
    }
    // Without the lock, paper takes a warm start.
    let (status, s) = solve(
        &app,
        &line(
            &[json!({"route": ["t0"]})],
            &[],
            json!({"algorithm": "paper"}),
        ),
    )
    .await;
    assert_eq!(status, 200, "{s}");
    assert!(s["warm_start"].is_object(), "{s}");
}

#[tokio::test]
async fn a_warm_start_answers_its_costs_and_changes_and_is_never_worse() {
    let app = spawn_app().await;
    let p = problem(3, 60, 21);
    let mut b = body(&p, json!({"seed": 1}));
    // A complete, feasible and poor start: the tasks dealt out in turn.
    for g in 0..3 {
        let route: Vec<String> = (g..60).step_by(3).map(|i| format!("site-{i}")).collect();
        b["agents"][g]["route"] = json!(route);
    }
    let (status, s) = solve(&app, &b).await;
    assert_eq!(status, 200, "{s}");
    let dto: mtsp::wire::SolutionDto = serde_json::from_value(s.clone()).unwrap();
    assert_valid(&p, &dto);
    let warm = dto.warm_start.expect("warm_start");
    assert_eq!(warm.unrouted, 0);
    assert!(
        dto.max_cost < warm.max_cost - 1e-9
            || (dto.max_cost <= warm.max_cost + 1e-9 && dto.total_cost <= warm.total_cost + 1e-9),
        "({}, {}) is worse than the start ({}, {})",
        dto.max_cost,
        dto.total_cost,
        warm.max_cost,
        warm.total_cost
    );
    let changes = dto.changes.expect("changes");
    assert!(!changes.reassigned.is_empty(), "{s}");
    for r in &changes.reassigned {
        let i: usize = r.task.as_str()["site-".len()..].parse().unwrap();
        assert_eq!(r.from.as_str(), format!("uav-{}", i % 3), "{r:?}");
        assert_ne!(r.from, r.to);
        assert_eq!(dto.assignment[r.task.as_str()], r.to);
    }
    assert!(changes.inserted.is_empty(), "{s}");
    // A warm start alone keeps today's form: no fleet detail, no unassigned list.
    assert!(s.get("unassigned").is_none(), "{s}");
    assert!(s["routes"][0].get("schedule").is_none(), "{s}");
    // The start's costs are what evaluating it says.
    b["options"] = json!({"mode": "evaluate"});
    let (status, e) = solve(&app, &b).await;
    assert_eq!(status, 200, "{e}");
    assert!((e["max_cost"].as_f64().unwrap() - warm.max_cost).abs() < 1e-9);
    assert!((e["total_cost"].as_f64().unwrap() - warm.total_cost).abs() < 1e-9);
    // Without routes, nothing of it is in the answer.
    let (_, cold) = solve(&app, &body(&p, json!({"seed": 1}))).await;
    for field in ["warm_start", "changes", "violations", "unassigned"] {
        assert!(cold.get(field).is_none(), "{field} in {cold}");
    }
}

/// Integer ids, a limit and a pin: the plan repeats one task, leaves one out, breaks the
/// limit and the pin.
fn broken_plan() -> Value {
    json!({
        "agents": [{"id": 1, "depot": [0, 0], "max_tasks": 2, "route": [10, 11, "c", 10]},
                   {"id": "b", "depot": [10, 0]}],
        "tasks": [{"id": 10, "location": [1, 0]}, {"id": 11, "location": [2, 0]},
                  {"id": "c", "location": [9, 0], "agent": "b"}, {"id": 13, "location": [5, 5]}],
        "options": {"mode": "evaluate"}
    })
}

fn assert_broken_plan_violations(s: &Value) {
    let v = s["violations"].as_array().unwrap_or_else(|| panic!("{s}"));
    let find = |code: &str| {
        v.iter()
            .find(|x| x["code"] == code)
            .unwrap_or_else(|| panic!("no {code} in {s}"))
    };
    let repeated = find("repeated");
    assert_eq!(
        (&repeated["task"], &repeated["agent"]),
        (&json!(10), &json!(1))
    );
    let missing = find("missing");
    assert_eq!(missing["task"], json!(13));
    assert!(missing.get("agent").is_none(), "{missing}");
    let pinned = find("pinned");
    assert_eq!(
        (&pinned["task"], &pinned["agent"]),
        (&json!("c"), &json!(1))
    );
    let limit = find("max_tasks");
    assert_eq!(limit["agent"], json!(1));
    assert!(limit.get("task").is_none(), "{limit}");
    assert_eq!(v.len(), 4, "{s}");
    // The plan is measured as given, in the caller's ids.
    assert_eq!(s["routes"][0]["tasks"], json!([10, 11, "c", 10]));
    assert_eq!(s["routes"][1]["tasks"], json!([]));
    assert!(s.get("unassigned").is_none(), "{s}");
}

#[tokio::test]
async fn evaluate_reports_every_violation_with_the_callers_ids() {
    let app = spawn_app().await;
    let (status, s) = solve(&app, &broken_plan()).await;
    assert_eq!(status, 200, "{s}");
    assert_broken_plan_violations(&s);
    let cost: f64 = s["routes"][0]["cost"].as_f64().unwrap();
    assert!(
        (s["max_cost"].as_f64().unwrap() - cost).abs() < 1e-12,
        "{s}"
    );
}

#[tokio::test]
async fn an_evaluate_job_succeeds_at_once_with_the_evaluation() {
    let app = spawn_app().await;
    let id = app.submit(&broken_plan()).await;
    let job = app.wait_final(&id).await;
    assert_eq!(job.status, JobStatus::Succeeded, "{job:?}");
    let res = app.get(&format!("/v1/jobs/{id}/solution")).await;
    assert_eq!(res.status(), 200);
    let s: Value = res.json().await.unwrap();
    assert_broken_plan_violations(&s);
}

#[tokio::test]
async fn evaluating_a_solved_plan_gives_the_solves_costs() {
    let app = spawn_app().await;
    let plain = body(&problem(4, 80, 9), json!({"seed": 2}));
    let mut fleet = plain.clone();
    for (g, speed) in [1.0, 2.5, 0.5, 1.5].into_iter().enumerate() {
        fleet["agents"][g]["speed"] = json!(speed);
        fleet["agents"][g]["end"] = json!(if g == 1 { "open" } else { "depot" });
    }
    fleet["tasks"][3]["service"] = json!(4.0);
    for mut b in [plain, fleet] {
        let (status, s) = solve(&app, &b).await;
        assert_eq!(status, 200, "{s}");
        for (g, r) in s["routes"].as_array().unwrap().iter().enumerate() {
            assert_eq!(r["agent"], b["agents"][g]["id"]);
            b["agents"][g]["route"] = r["tasks"].clone();
        }
        b["options"] = json!({"mode": "evaluate"});
        let (status, e) = solve(&app, &b).await;
        assert_eq!(status, 200, "{e}");
        assert_eq!(e["violations"], json!([]), "{e}");
        for key in ["max_cost", "total_cost"] {
            let (a, b) = (s[key].as_f64().unwrap(), e[key].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-9, "{key}: solve {a}, evaluate {b}");
        }
        assert_eq!(e["routes"], s["routes"]);
    }
}
