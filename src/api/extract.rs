//! The problem body extractor: content type, size, JSON syntax and validation, each refused
//! with its own problem JSON (415, 413, 400, 422). Parse, don't validate twice: a handler that
//! takes `ProblemJson` holds a valid `Problem`.

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{header, StatusCode};

use super::error::{ApiError, FieldProblem};
use super::{AppState, Limits};
use crate::wire::{DecodeError, DistanceDto, ProblemDto};
use mtsp_solver::Options;
use mtsp_solver::Problem;

/// Bodies larger than this are decoded on a blocking thread, off the async workers.
const DECODE_INLINE_MAX: usize = 64 * 1024;

/// The largest coordinate or distance accepted: beyond it sums of distances lose all
/// precision (and may overflow), so such a problem is refused rather than solved badly.
pub const MAX_COORDINATE: f64 = 1e12;

/// A validated problem and its options, from a JSON body.
#[derive(Debug)]
pub struct ProblemJson(pub Problem, pub Options);

/// Returns true if and only if `value` names JSON (`application/json` or `application/*+json`,
/// with any parameters).
pub fn is_json(value: &str) -> bool {
    let essence = value
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    essence == "application/json"
        || (essence.starts_with("application/") && essence.ends_with("+json"))
}

impl FromRequest<AppState> for ProblemJson {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<ProblemJson, ApiError> {
        let content_type = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("");
        if !is_json(content_type) {
            return Err(ApiError::UnsupportedMediaType(format!(
                "the body must be application/json, not {:?}",
                content_type
            )));
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|rejection| {
            if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::TooLarge(format!(
                    "the body is larger than {} bytes",
                    state.limits.max_body_bytes
                ))
            } else {
                ApiError::BadRequest(rejection.body_text())
            }
        })?;
        let limits = state.limits.clone();
        let blocking = |f: Box<dyn FnOnce() -> Result<ProblemJson, ApiError> + Send>| async {
            tokio::task::spawn_blocking(f)
                .await
                .map_err(|e| ApiError::Internal(format!("decoding task: {e}")))?
        };
        if bytes.len() > DECODE_INLINE_MAX {
            return blocking(Box::new(move || decode(&bytes, &limits))).await;
        }
        let dto = parse(&bytes, &limits)?;
        // Checking nodes against obstacles is geometry, not parsing: never on the runtime.
        if matches!(dto.distance, Some(DistanceDto::Obstacles { .. })) {
            blocking(Box::new(move || validate(dto, &limits))).await
        } else {
            validate(dto, &limits)
        }
    }
}

/// Decodes and validates a problem body, with the server's size caps.
pub fn decode(bytes: &[u8], limits: &Limits) -> Result<ProblemJson, ApiError> {
    validate(parse(bytes, limits)?, limits)
}

/// Parses a body and applies the caps that need no geometry.
fn parse(bytes: &[u8], limits: &Limits) -> Result<ProblemDto, ApiError> {
    let (max_agents, max_tasks) = (limits.max_agents, limits.max_tasks);
    let dto = ProblemDto::from_json(bytes).map_err(|e| match e {
        DecodeError::Syntax(s) => ApiError::MalformedJson(s),
        DecodeError::Invalid(p) => ApiError::from(p),
    })?;
    check_shape(bytes)?;
    let mut too_big = Vec::new();
    if dto.agents.len() > max_agents {
        too_big.push(FieldProblem {
            pointer: "/agents".into(),
            message: format!("at most {max_agents} agents are accepted"),
        });
    }
    if dto.tasks.len() > max_tasks {
        too_big.push(FieldProblem {
            pointer: "/tasks".into(),
            message: format!("at most {max_tasks} tasks are accepted"),
        });
    }
    if !too_big.is_empty() {
        return Err(ApiError::Invalid(too_big));
    }
    let mut out_of_range = Vec::new();
    let mut check = |pointer: String, values: &[f64]| {
        if out_of_range.len() < 100 && values.iter().any(|v| v.abs() > MAX_COORDINATE) {
            out_of_range.push(FieldProblem {
                pointer,
                message: format!("values must lie within ±{MAX_COORDINATE:e}"),
            });
        }
    };
    for (i, a) in dto.agents.iter().enumerate() {
        check(format!("/agents/{i}/depot"), &a.depot);
    }
    for (i, t) in dto.tasks.iter().enumerate() {
        check(format!("/tasks/{i}/location"), &t.location);
    }
    match &dto.distance {
        Some(DistanceDto::Matrix { matrix }) => {
            for (i, row) in matrix.iter().enumerate() {
                check(format!("/distance/matrix/{i}"), row);
            }
        }
        Some(DistanceDto::Obstacles { polygons, .. }) => {
            for (j, poly) in polygons.iter().enumerate() {
                for (i, v) in poly.iter().enumerate() {
                    check(format!("/distance/polygons/{j}/{i}"), v);
                }
            }
        }
        _ => {}
    }
    if !out_of_range.is_empty() {
        return Err(ApiError::Invalid(out_of_range));
    }
    Ok(dto)
}

