//! Reading back the `trajectory.csv` that `formation run` writes (see
//! [`super::TrajectoryWriter`]).

use std::path::Path;

use anyhow::{bail, Context, Result};

/// A run's trajectory: one row per recorded instant.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// Robot names, in the file's order.
    pub names: Vec<String>,
    /// Time of each row.
    pub t: Vec<f64>,
    /// `pos[robot][row]`: positions (x, y).
    pub pos: Vec<Vec<[f64; 2]>>,
    /// `vel[robot][row]`: velocities (vx, vy).
    pub vel: Vec<Vec<[f64; 2]>>,
    /// Formation error of each row.
    pub formation_error: Vec<f64>,
    /// Reciprocal condition number of each row; `None` where the cell is empty.
    pub rcond: Vec<Option<f64>>,
    /// The target of each row when the file has target columns (a moving target), else empty.
    pub target: Vec<[f64; 2]>,
    /// The centroid's distance to the target of each row, with the target columns.
    pub tracking_error: Vec<f64>,
    /// `heading[robot][row]`: headings φ when the file has heading columns (`A.phi`, … for every
    /// robot once any robot is a unicycle; NaN for robots without one), else empty.
    pub heading: Vec<Vec<f64>>,
}

/// Parses a trajectory CSV: header `t,A.x,A.y,A.vx,A.vy,B.x,…,formation_error,rcond`, then
/// possibly `target.x,target.y,tracking_error`, then possibly one heading column per robot
/// (`A.phi,…`). Errors name the file, the line and the column.
pub fn read_trajectory(path: &Path) -> Result<Trajectory> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    parse(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

fn parse(text: &str) -> Result<Trajectory> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
    let Some((_, header)) = lines.next() else { bail!("line 1: empty file, expected a header") };
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let (names, target, headings) = parse_header(&cols)?;
    let n = names.len();
    let mut tr = Trajectory {
        pos: vec![vec![]; n],
        vel: vec![vec![]; n],
        heading: if headings { vec![vec![]; n] } else { vec![] },
        names,
        ..Trajectory::default()
    };
    for (line, row) in lines {
        if row.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = row.split(',').map(str::trim).collect();
        if cells.len() != cols.len() {
            bail!("line {line}: {} cells, the header has {} columns", cells.len(), cols.len());
        }
        let num = |c: usize| -> Result<f64> {
            cells[c].parse::<f64>().map_err(|_| {
                anyhow::anyhow!("line {line}, column {} ({}): {:?} is not a number", c + 1, cols[c], cells[c])
            })
        };
        tr.t.push(num(0)?);
        for r in 0..n {
            let c = 1 + 4 * r;
            tr.pos[r].push([num(c)?, num(c + 1)?]);
            tr.vel[r].push([num(c + 2)?, num(c + 3)?]);
        }
        tr.formation_error.push(num(1 + 4 * n)?);
        let rc = 2 + 4 * n;
        tr.rcond.push(if cells[rc].is_empty() { None } else { Some(num(rc)?) });
        let mut next = rc + 1;
        if target {
            tr.target.push([num(next)?, num(next + 1)?]);
            tr.tracking_error.push(num(next + 2)?);
            next += 3;
        }
        if headings {
            for r in 0..n {
                tr.heading[r].push(num(next + r)?);
            }
        }
    }
    Ok(tr)
}

/// The robot names from the header, checking its layout, and whether it has target and heading
/// columns.
fn parse_header(cols: &[&str]) -> Result<(Vec<String>, bool, bool)> {
    let bad = |c: usize, want: &str| -> anyhow::Error {
        let got = cols.get(c).map_or("the end of the line".to_string(), |s| format!("{s:?}"));
        anyhow::anyhow!("line 1, column {}: expected {want}, found {got}", c + 1)
    };
    if cols.first() != Some(&"t") {
        return Err(bad(0, "\"t\""));
    }
    let mut names = vec![];
    let mut c = 1;
    while let Some(name) = cols.get(c).and_then(|s| s.strip_suffix(".x")) {
        for (k, field) in ["y", "vx", "vy"].iter().enumerate() {
            let want = format!("{name}.{field}");
            if cols.get(c + 1 + k) != Some(&want.as_str()) {
                return Err(bad(c + 1 + k, &format!("{want:?}")));
            }
        }
        names.push(name.to_string());
        c += 4;
    }
    if cols.get(c) != Some(&"formation_error") {
        return Err(bad(c, "a robot's \"<name>.x\" or \"formation_error\""));
    }
    if cols.get(c + 1) != Some(&"rcond") {
        return Err(bad(c + 1, "\"rcond\""));
    }
    let mut c = c + 2;
    let target = cols.get(c) == Some(&"target.x");
    if target {
        for (k, want) in ["target.y", "tracking_error"].iter().enumerate() {
            if cols.get(c + 1 + k) != Some(want) {
                return Err(bad(c + 1 + k, &format!("{want:?}")));
            }
        }
        c += 3;
    }
    let rest = &cols[c..];
    if rest.is_empty() {
        return Ok((names, target, false));
    }
    for (r, name) in names.iter().enumerate() {
        let want = format!("{name}.phi");
        if rest.get(r) != Some(&want.as_str()) {
            return Err(bad(c + r, &format!("{want:?}")));
        }
    }
    if rest.len() > names.len() {
        return Err(bad(c + names.len(), "the end of the line"));
    }
    Ok((names, target, true))
}

#[cfg(test)]
mod tests {
    use super::parse;

    #[test]
    fn header_errors_say_where() {
        let e = parse("t,A.x,A.y,A.vx\n").unwrap_err().to_string();
        assert!(e.contains("line 1, column 5"), "{e}");
        let e = parse("time,formation_error,rcond\n").unwrap_err().to_string();
        assert!(e.contains("column 1"), "{e}");
        assert!(parse("").is_err());
    }

    #[test]
    fn headings_and_blank_lines() {
        let t = parse("t,A.x,A.y,A.vx,A.vy,formation_error,rcond,A.phi\r\n0,1,2,3,4,0,,NaN\r\n\r\n").unwrap();
        assert_eq!(t.names, ["A"]);
        assert_eq!(t.rcond, [None]);
        assert_eq!(t.pos[0], [[1.0, 2.0]]);
        assert!(t.heading[0][0].is_nan());
        let t = parse("t,A.x,A.y,A.vx,A.vy,formation_error,rcond,A.phi\n0,1,2,3,4,0,,0.25\n").unwrap();
        assert_eq!(t.heading, [[0.25]]);
        let e = parse("t,A.x,A.y,A.vx,A.vy,formation_error,rcond,B.phi\n").unwrap_err().to_string();
        assert!(e.contains("line 1, column 8"), "{e}");
    }

    #[test]
    fn target_columns_before_headings() {
        let t = parse(
            "t,A.x,A.y,A.vx,A.vy,formation_error,rcond,target.x,target.y,tracking_error,A.phi\n\
             0.5,1,2,3,4,0,,0.25,0,1.5,0.125\n",
        )
        .unwrap();
        assert_eq!(
            (t.target.clone(), t.tracking_error.clone(), t.heading.clone()),
            (vec![[0.25, 0.0]], vec![1.5], vec![vec![0.125]])
        );
        let e = parse("t,A.x,A.y,A.vx,A.vy,formation_error,rcond,target.x,tracking_error\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1, column 9") && e.contains("target.y"), "{e}");
    }
}
