//! The JSON form of a problem, as `mtsp gen`, the benchmarks and the tests write it, and the
//! `Id` that agents and tasks are named by. Reading that form is `super::decode`'s job.

use std::fmt;

use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use mtsp_solver::Distance;
use mtsp_solver::Problem;

/// The name of an agent or a task, as the caller wrote it: text (`"uav-1"`) or an integer
/// (`7`, as VROOM users send). The solver compares ids as text, so `7` and `"7"` are the same
/// id (two elements so named collide); what is remembered is the form, so that each id is
/// echoed back exactly as it was given.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id {
    text: String,
    integer: bool,
}

impl Id {
    /// A text id.
    pub fn text(text: impl Into<String>) -> Id {
        Id {
            text: text.into(),
            integer: false,
        }
    }

    /// An integer id (any JSON integer that fits 64 bits, signed or not).
    pub fn integer(n: impl Into<i128>) -> Id {
        Id {
            text: n.into().to_string(),
            integer: true,
        }
    }

    /// The id as the solver knows it: its text, or an integer's decimal digits.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// Returns true if the caller wrote this id as an integer.
    pub fn is_integer(&self) -> bool {
        self.integer
    }

    /// Agent `g`'s id in `problem`, in the form it was given.
    pub fn of_agent(problem: &Problem, g: usize) -> Id {
        Id {
            text: problem.agents()[g].id.clone(),
            integer: problem.id_is_integer(g),
        }
    }

    /// Task `i`'s id in `problem`, in the form it was given.
    pub fn of_task(problem: &Problem, i: usize) -> Id {
        Id {
            text: problem.tasks()[i].id.clone(),
            integer: problem.id_is_integer(problem.agents().len() + i),
        }
    }
}

impl fmt::Display for Id {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

impl PartialEq<str> for Id {
    fn eq(&self, other: &str) -> bool {
        self.text == other
    }
}

impl PartialEq<&str> for Id {
    fn eq(&self, other: &&str) -> bool {
        self.text == *other
    }
}

impl Serialize for Id {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.integer {
            // The text of an integer id is always an integer's digits; the fallbacks are for
            // form's sake.
            if let Ok(n) = self.text.parse::<i64>() {
                return s.serialize_i64(n);
            }
            if let Ok(n) = self.text.parse::<u64>() {
                return s.serialize_u64(n);
            }
        }
        s.serialize_str(&self.text)
    }
}

/// Reads an id back from a solution (clients and tests do): a string or an integer. A request's
/// ids are read by `super::decode`, which also names what is wrong.
impl<'de> Deserialize<'de> for Id {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Id, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Id;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an integer or a string")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Id, E> {
                Ok(Id::text(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Id, E> {
                Ok(Id::integer(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Id, E> {
                Ok(Id::integer(v))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct ProblemDto {
    pub agents: Vec<AgentDto>,
    pub tasks: Vec<TaskDto>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub options: Option<OptionsDto>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance: Option<DistanceDto>,
}

#[derive(Clone, Debug, Serialize)]
pub struct AgentDto {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub id: Option<Id>,
    pub depot: [f64; 2],
}

#[derive(Clone, Debug, Serialize)]
pub struct TaskDto {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub id: Option<Id>,
    pub location: [f64; 2],
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct OptionsDto {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub algorithm: Option<AlgorithmDto>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub neighbors: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_limit_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_passes: Option<u64>,
    /// An iteration budget for the improvement phase (deterministic, unlike a time limit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u64>,
}

#[derive(Clone, Copy, Debug, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AlgorithmDto {
    Paper,
    Fast,
}

#[derive(Clone, Debug, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum DistanceDto {
    Euclidean,
    Geographic,
    Matrix {
        matrix: Vec<Vec<f64>>,
    },
    Obstacles {
        polygons: Vec<Vec<[f64; 2]>>,
        #[serde(skip_serializing_if = "Option::is_none")]
        resolution: Option<f64>,
    },
}

impl ProblemDto {
    /// The wire form of a problem, with every id spelled out in the form it was given.
    pub fn from_problem(problem: &Problem, options: Option<OptionsDto>) -> ProblemDto {
        ProblemDto {
            agents: (0..problem.agents().len())
                .map(|g| AgentDto {
                    id: Some(Id::of_agent(problem, g)),
                    depot: problem.agents()[g].depot,
                })
                .collect(),
            tasks: (0..problem.tasks().len())
                .map(|i| TaskDto {
                    id: Some(Id::of_task(problem, i)),
                    location: problem.tasks()[i].location,
                })
                .collect(),
            options,
            distance: match problem.distance() {
                Distance::Euclidean => None,
                Distance::Geographic => Some(DistanceDto::Geographic),
                Distance::Matrix(m) => Some(DistanceDto::Matrix {
                    matrix: (0..m.size())
                        .map(|a| (0..m.size()).map(|b| m.get(a, b)).collect())
                        .collect(),
                }),
                Distance::Obstacles(o) => Some(DistanceDto::Obstacles {
                    polygons: o.polygons().iter().map(|p| p.vertices.clone()).collect(),
                    resolution: o.resolution(),
                }),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_serialise_in_the_form_they_were_given() {
        let ids = vec![
            Id::integer(7),
            Id::text("7"),
            Id::integer(-3),
            Id::integer(u64::MAX),
        ];
        let json = serde_json::to_string(&ids).unwrap();
        assert_eq!(json, format!(r#"[7,"7",-3,{}]"#, u64::MAX));
        let back: Vec<Id> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, ids);
        assert_eq!(Id::integer(7).as_str(), Id::text("7").as_str());
    }
}