/// Builds the problem from a parsed body, with every semantic check.
fn validate(dto: ProblemDto, limits: &Limits) -> Result<ProblemJson, ApiError> {
    let (problem, options) = dto.into_problem_capped(limits.max_table_bytes)?;
    Ok(ProblemJson(problem, options))
}

/// serde also reads a struct from a JSON array (`"options": [null, 5]`); the contract says
/// objects, so a second, cheap pass refuses arrays where objects belong.
fn check_shape(bytes: &[u8]) -> Result<(), ApiError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    serde_path_to_error::deserialize::<_, Shape>(&mut de)
        .map(|_| ())
        .map_err(|e| {
            let pointer: String = e
                .path()
                .iter()
                .map(|seg| match seg {
                    serde_path_to_error::Segment::Seq { index } => format!("/{index}"),
                    serde_path_to_error::Segment::Map { key } => format!("/{key}"),
                    _ => String::new(),
                })
                .collect();
            ApiError::Invalid(vec![FieldProblem {
                pointer,
                message: "must be a JSON object".into(),
            }])
        })
}

#[derive(serde::Deserialize)]
struct Shape {
    #[serde(default)]
    #[allow(dead_code)]
    agents: Vec<ObjectOnly>,
    #[serde(default)]
    #[allow(dead_code)]
    tasks: Vec<ObjectOnly>,
    #[serde(default)]
    #[allow(dead_code)]
    options: Option<ObjectOnly>,
    #[serde(default)]
    #[allow(dead_code)]
    distance: Option<ObjectOnly>,
}

/// Any JSON object, its content skipped; anything else is an error.
struct ObjectOnly;

impl<'de> serde::Deserialize<'de> for ObjectOnly {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<ObjectOnly, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = ObjectOnly;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut m: A,
            ) -> Result<ObjectOnly, A::Error> {
                while m
                    .next_entry::<serde::de::IgnoredAny, serde::de::IgnoredAny>()?
                    .is_some()
                {}
                Ok(ObjectOnly)
            }
        }
        d.deserialize_map(V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(max_agents: usize, max_tasks: usize) -> Limits {
        Limits {
            max_agents,
            max_tasks,
            ..Limits::from_config(&crate::config::Config::default())
        }
    }

    #[test]
    fn json_content_types_are_recognised() {
        assert!(is_json("application/json"));
        assert!(is_json("Application/JSON; charset=utf-8"));
        assert!(is_json("application/problem+json"));
        assert!(!is_json("text/plain"));
        assert!(!is_json(""));
    }

    #[test]
    fn arrays_are_refused_where_objects_belong() {
        for (body, pointer) in [
            (&br#"{"agents": [{"depot": [0, 0]}], "tasks": [{"location": [1, 1]}], "options": [null, null]}"#[..], "/options"),
            (br#"{"agents": [[null, [0, 0]]], "tasks": [{"location": [1, 1]}]}"#, "/agents/0"),
        ] {
            match decode(body, &limits(10, 10)) {
                Err(ApiError::Invalid(e)) => assert_eq!(e[0].pointer, pointer),
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn size_caps_point_at_the_list() {
        let body = br#"{"agents": [{"depot": [0, 0]}, {"depot": [1, 1]}], "tasks": [{"location": [1, 1]}]}"#;
        match decode(body, &limits(1, 10)) {
            Err(ApiError::Invalid(e)) => assert_eq!(e[0].pointer, "/agents"),
            other => panic!("{other:?}"),
        }
    }
}
