//! `POST /v1/jobs/{id}/replan`: a new job from a job's stored problem, patched with what
//! changed since (tasks done, added or removed, agents moved or gone), warm-started from the
//! job's best plan so far. Everything is read from the store, so any replica answers, after
//! any restart.
//!
//! The patch is applied to the stored body as JSON, producing a problem body in the request
//! form (`agents[].route`, `locked`, `available`), which the one decoder then validates like
//! any submission: what the patch gets wrong is named at the patch's own pointers.

use axum::body::Bytes;
use axum::extract::{Path, State};
use axum::http::{header, HeaderMap};
use axum::response::Response;
use serde_json::{Map, Value};

use super::error::{ApiError, FieldProblem};
use super::jobs::{accepted, find, idempotency_key};
use super::AppState;
use crate::auth::Owner;
use crate::jobs::plan_routes;
use crate::wire::Id;
use mtsp_solver::{Distance, Problem};

/// The patch's fields.
const FIELDS: &[&str] = &[
    "done",
    "positions",
    "unavailable",
    "add_tasks",
    "remove_tasks",
    "lock_next",
    "options",
];

/// `POST /v1/jobs/{id}/replan`: 202 with `Location` and the new job (its `parent` is `id`);
/// 404 without the job, 409 while it has no plan, 422 for a patch that does not fit it. With
/// an `Idempotency-Key` sent before for the same parent and patch, 200 with that job.
pub async fn replan(
    State(state): State<AppState>,
    owner: Owner,
    Path(id): Path<String>,
    headers: HeaderMap,
    body: Bytes,
) -> Result<Response, ApiError> {
    let parent = find(&state, &owner, &id).await?;
    let key = idempotency_key(&headers)?;
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    // An empty body is an empty patch: re-plan as things stand.
    let patch: Value = if body.is_empty() {
        Value::Object(Map::new())
    } else if !super::extract::is_json(content_type) {
        return Err(ApiError::UnsupportedMediaType(format!(
            "the body must be application/json, not {content_type:?}"
        )));
    } else {
        serde_json::from_slice(&body).map_err(|e| ApiError::MalformedJson(e.to_string()))?
    };
    let store = state.jobs.store();
    let plan = store.best_plan(parent.id).await?.ok_or_else(|| {
        ApiError::NoSolution(format!(
            "job {id} is {} and has no plan yet to re-plan from",
            parent.status.as_str()
        ))
    })?;
    let stored = store
        .input(parent.id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("no job {id:?}")))?;
    let caps = state.limits.caps();
    let (problem, bytes) = tokio::task::spawn_blocking(move || {
        let (old, ..) = super::extract::decode(&stored, &caps)?;
        let root: Value = serde_json::from_slice(&stored)
            .map_err(|e| ApiError::Internal(format!("a stored problem: {e}")))?;
        let routes = plan_routes(&old, &plan)
            .map_err(|e| ApiError::Internal(format!("the stored plan: {e}")))?;
        let (patched, origins) = apply(root, &old, &routes, &patch).map_err(ApiError::Invalid)?;
        let bytes = serde_json::to_vec(&patched)
            .map_err(|e| ApiError::Internal(format!("a patched problem: {e}")))?;
        match super::extract::decode(&bytes, &caps) {
            Ok((problem, ..)) => Ok((problem, bytes)),
            Err(ApiError::Invalid(errors)) => Err(ApiError::Invalid(origins.map(errors))),
            Err(other) => Err(other),
        }
    })
    .await
    .map_err(|e| ApiError::Internal(format!("re-planning task: {e}")))??;
    // A retry repeats the parent and the patch; the patched problem need not repeat.
    let mut request = format!("replan {}\n", parent.id).into_bytes();
    request.extend_from_slice(&body);
    let submitted = state
        .jobs
        .submit(
            &owner,
            &bytes,
            &request,
            &problem,
            key.as_deref(),
            Some(parent.id),
        )
        .await;
    drop(problem);
    accepted(&state, key, submitted)
}

/// Where parts of the patched problem came from in the patch: a decoder's pointer into the
/// former is reported at the latter.
#[derive(Debug, Default)]
pub struct Origins(Vec<(String, String)>);

