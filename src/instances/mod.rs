//! Benchmark files and generated problems: TSPLIB `.tsp`, He & Hao `.txt` instances and MILS
//! certificates, and seeded random problems, all turned into `Problem`s.

pub mod generate;
pub mod hehao;
pub mod tsplib;

use std::sync::Arc;

use mtsp_solver::{Agent, Problem, ProblemError, Task};
use mtsp_solver::{Distance, Matrix};

/// How a benchmark file defines distances.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeWeight {
    /// Real-valued Euclidean (the min-max mTSP literature does not round TSPLIB's EUC_2D).
    Euclidean,
    /// TSPLIB's pseudo-Euclidean ATT distance, an integer.
    Att,
}

/// Node coordinates read from a file, node 1 first.
#[derive(Clone, Debug)]
pub struct Instance {
    pub name: String,
    pub weight: EdgeWeight,
    pub points: Vec<[f64; 2]>,
    /// The salesmen count the file names, if it names one (He & Hao files do).
    pub salesmen: Option<usize>,
}

/// The most salesmen a file's header or `--agents` may ask for: the service's default agent cap,
/// so that the CLI accepts what a default server accepts. A header's count is the file's word,
/// not a size it has paid for: without a cap `mtsp solve` would try to allocate that many agents.
pub const MAX_SALESMEN: usize = crate::config::DEFAULT_MAX_AGENTS;

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("line {line}: {message}")]
    Parse { line: usize, message: String },
    #[error("{0}")]
    Problem(#[from] ProblemError),
}

impl Instance {
    /// The min-max mTSP the literature makes of it: node 1 is the depot of all `salesmen`
    /// agents (ids `1`..), the other nodes are the tasks (ids are the node numbers).
    pub fn to_problem(&self, salesmen: usize) -> Result<Problem, ReadError> {
        if self.points.len() < 2 {
            return Err(ReadError::Parse {
                line: 0,
                message: "an instance needs a depot and at least one task".into(),
            });
        }
        if !(1..=MAX_SALESMEN).contains(&salesmen) {
            return Err(ReadError::Parse {
                line: 0,
                message: format!("{salesmen} salesmen: from 1 to {MAX_SALESMEN} are accepted"),
            });
        }
        let depot = self.points[0];
        let agents = (1..=salesmen)
            .map(|i| Agent {
                id: i.to_string(),
                depot,
            })
            .collect();
        let tasks = self.points[1..]
            .iter()
            .enumerate()
            .map(|(i, &location)| Task {
                id: (i + 2).to_string(),
                location,
            })
            .collect();
        let distance = match self.weight {
            EdgeWeight::Euclidean => Distance::Euclidean,
            EdgeWeight::Att => {
                let nodes: Vec<[f64; 2]> = std::iter::repeat_n(depot, salesmen)
                    .chain(self.points[1..].iter().copied())
                    .collect();
                let rows = nodes
                    .iter()
                    .map(|a| nodes.iter().map(|b| att(*a, *b)).collect())
                    .collect();
                Distance::Matrix(Arc::new(
                    Matrix::from_rows(rows)
                        .map_err(|e| ReadError::Problem(ProblemError { errors: e }))?,
                ))
            }
        };
        Ok(Problem::new(agents, tasks, distance)?)
    }
}

/// TSPLIB's ATT distance: sqrt((dx² + dy²) / 10), rounded up unless it is already whole.
pub fn att(a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    let r = ((dx * dx + dy * dy) / 10.0).sqrt();
    let t = r.round();
    if t < r {
        t + 1.0
    } else {
        t
    }
}

pub(crate) fn read_text(path: &std::path::Path) -> Result<String, ReadError> {
    std::fs::read_to_string(path).map_err(|source| ReadError::Io {
        path: path.display().to_string(),
        source,
    })
}

pub(crate) fn parse_coords(line_no: usize, line: &str) -> Result<Option<[f64; 2]>, ReadError> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    match fields.len() {
        0 => Ok(None),
        3 => {
            let num = |s: &str| {
                s.parse::<f64>().map_err(|_| ReadError::Parse {
                    line: line_no,
                    message: format!("{s:?} is not a number"),
                })
            };
            Ok(Some([num(fields[1])?, num(fields[2])?]))
        }
        _ => Err(ReadError::Parse {
            line: line_no,
            message: format!("expected `id x y`, found {line:?}"),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn att_rounds_up_fractions() {
        assert_eq!(att([0.0, 0.0], [10.0, 0.0]), 4.0); // sqrt(10) = 3.16 → 4
        assert_eq!(att([0.0, 0.0], [0.0, 0.0]), 0.0);
    }

    #[test]
    fn every_agent_starts_at_node_one() {
        let inst = Instance {
            name: "t".into(),
            weight: EdgeWeight::Euclidean,
            points: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
            salesmen: None,
        };
        let p = inst.to_problem(2).unwrap();
        assert_eq!(p.agents().len(), 2);
        assert!(p.agents().iter().all(|a| a.depot == [0.0, 0.0]));
        assert_eq!(p.tasks()[0].id, "2");
    }

    #[test]
    fn an_absurd_salesmen_count_is_refused_before_anything_is_allocated() {
        // A He & Hao header's M is the CLI's default agent count: `mtsp solve` on this file
        // used to abort on a capacity overflow (or run out of memory for smaller huge counts).
        let inst = hehao::parse("big EUC_2D 2 18446744073709551615\n1 0 0\n2 3 4\n").unwrap();
        let err = inst.to_problem(inst.salesmen.unwrap()).unwrap_err();
        assert!(err.to_string().contains("salesmen"), "{err}");
        for salesmen in [0, MAX_SALESMEN + 1] {
            assert!(inst.to_problem(salesmen).is_err(), "{salesmen}");
        }
        assert_eq!(
            inst.to_problem(MAX_SALESMEN).unwrap().agents().len(),
            MAX_SALESMEN
        );
    }
}
