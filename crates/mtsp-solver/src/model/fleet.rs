//! The rules the heterogeneous-fleet fields must satisfy, checked once when a problem is built.

use super::problem::{Agent, End, FieldError, FieldPath, Fleet, Place, Task, MAX_REPORTED_ERRORS};
use crate::metric::Distance;

impl Fleet {
    /// Returns true if some agent starts or ends at a matrix row rather than a point.
    pub fn uses_rows(&self) -> bool {
        self.agents.iter().any(|a| {
            matches!(a.start, Some(Place::Row(_))) || matches!(a.end, End::At(Place::Row(_)))
        })
    }

    /// Returns true if some agent starts or ends away from its depot (an open end counts).
    pub fn moves_ends(&self) -> bool {
        self.agents
            .iter()
            .any(|a| a.start.is_some() || a.end != End::Depot)
    }

    /// Every fault of these fields against the problem's members and distance.
    pub(crate) fn check(
        &self,
        agents: &[Agent],
        tasks: &[Task],
        distance: &Distance,
    ) -> Vec<FieldError> {
        let mut errors = Vec::new();
        let mut push = |path: FieldPath, message: String| {
            if errors.len() < MAX_REPORTED_ERRORS {
                errors.push(FieldError::new(path, message));
            }
        };
        if self.agents.len() != agents.len() || self.tasks.len() != tasks.len() {
            push(
                FieldPath::new(),
                "the fleet fields do not match the agents and tasks".into(),
            );
            return errors;
        }
        let rows = match distance {
            Distance::Matrix(m) => Some(m.size()),
            _ => None,
        };
        let min_rows = agents.len() + tasks.len();
        for (i, a) in self.agents.iter().enumerate() {
            let at = |key: &'static str| FieldPath::new().key("agents").index(i).key(key);
            let places = [
                (a.start, "start", "start_index"),
                (
                    match a.end {
                        End::At(p) => Some(p),
                        _ => None,
                    },
                    "end",
                    "end_index",
                ),
            ];
            for (place, point_key, row_key) in places {
                match (place, distance, rows) {
                    (None, ..) => {}
                    (Some(_), Distance::Obstacles(_), _) => push(
                        at(point_key),
                        "separate starts and ends are not supported with obstacle distances yet"
                            .into(),
                    ),
                    (Some(Place::Point(_)), _, Some(_)) => push(
                        at(point_key),
                        format!("a matrix problem names this point by its row: use {row_key}"),
                    ),
                    (Some(Place::Row(_)), _, None) => push(
                        at(row_key),
                        format!("only a matrix problem has rows: use {point_key}"),
                    ),
                    (Some(Place::Row(r)), _, Some(size)) if r >= size.max(min_rows) => push(
                        at(row_key),
                        format!("row {r} does not exist: the matrix has {size} rows"),
                    ),
                    (Some(Place::Row(_)), ..) => {}
                    (Some(Place::Point(p)), d, None) => {
                        if !p.iter().all(|c| c.is_finite()) {
                            push(at(point_key), "not a finite number".into());
                        } else if *d == Distance::Geographic {
                            let [lon, lat] = p;
                            if !(-180.0..=180.0).contains(&lon) {
                                push(
                                    at(point_key),
                                    format!("longitude {lon} is outside [-180, 180]"),
                                );
                            } else if !(-90.0..=90.0).contains(&lat) {
                                push(
                                    at(point_key),
                                    format!("latitude {lat} is outside [-90, 90]"),
                                );
                            }
                        }
                    }
                }
            }
            if !(a.speed.is_finite() && a.speed > 0.0) {
                push(
                    at("speed"),
                    format!("must be a positive number, not {}", a.speed),
                );
            }
            if !(a.service_factor.is_finite() && a.service_factor >= 0.0) {
                push(
                    at("service_factor"),
                    format!("must be at least 0, not {}", a.service_factor),
                );
            }
            for (v, key) in [
                (a.max_distance, "max_distance"),
                (a.max_duration, "max_duration"),
            ] {
                if let Some(v) = v {
                    if !(v.is_finite() && v >= 0.0) {
                        push(at(key), format!("must be at least 0, not {v}"));
                    }
                }
            }
        }
        let k = agents.len();
        for (i, t) in self.tasks.iter().enumerate() {
            let at = |key: &'static str| FieldPath::new().key("tasks").index(i).key(key);
            if !(t.service.is_finite() && t.service >= 0.0) {
                push(
                    at("service"),
                    format!("must be at least 0, not {}", t.service),
                );
            }
            if let Some(list) = &t.agents {
                for (j, &g) in list.iter().enumerate() {
                    if g >= k {
                        push(at("agents").index(j), format!("agent {g} does not exist"));
                    }
                }
            }
        }
        if matches!(distance, Distance::Obstacles(_)) && errors.is_empty() {
            let plain = Fleet {
                agents: vec![Default::default(); k],
                tasks: vec![Default::default(); tasks.len()],
            };
            if *self != plain {
                errors.push(FieldError::new(
                    FieldPath::new().key("distance").key("type"),
                    "the fleet fields (speed, service, limits, skills) are not supported with \
                     obstacle distances yet",
                ));
            }
        }
        errors
    }
}