impl Origins {
    fn add(&mut self, patched: String, patch: String) {
        self.0.push((patched, patch));
    }

    /// The errors with each pointer under a patched part moved to the patch's pointer.
    pub fn map(&self, errors: Vec<FieldProblem>) -> Vec<FieldProblem> {
        errors
            .into_iter()
            .map(|mut e| {
                for (patched, patch) in &self.0 {
                    if let Some(rest) = e.pointer.strip_prefix(patched.as_str()) {
                        if rest.is_empty() || rest.starts_with('/') {
                            e.pointer = format!("{patch}{rest}");
                            break;
                        }
                    }
                }
                e
            })
            .collect()
    }
}

/// A key as a JSON pointer's token (RFC 6901).
fn token(key: &str) -> String {
    key.replace('~', "~0").replace('/', "~1")
}

/// An id in the patch, as the solver compares ids: a string, or an integer's digits.
fn id_text(v: &Value) -> Option<String> {
    match v {
        Value::String(s) => Some(s.clone()),
        Value::Number(n) if n.is_i64() || n.is_u64() => Some(n.to_string()),
        _ => None,
    }
}

/// The faults found so far.
#[derive(Default)]
struct Faults(Vec<FieldProblem>);

impl Faults {
    fn push(&mut self, pointer: impl Into<String>, message: impl Into<String>) {
        self.0.push(FieldProblem {
            pointer: pointer.into(),
            message: message.into(),
        });
    }
}

/// The patch's list `field` of ids, each known to `index` (agent or task ids): their indices,
/// the faults recorded.
fn id_list(
    patch: &Map<String, Value>,
    field: &str,
    what: &str,
    index: &std::collections::HashMap<&str, usize>,
    faults: &mut Faults,
) -> Vec<(usize, usize)> {
    let Some(v) = patch.get(field) else {
        return Vec::new();
    };
    let Some(list) = v.as_array() else {
        faults.push(
            format!("/{field}"),
            format!("must be an array of {what} ids"),
        );
        return Vec::new();
    };
    let mut out = Vec::new();
    for (j, item) in list.iter().enumerate() {
        let at = format!("/{field}/{j}");
        match id_text(item) {
            None => faults.push(at, format!("must be a {what} id (a string or an integer)")),
            Some(id) => match index.get(id.as_str()) {
                Some(&i) => out.push((j, i)),
                None => faults.push(at, format!("the job's problem has no {what} {id:?}")),
            },
        }
    }
    out
}

/// RFC 7386 merge: `patch`'s members over `target`'s, objects merged member by member, `null`
/// removing a member.
fn merge(target: &mut Value, patch: &Value) {
    let Value::Object(p) = patch else {
        *target = patch.clone();
        return;
    };
    if !target.is_object() {
        *target = Value::Object(Map::new());
    }
    let t = target.as_object_mut().expect("an object");
    for (k, v) in p {
        if v.is_null() {
            t.remove(k);
        } else {
            merge(t.entry(k.clone()).or_insert(Value::Null), v);
        }
    }
}

