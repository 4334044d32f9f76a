//! He & Hao's instance files (`name TYPE N M`, then `id x y` lines) and the MILS certificates
//! (`Route r: 0-…-0`, node ids minus one).

use std::path::Path;

use super::{parse_coords, read_text, EdgeWeight, Instance, ReadError};

pub fn read(path: &Path) -> Result<Instance, ReadError> {
    parse(&read_text(path)?)
}

/// Parses an instance. The header's N is not trusted (mtsp51's says 50 and lists 51 nodes), and
/// some headers leave it out (`name TYPE M`): M is always the last field.
pub fn parse(text: &str) -> Result<Instance, ReadError> {
    let mut lines = text.lines().enumerate();
    let (_, header) = lines.next().ok_or(ReadError::Parse {
        line: 1,
        message: "empty file".into(),
    })?;
    let fields: Vec<&str> = header.split_whitespace().collect();
    if !(3..=4).contains(&fields.len()) {
        return Err(ReadError::Parse {
            line: 1,
            message: format!("expected `name TYPE N M`, found {header:?}"),
        });
    }
    let weight = match fields[1] {
        "EUC_2D" => EdgeWeight::Euclidean,
        "ATT" => EdgeWeight::Att,
        other => {
            return Err(ReadError::Parse {
                line: 1,
                message: format!("type {other} is not supported"),
            })
        }
    };
    let last = fields[fields.len() - 1];
    let salesmen = last.parse().map_err(|_| ReadError::Parse {
        line: 1,
        message: format!("salesmen {last:?} is not a number"),
    })?;
    let mut points = Vec::new();
    for (i, line) in lines {
        if line.trim() == "EOF" {
            break;
        }
        if let Some(p) = parse_coords(i + 1, line)? {
            points.push(p);
        }
    }
    Ok(Instance {
        name: fields[0].to_string(),
        weight,
        points,
        salesmen: Some(salesmen),
    })
}

/// A MILS certificate: each route as node indices (0 = the depot, i = node id − 1), with the
/// depot stripped from both ends, and the objective it prints.
#[derive(Clone, Debug)]
pub struct Certificate {
    pub objective: f64,
    pub routes: Vec<Vec<usize>>,
}

pub fn read_certificate(path: &Path) -> Result<Certificate, ReadError> {
    parse_certificate(&read_text(path)?)
}

pub fn parse_certificate(text: &str) -> Result<Certificate, ReadError> {
    let mut objective = None;
    let mut routes = Vec::new();
    let mut lines = text.lines().enumerate().peekable();
    while let Some((i, line)) = lines.next() {
        if line.starts_with("The objective is") {
            if let Some((_, value)) = lines.next() {
                objective = value.trim().parse::<f64>().ok();
            }
        } else if let Some(rest) = line.strip_prefix("Route ") {
            let (_, stops) = rest.split_once(':').ok_or(ReadError::Parse {
                line: i + 1,
                message: "expected `Route r: 0-...-0`".into(),
            })?;
            let nodes = stops
                .trim()
                .split('-')
                .map(|s| {
                    s.parse::<usize>().map_err(|_| ReadError::Parse {
                        line: i + 1,
                        message: format!("{s:?} is not a node index"),
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            routes.push(nodes.into_iter().filter(|&n| n != 0).collect());
        }
    }
    Ok(Certificate {
        objective: objective.ok_or(ReadError::Parse {
            line: 0,
            message: "no objective".into(),
        })?,
        routes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_nodes_parse() {
        let inst = parse("demo EUC_2D 2 3\n\n1\t0\t0\n2\t3\t4\n3 1 1\n").unwrap();
        assert_eq!(inst.salesmen, Some(3));
        assert_eq!(inst.points.len(), 3);
    }

    #[test]
    fn a_certificate_parses() {
        let c = parse_certificate("The objective is: \n12.5\nRoute 0: 0-2-1-0\nRoute 1: 0-3-0\n")
            .unwrap();
        assert_eq!(c.objective, 12.5);
        assert_eq!(c.routes, vec![vec![2, 1], vec![3]]);
    }
}
