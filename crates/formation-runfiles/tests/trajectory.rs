//! Reading back `trajectory.csv`: hand-written files, a round trip through the writer, and
//! malformed files named by file, line and column.

use std::path::{Path, PathBuf};

use formation_core::method::RobotKinematics;
use formation_core::Vec2;
use formation_runfiles::{read_trajectory, TrajectoryWriter};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn read_trajectory_parses_a_hand_written_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "t.csv",
        "t,A.x,A.y,A.vx,A.vy,B.x,B.y,B.vx,B.vy,formation_error,rcond\n\
         0,-2,-3,0,0,-2,-4,0,0,0.00000000000000031401849173675503,\n\
         0.001,-1.999996044314032,-2.999996810608739,0.5,-0.25,1e-3,2,3,4,2.2e-16,0.42857142857142844\n",
    );
    let t = read_trajectory(&p).unwrap();
    assert_eq!(t.names, ["A", "B"]);
    assert_eq!(t.t, [0.0, 0.001]);
    assert_eq!(t.pos[0], [[-2.0, -3.0], [-1.999996044314032, -2.999996810608739]]);
    assert_eq!(t.vel[0][1], [0.5, -0.25]);
    assert_eq!(t.pos[1][1], [1e-3, 2.0]);
    assert_eq!(t.vel[1][1], [3.0, 4.0]);
    assert_eq!(t.formation_error, [0.00000000000000031401849173675503, 2.2e-16]);
    assert_eq!(t.rcond, [None, Some(0.42857142857142844)]);
}

#[test]
fn read_trajectory_round_trips_the_writer() {
    let dir = tempfile::tempdir().unwrap();
    let names = vec!["A".to_string(), "B".to_string(), "C".to_string()];
    let mut w = TrajectoryWriter::create(dir.path(), &names, true).unwrap();
    let mut rows = vec![];
    for i in 0..5 {
        let t = i as f64 * 0.1;
        let robots: Vec<RobotKinematics> = (0..3)
            .map(|k| RobotKinematics {
                position: Vec2::new(t + k as f64 / 3.0, -t * 1e-17),
                velocity: Vec2::new(std::f64::consts::PI * t, 1.0 / 3.0 + k as f64),
                heading: if k == 1 { Some(t) } else { None },
            })
            .collect();
        let rcond = if i % 2 == 0 { Some(1.0 / (i as f64 + 7.0)) } else { None };
        w.write_row(t, &robots, t * 1e-15, rcond).unwrap();
        rows.push((t, robots, rcond));
    }
    let path = w.finish().unwrap();
    let tr = read_trajectory(&path).unwrap();
    assert_eq!(tr.names, names);
    assert_eq!(tr.t.len(), 5);
    for (i, (t, robots, rcond)) in rows.iter().enumerate() {
        assert_eq!(tr.t[i], *t);
        assert_eq!(tr.formation_error[i], t * 1e-15);
        assert_eq!(tr.rcond[i], *rcond);
        for (k, r) in robots.iter().enumerate() {
            assert_eq!(tr.pos[k][i], [r.position.x, r.position.y]);
            assert_eq!(tr.vel[k][i], [r.velocity.x, r.velocity.y]);
        }
    }
}

#[test]
fn read_trajectory_rejects_malformed_files_naming_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let header = "t,A.x,A.y,A.vx,A.vy,formation_error,rcond\n";
    let cases = [
        ("bad-number.csv", format!("{header}0,1,2,3,4,0,\n0.1,1,2,x3,4,0,\n"), "line 3, column 4 (A.vx)"),
        ("short-row.csv", format!("{header}0,1,2,3,4,0,\n0.1,1,2\n"), "line 3"),
        ("empty-cell.csv", format!("{header}0,1,,3,4,0,\n"), "line 2, column 3 (A.y)"),
        ("bad-header.csv", "t,A.x,A.y,A.speed,A.vy,formation_error,rcond\n".to_string(), "line 1, column 4"),
        ("no-rcond.csv", "t,A.x,A.y,A.vx,A.vy,formation_error\n".to_string(), "line 1, column 7"),
        ("empty.csv", String::new(), "line 1"),
    ];
    for (name, text, want) in cases {
        let p = write(dir.path(), name, &text);
        let err = format!("{:#}", read_trajectory(&p).unwrap_err());
        assert!(err.contains(name), "{name}: {err}");
        assert!(err.contains(want), "{name}: {err}");
    }
    let missing = dir.path().join("missing.csv");
    let err = format!("{:#}", read_trajectory(&missing).unwrap_err());
    assert!(err.contains("missing.csv"), "{err}");
}