/// Applies `patch` to the stored problem `root` (decoded as `old`), whose best plan is
/// `routes` (task indices per agent): the patched problem's body and where its parts came
/// from, or the patch's faults.
pub fn apply(
    mut root: Value,
    old: &Problem,
    routes: &[Vec<usize>],
    patch: &Value,
) -> Result<(Value, Origins), Vec<FieldProblem>> {
    let mut faults = Faults::default();
    let Some(patch) = patch.as_object() else {
        faults.push("", "the body must be an object (a patch)");
        return Err(faults.0);
    };
    for key in patch.keys().filter(|k| !FIELDS.contains(&k.as_str())) {
        faults.push(
            format!("/{}", token(key)),
            format!("unknown field; expected one of {}", FIELDS.join(", ")),
        );
    }
    let matrix = matches!(old.distance(), Distance::Matrix(_));
    let task_ix: std::collections::HashMap<&str, usize> = old
        .tasks()
        .iter()
        .enumerate()
        .map(|(i, t)| (t.id.as_str(), i))
        .collect();
    let agent_ix: std::collections::HashMap<&str, usize> = old
        .agents()
        .iter()
        .enumerate()
        .map(|(g, a)| (a.id.as_str(), g))
        .collect();
    let (k, n) = (old.agents().len(), old.tasks().len());

    // Which tasks leave, and which patch entry sent each (for a matrix row that cannot go).
    let mut gone: Vec<Option<String>> = vec![None; n];
    for field in ["done", "remove_tasks"] {
        for (j, i) in id_list(patch, field, "task", &task_ix, &mut faults) {
            gone[i].get_or_insert(format!("/{field}/{j}"));
        }
    }
    let unavailable = id_list(patch, "unavailable", "agent", &agent_ix, &mut faults);

    let mut positions: Vec<(usize, String, Value)> = Vec::new();
    match patch.get("positions") {
        None => {}
        Some(Value::Object(map)) => {
            for (id, point) in map {
                let at = format!("/positions/{}", token(id));
                let Some(&g) = agent_ix.get(id.as_str()) else {
                    faults.push(at, format!("the job's problem has no agent {id:?}"));
                    continue;
                };
                if matrix {
                    faults.push(
                        at,
                        "a matrix problem names places by row: give the agent's start_index in a \
                         new job instead",
                    );
                    continue;
                }
                let is_point = point
                    .as_array()
                    .is_some_and(|p| p.len() == 2 && p.iter().all(Value::is_number));
                if !is_point {
                    faults.push(at, "must be a point [x, y] (or [lon, lat])");
                    continue;
                }
                positions.push((g, at, point.clone()));
            }
        }
        Some(_) => faults.push("/positions", "must be an object of agent id → point [x, y]"),
    }

    let added: &[Value] = match patch.get("add_tasks") {
        None => &[],
        Some(Value::Array(list)) if matrix && !list.is_empty() => {
            faults.push(
                "/add_tasks",
                "a matrix problem names places by row: a new task needs rows of its own, so \
                 submit a new job instead",
            );
            &[]
        }
        Some(Value::Array(list)) => list,
        Some(_) => {
            faults.push("/add_tasks", "must be an array of tasks");
            &[]
        }
    };
    let mut ids: std::collections::HashSet<String> = old
        .tasks()
        .iter()
        .enumerate()
        .filter(|(i, _)| gone[*i].is_none())
        .map(|(_, t)| t.id.clone())
        .collect();
    for (j, t) in added.iter().enumerate() {
        let Some(obj) = t.as_object() else {
            faults.push(format!("/add_tasks/{j}"), "must be a task (an object)");
            continue;
        };
        if let Some(id) = obj.get("id").and_then(id_text) {
            if !ids.insert(id.clone()) {
                faults.push(
                    format!("/add_tasks/{j}/id"),
                    format!("a task {id:?} is already in the problem"),
                );
            }
        }
    }

    let lock_next = match patch.get("lock_next") {
        None => None,
        Some(v) => match v.as_u64() {
            Some(n) => Some(n as usize),
            None => {
                faults.push("/lock_next", "must be a non-negative integer");
                None
            }
        },
    };
    if patch.get("options").is_some_and(|o| !o.is_object()) {
        faults.push("/options", "must be an object (the options to change)");
    }

    // A matrix keeps its rows for the tasks that stay: a row an agent starts or ends at
    // cannot go.
    let mut rows_gone = vec![false; k + n];
    for (i, g) in gone.iter().enumerate() {
        rows_gone[k + i] = g.is_some();
    }
    if matrix {
        for (g, a) in root["agents"].as_array().into_iter().flatten().enumerate() {
            for field in ["start_index", "end_index"] {
                let Some(row) = a.get(field).and_then(Value::as_u64) else {
                    continue;
                };
                let row = row as usize;
                if row >= k && row < k + n {
                    if let Some(from) = &gone[row - k] {
                        faults.push(
                            from.clone(),
                            format!(
                                "agents[{g}].{field} is this task's row: the task cannot leave \
                                 a matrix problem"
                            ),
                        );
                    }
                }
            }
        }
    }
    if !faults.0.is_empty() {
        return Err(faults.0);
    }

    let mut origins = Origins::default();
    let task_id = |i: usize| serde_json::to_value(Id::of_task(old, i)).unwrap_or(Value::Null);
    // Every task and agent gets its id written out: a default id is its index, which moves
    // when tasks leave.
    let tasks: Vec<Value> = root["tasks"]
        .as_array()
        .cloned()
        .unwrap_or_default()
        .into_iter()
        .enumerate()
        .filter(|(i, _)| gone.get(*i).is_some_and(Option::is_none))
        .map(|(i, mut t)| {
            t["id"] = task_id(i);
            t
        })
        .collect();
    let kept = tasks.len();
    for j in 0..added.len() {
        origins.add(format!("/tasks/{}", kept + j), format!("/add_tasks/{j}"));
    }
    root["tasks"] = Value::Array(tasks.into_iter().chain(added.iter().cloned()).collect());

    let mut agents = root["agents"].as_array().cloned().unwrap_or_default();
    for (g, a) in agents.iter_mut().enumerate() {
        a["id"] = serde_json::to_value(Id::of_agent(old, g)).unwrap_or(Value::Null);
        let full = routes.get(g).map(Vec::as_slice).unwrap_or(&[]);
        // The tasks of the former locked prefix that are still to do stay locked.
        let was_locked = a.get("locked").and_then(Value::as_u64).unwrap_or(0) as usize;
        let still_locked = full
            .iter()
            .take(was_locked)
            .filter(|&&t| gone[t].is_none())
            .count();
        let route: Vec<Value> = full
            .iter()
            .filter(|&&t| gone[t].is_none())
            .map(|&t| task_id(t))
            .collect();
        let obj = a
            .as_object_mut()
            .expect("a decoded problem's agents are objects");
        obj.remove("locked");
        if still_locked > 0 {
            obj.insert("locked".into(), still_locked.into());
        }
        if let Some(n) = lock_next {
            obj.insert("locked".into(), n.min(route.len()).into());
        }
        obj.insert("route".into(), Value::Array(route));
    }
    for (g, at, point) in positions {
        agents[g]["start"] = point;
        origins.add(format!("/agents/{g}/start"), at);
    }
    for (j, g) in unavailable {
        let obj = agents[g].as_object_mut().expect("an object");
        obj.insert("available".into(), false.into());
        obj.remove("locked");
        origins.add(
            format!("/agents/{g}/available"),
            format!("/unavailable/{j}"),
        );
    }
    root["agents"] = Value::Array(agents);

    if matrix && rows_gone.iter().any(|&r| r) {
        drop_rows(&mut root, &rows_gone);
    }
    // A re-plan solves, even from a parent that evaluated a plan, unless the patch asks again.
    if let Some(o) = root["options"].as_object_mut() {
        o.remove("mode");
    }
    if let Some(options) = patch.get("options") {
        merge(&mut root["options"], options);
    }
    Ok((root, origins))
}

