//! TSPLIB `.tsp` files with a NODE_COORD_SECTION (EUC_2D or ATT).

use std::path::Path;

use super::{parse_coords, read_text, EdgeWeight, Instance, ReadError};

pub fn read(path: &Path) -> Result<Instance, ReadError> {
    parse(&read_text(path)?)
}

pub fn parse(text: &str) -> Result<Instance, ReadError> {
    let mut name = String::new();
    let mut weight = None;
    let mut points = Vec::new();
    let mut in_coords = false;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line == "EOF" {
            break;
        }
        if in_coords {
            if let Some(p) = parse_coords(i + 1, line)? {
                points.push(p);
            }
            continue;
        }
        if line.starts_with("NODE_COORD_SECTION") {
            in_coords = true;
            continue;
        }
        if let Some((key, value)) = line.split_once(':') {
            let value = value.trim();
            match key.trim() {
                "NAME" => name = value.to_string(),
                "EDGE_WEIGHT_TYPE" => {
                    weight = Some(match value {
                        "EUC_2D" => EdgeWeight::Euclidean,
                        "ATT" => EdgeWeight::Att,
                        other => {
                            return Err(ReadError::Parse {
                                line: i + 1,
                                message: format!("EDGE_WEIGHT_TYPE {other} is not supported"),
                            })
                        }
                    })
                }
                _ => {}
            }
        }
    }
    if !in_coords {
        return Err(ReadError::Parse {
            line: 0,
            message: "no NODE_COORD_SECTION".into(),
        });
    }
    Ok(Instance {
        name,
        weight: weight.unwrap_or(EdgeWeight::Euclidean),
        points,
        salesmen: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_file_parses() {
        let inst = parse("NAME : tiny\nTYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : ATT\nNODE_COORD_SECTION\n1 0 0\n2 3 4\n3 1 1\nEOF\n").unwrap();
        assert_eq!(inst.name, "tiny");
        assert_eq!(inst.weight, EdgeWeight::Att);
        assert_eq!(inst.points, vec![[0.0, 0.0], [3.0, 4.0], [1.0, 1.0]]);
    }

    #[test]
    fn unsupported_weights_are_refused() {
        assert!(parse("EDGE_WEIGHT_TYPE : GEO\nNODE_COORD_SECTION\n1 0 0\n").is_err());
    }
}