/// Removes the matrix's rows and columns of the tasks that left and renumbers the rows the
/// agents name (extra rows come after the tasks').
fn drop_rows(root: &mut Value, gone: &[bool]) {
    let keep = |i: usize| !gone.get(i).copied().unwrap_or(false);
    if let Some(rows) = root["distance"]["matrix"].as_array_mut() {
        let kept: Vec<Value> = rows
            .drain(..)
            .enumerate()
            .filter(|(i, _)| keep(*i))
            .map(|(_, row)| match row {
                Value::Array(cells) => Value::Array(
                    cells
                        .into_iter()
                        .enumerate()
                        .filter(|(j, _)| keep(*j))
                        .map(|(_, c)| c)
                        .collect(),
                ),
                other => other,
            })
            .collect();
        *rows = kept;
    }
    let below = |row: usize| gone.iter().take(row).filter(|&&g| g).count();
    for a in root["agents"].as_array_mut().into_iter().flatten() {
        for field in ["start_index", "end_index"] {
            if let Some(row) = a.get(field).and_then(Value::as_u64) {
                a[field] = (row as usize - below(row as usize)).into();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn parent() -> (Value, Problem) {
        let root = json!({
            "agents": [{"id": "a", "depot": [0, 0], "locked": 2}, {"id": 7, "depot": [9, 0]}],
            "tasks": [
                {"location": [1, 1]}, {"location": [2, 2]}, {"location": [3, 3]},
                {"id": "t", "location": [8, 1]}
            ],
            "options": {"seed": 1, "iterations": 10},
        });
        let decoded = crate::wire::decode(root.to_string().as_bytes(), &Default::default());
        // The stored body may carry fleet fields the decoder of this build refuses; the ids
        // and places are what the patch needs.
        let mut plain = root.clone();
        plain["agents"][0].as_object_mut().unwrap().remove("locked");
        let problem = decoded
            .or_else(|_| crate::wire::decode(plain.to_string().as_bytes(), &Default::default()))
            .unwrap()
            .problem;
        (root, problem)
    }

    #[test]
    fn the_patch_becomes_a_problem_body_warm_started_from_the_plan() {
        let (root, old) = parent();
        // Agent "a" serves 0, 1, 2 (its first two locked); agent 7 serves "t".
        let routes = vec![vec![0, 1, 2], vec![3]];
        let patch = json!({
            "done": ["0"],
            "add_tasks": [{"id": "n", "location": [5, 5]}],
            "unavailable": [7],
            "positions": {"a": [1, 0]},
            "options": {"seed": null, "time_limit_s": 1},
        });
        let (body, origins) = apply(root, &old, &routes, &patch).unwrap();
        assert_eq!(
            body["tasks"],
            json!([
                {"id": "1", "location": [2, 2]}, {"id": "2", "location": [3, 3]},
                {"id": "t", "location": [8, 1]}, {"id": "n", "location": [5, 5]}
            ])
        );
        assert_eq!(body["agents"][0]["route"], json!(["1", "2"]));
        assert_eq!(
            body["agents"][0]["locked"], 1,
            "the locked task still to do"
        );
        assert_eq!(body["agents"][0]["start"], json!([1, 0]));
        assert_eq!(body["agents"][1]["id"], 7, "an integer id stays one");
        assert_eq!(body["agents"][1]["route"], json!(["t"]));
        assert_eq!(body["agents"][1]["available"], false);
        assert_eq!(
            body["options"],
            json!({"iterations": 10, "time_limit_s": 1})
        );
        let mapped = origins.map(vec![
            FieldProblem {
                pointer: "/agents/0/start".into(),
                message: "inside".into(),
            },
            FieldProblem {
                pointer: "/tasks/3/location".into(),
                message: "far".into(),
            },
            FieldProblem {
                pointer: "/tasks/2".into(),
                message: "kept".into(),
            },
        ]);
        let pointers: Vec<&str> = mapped.iter().map(|e| e.pointer.as_str()).collect();
        assert_eq!(
            pointers,
            ["/positions/a", "/add_tasks/0/location", "/tasks/2"]
        );
    }

    #[test]
    fn lock_next_locks_the_first_tasks_of_available_agents_only() {
        let (root, old) = parent();
        let routes = vec![vec![0, 1, 2], vec![3]];
        let patch = json!({"lock_next": 5, "remove_tasks": ["t"], "unavailable": ["a"]});
        let (body, _) = apply(root, &old, &routes, &patch).unwrap();
        assert!(body["agents"][0].get("locked").is_none(), "unavailable");
        assert_eq!(body["agents"][1]["locked"], 0, "its route is empty now");
        assert_eq!(body["agents"][1]["route"], json!([]));
    }

    #[test]
    fn faults_are_named_at_the_patch_pointers() {
        let (root, old) = parent();
        let patch = json!({
            "done": "0", "remove_tasks": [true], "positions": {"a/b": [0, 0], "a": "x"},
            "add_tasks": [{"id": "t", "location": [0, 0]}, 3], "options": 1,
        });
        let faults = apply(root, &old, &[], &patch).unwrap_err();
        let pointers: Vec<&str> = faults.iter().map(|e| e.pointer.as_str()).collect();
        assert_eq!(
            pointers,
            [
                "/done",
                "/remove_tasks/0",
                "/positions/a",
                "/positions/a~1b",
                "/add_tasks/0/id",
                "/add_tasks/1",
                "/options"
            ]
        );
    }
}
