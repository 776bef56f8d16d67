//! Watching a run: the replay page of `formation view` in headless chromium (tests/common), the
//! MCAP recording read back by independent readers (tests/mcap_readback.py), `formation
//! summary`, progress lines, and bad input.
//!
//! The page's test hooks: `?t=T` puts the cursor at time T, `?bench=K` draws K frames and
//! reports the mean time per frame; `#state` (hidden) says what is shown and where the workspace
//! is on the page. `FORMATION_UPDATE_SCREENSHOT=1` copies the screenshot of
//! `screenshots_at_two_times_differ_where_the_robots_moved` to docs/figures/replay.png (the
//! README's picture).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use common::{decode, pre, run_chromium, WINDOW};

/// A generous bound on any browser run (not a speed assertion).
const LIMIT: Duration = Duration::from_secs(120);

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_formation"))
}

fn config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs").join(name)
}

fn formation(args: &[&str]) -> Output {
    let out = bin().args(args).output().expect("the formation binary runs");
    assert!(
        out.status.success() || out.status.code() == Some(3),
        "formation {args:?}: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn fails(args: &[&str]) -> String {
    let out = bin().args(args).output().expect("the formation binary runs");
    assert_eq!(
        out.status.code(),
        Some(1),
        "formation {args:?} should fail: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `formation run CONFIG --out DIR -q EXTRA…` into a fresh folder.
fn run(dir: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(name.trim_end_matches(".toml"));
    let c = config(name);
    let mut args = vec!["run", c.to_str().unwrap(), "-q", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    formation(&args);
    out
}

/// The CSV's rows as numbers (NaN for an empty cell) and its header.
fn csv(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| if v.is_empty() { f64::NAN } else { v.parse().unwrap() }).collect())
        .collect();
    (header, rows)
}

/// Writes the page of `run` and returns its file URL.
fn page(run: &Path) -> String {
    let html = run.join("replay.html");
    formation(&["view", run.to_str().unwrap(), "--html", html.to_str().unwrap()]);
    let text = std::fs::read_to_string(&html).unwrap();
    for forbidden in ["http:", "https:", "src=", "@import", "<link href"] {
        assert!(!text.contains(forbidden), "the page must be self-contained, found {forbidden:?}");
    }
    format!("file://{}", html.display())
}

fn dump(dir: &Path, url: &str, query: &str, profile: &str) -> String {
    run_chromium(&dir.join(profile), &format!("{url}?{query}"), &["--dump-dom".to_string()], LIMIT)
}

fn state(dom: &str) -> serde_json::Value {
    serde_json::from_str(&pre(dom, "state")).expect("#state is JSON")
}

/// Index of the row whose time is nearest `t`.
fn nearest(rows: &[Vec<f64>], t: f64) -> usize {
    (0..rows.len()).min_by(|&a, &b| (rows[a][0] - t).abs().total_cmp(&(rows[b][0] - t).abs())).unwrap()
}

fn same(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

/// The readout's numbers per robot line (`name x y vx vy [phi]`), its row and time.
fn readout(dom: &str) -> (usize, f64, Vec<(String, Vec<f64>)>) {
    let text = pre(dom, "readout");
    let mut lines = text.lines();
    let first: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
    let (row, t) = (first[1].parse().unwrap(), first[5].parse().unwrap());
    lines.next(); // column names
    let robots = lines
        .map(|l| {
            let mut it = l.split_whitespace();
            let name = it.next().unwrap().to_string();
            (name, it.map(|v| if v == "—" { f64::NAN } else { v.parse().unwrap() }).collect())
        })
        .collect();
    (row, t, robots)
}

#[test]
fn the_readout_at_a_set_time_is_the_csv_row_nearest_it() {
    let dir = tempfile::tempdir().unwrap();
    // Three robots; one unicycle with headings.
    for (name, t) in [("ch7-case2.toml", 2.34567), ("ch5-case4.toml", 1.0004)] {
        let out = run(dir.path(), name, &[]);
        let url = page(&out);
        let dom = dump(dir.path(), &url, &format!("t={t}"), &format!("profile-{name}"));
        let (header, rows) = csv(&out);
        let k = nearest(&rows, t);
        let (row, shown_t, robots) = readout(&dom);
        assert_eq!((row, shown_t), (k, rows[k][0]), "{name}: the row nearest t = {t}");
        let names: Vec<&str> = header.iter().filter_map(|h| h.strip_suffix(".x")).collect();
        assert_eq!(robots.iter().map(|r| r.0.as_str()).collect::<Vec<_>>(), names);
        for (r, (robot, values)) in robots.iter().enumerate() {
            let mut want: Vec<f64> = rows[k][1 + 4 * r..5 + 4 * r].to_vec();
            if let Some(c) = header.iter().position(|h| *h == format!("{robot}.phi")) {
                want.push(rows[k][c]);
            }
            assert_eq!(values.len(), want.len(), "{name}: robot {robot}: {values:?} vs {want:?}");
            assert!(
                values.iter().zip(&want).all(|(a, b)| same(*a, *b)),
                "{name}: robot {robot}: {values:?} != {want:?}"
            );
        }
        if name == "ch5-case4.toml" {
            assert_eq!(robots[0].1.len(), 5, "a unicycle's heading is read out");
        }
    }
}

/// More than anti-aliasing: a stroke redrawn as part of a longer path may shift an edge pixel
/// by a few levels.
fn visibly_different(p: [u8; 4], q: [u8; 4]) -> bool {
    p.iter().zip(&q).any(|(a, b)| a.abs_diff(*b) > 32)
}

#[test]
fn screenshots_at_two_times_differ_where_the_robots_moved() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(dir.path(), "ch7-case2.toml", &[]);
    let url = page(&out);
    let (_, rows) = csv(&out);
    let (t1, t2) = (0.5, 4.0);
    let view = state(&dump(dir.path(), &url, &format!("t={t1}"), "profile-state"))["view"].clone();
    let f = |k: &str| view[k].as_f64().unwrap();
    // World → page pixels, as the page maps them.
    let to_px = |x: f64, y: f64| {
        (
            f("left") + f("ox") + (x - f("x0")) * f("scale"),
            f("top") + f("height") - f("oy") - (y - f("y0")) * f("scale"),
        )
    };
    let shoot = |t: f64| {
        let png = dir.path().join(format!("shot-{t}.png"));
        run_chromium(
            &dir.path().join(format!("profile-{t}")),
            &format!("{url}?t={t}"),
            &[format!("--screenshot={}", png.display())],
            LIMIT,
        );
        let (w, h, px) = decode(&png);
        assert_eq!((w, h), WINDOW);
        (png, px)
    };
    let ((_, a), (png_b, b)) = (shoot(t1), shoot(t2));
    let at =
        |px: &[[u8; 4]], x: f64, y: f64| px[(y.round() as usize) * WINDOW.0 as usize + x.round() as usize];
    let (k1, k2) = (nearest(&rows, t1), nearest(&rows, t2));
    let n = 3;
    // Where each robot is at t2 the two pictures differ (the robot is drawn there, at t1 it was
    // elsewhere).
    for r in 0..n {
        let (x, y) = to_px(rows[k2][1 + 4 * r], rows[k2][2 + 4 * r]);
        let (x1, y1) = to_px(rows[k1][1 + 4 * r], rows[k1][2 + 4 * r]);
        assert!((x - x1).hypot(y - y1) > 20.0, "robot {r} moved too little to tell");
        let differs = (-2..=2).flat_map(|i| (-2..=2).map(move |j| (i, j))).filter(|&(i, j)| {
            visibly_different(
                at(&a, x + f64::from(i), y + f64::from(j)),
                at(&b, x + f64::from(i), y + f64::from(j)),
            )
        });
        assert!(
            differs.count() >= 20,
            "robot {r} at t = {t2}: the pictures do not differ at ({x:.0}, {y:.0})"
        );
    }
    // Away from the robots' motion between t1 and t2 (paths, edges and labels within 25 px),
    // the workspace looks the same.
    let mut path: Vec<(f64, f64)> = vec![];
    for row in &rows[k1..=k2] {
        for r in 0..n {
            path.push(to_px(row[1 + 4 * r], row[2 + 4 * r]));
        }
    }
    let near_edges = |x: f64, y: f64| {
        [k1, k2].iter().any(|&k| {
            (0..n).any(|i| {
                (0..n).any(|j| {
                    let (p, q) = (
                        to_px(rows[k][1 + 4 * i], rows[k][2 + 4 * i]),
                        to_px(rows[k][1 + 4 * j], rows[k][2 + 4 * j]),
                    );
                    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
                    let u =
                        (((x - p.0) * dx + (y - p.1) * dy) / (dx * dx + dy * dy).max(1e-9)).clamp(0.0, 1.0);
                    (x - p.0 - u * dx).hypot(y - p.1 - u * dy) < 25.0
                })
            })
        })
    };
    let (left, top, side) = (f("left"), f("top"), f("height"));
    let (mut compared, mut differ) = (0, 0);
    for y in (top as usize + 30..(top + side) as usize - 2).step_by(3) {
        for x in (left as usize + 2..(left + side) as usize - 2).step_by(3) {
            let (xf, yf) = (x as f64, y as f64);
            if path.iter().any(|p| (p.0 - xf).hypot(p.1 - yf) < 25.0) || near_edges(xf, yf) {
                continue;
            }
            compared += 1;
            if visibly_different(at(&a, xf, yf), at(&b, xf, yf)) {
                differ += 1;
                eprintln!("differs at ({x}, {y}): {:?} vs {:?}", at(&a, xf, yf), at(&b, xf, yf));
            }
        }
    }
    assert!(compared > 10_000, "{compared} pixels compared");
    assert_eq!(differ, 0, "{differ} of {compared} pixels away from the robots differ");
    if std::env::var_os("FORMATION_UPDATE_SCREENSHOT").is_some() {
        let to = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/figures/replay.png");
        std::fs::copy(&png_b, &to).unwrap();
    }
}

#[test]
fn a_failed_run_marks_its_failure_time() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(dir.path(), "ch7-case4.toml", &[]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let t = summary["error"]["t"].as_f64().unwrap();
    let dom = dump(dir.path(), &page(&out), "t=100", "profile");
    assert!(
        dom.contains(&format!("failed at t = {t} s: {}", summary["error"]["message"].as_str().unwrap())),
        "banner"
    );
    let (row, shown, _) = readout(&dom);
    let (_, rows) = csv(&out);
    assert_eq!((row, shown), (rows.len() - 1, rows[rows.len() - 1][0]), "the cursor stops at the last row");
}

#[test]
fn a_hundred_robots_and_ten_thousand_steps_load_within_the_bound() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(dir.path(), "team100-grid.toml", &["--t-final", "10", "--method", "penalty"]);
    let url = page(&out);
    let size = std::fs::metadata(out.join("replay.html")).unwrap().len();
    let clock = std::time::Instant::now();
    // The bound is LIMIT on the whole browser run (load, first frame, 10 more frames, dump).
    let dom = dump(dir.path(), &url, "t=5&bench=10", "profile");
    let s = state(&dom);
    eprintln!(
        "100 robots × 10,001 rows: page {:.1} MB, ready {} ms after navigation ({} ms script), {:.1} ms per frame, browser run {:.1} s",
        size as f64 / 1e6,
        s["loadMs"],
        s["scriptMs"],
        s["frameMs"].as_f64().unwrap_or(f64::NAN),
        clock.elapsed().as_secs_f64()
    );
    assert_eq!(s["ready"], true);
    assert_eq!((s["rows"].as_u64(), s["robots"].as_u64()), (Some(10_001), Some(100)));
    assert_eq!(s["row"], 5000);
    assert!(s["stride"].as_u64().unwrap() > 1, "trails are decimated at this size");
    let (row, _, robots) = readout(&dom);
    let (_, rows) = csv(&out);
    assert_eq!(row, 5000);
    assert_eq!(robots.len(), 100, "the readout lists every robot");
    assert!(same(robots[99].1[0], rows[5000][1 + 4 * 99]), "and exactly");
}

/// Runs the independent read-back (Python, the `mcap` and `foxglove-schemas-protobuf`
/// packages) on a recording of `run`.
fn read_back(mcap: &Path, run: &Path) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mcap_readback.py");
    let out = Command::new("python3").arg(&script).arg(mcap).arg(run).output().unwrap_or_else(|e| {
        panic!("cannot run python3 ({e}): the read-back needs python3 with `pip install mcap==1.6.0 foxglove-schemas-protobuf==0.4.0` (.ci/run does)")
    });
    assert!(
        out.status.success(),
        "the read-back of {} failed (missing packages? .ci/run installs them):\n{}{}",
        mcap.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_recording_reads_back_with_the_published_schemas() {
    let dir = tempfile::tempdir().unwrap();
    // --mcap on run (three robots), export of a failed run, and a unicycle's headings.
    let mcap = dir.path().join("case2.mcap");
    let case2 = run(dir.path(), "ch7-case2.toml", &["--mcap", mcap.to_str().unwrap()]);
    read_back(&mcap, &case2);
    for name in ["ch7-case4.toml", "ch5-case4.toml"] {
        let out = run(dir.path(), name, &[]);
        let file = dir.path().join(format!("{name}.mcap"));
        formation(&["export", out.to_str().unwrap(), "--mcap", file.to_str().unwrap()]);
        read_back(&file, &out);
    }
}

#[test]
fn launch_writes_the_recording_when_the_run_ends() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(config("ch7-case1.toml")).unwrap();
    let start = text.find("t_final = ").unwrap();
    let end = start + text[start..].find('\n').unwrap();
    let scenario = dir.path().join("short.toml");
    std::fs::write(&scenario, format!("{}t_final = 0.5{}", &text[..start], &text[end..])).unwrap();
    let (out, mcap) = (dir.path().join("run"), dir.path().join("run.mcap"));
    let o = formation(&[
        "launch",
        scenario.to_str().unwrap(),
        "-q",
        "--out",
        out.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    read_back(&mcap, &out);
}

#[test]
fn summary_prints_what_run_printed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c1");
    let c = config("ch7-case1.toml");
    let first = formation(&["run", c.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let again = formation(&["summary", out.to_str().unwrap()]);
    assert_eq!(String::from_utf8_lossy(&again.stdout), String::from_utf8_lossy(&first.stdout));
}

#[test]
fn progress_is_a_plain_line_off_a_terminal_and_quiet_silences_it() {
    let dir = tempfile::tempdir().unwrap();
    let c = config("ch7-case1.toml");
    let go = |quiet: bool| {
        let mut cmd = bin();
        cmd.env("FORMATION_PROGRESS_AFTER", "0").args([
            "run",
            c.to_str().unwrap(),
            "--out",
            dir.path().to_str().unwrap(),
        ]);
        if quiet {
            cmd.arg("-q");
        }
        String::from_utf8_lossy(&cmd.output().unwrap().stderr).into_owned()
    };
    let err = go(false);
    let last = err.lines().rfind(|l| l.starts_with("progress: ch7-case1 · lagrange: t = "));
    let last = last.unwrap_or_else(|| panic!("no progress line: {err}"));
    assert!(
        last.starts_with("progress: ch7-case1 · lagrange: t = 10.000 / 10 s (100 %), ")
            && last.ends_with("(done)"),
        "{last}"
    );
    assert!(!err.contains('\r'), "no redrawing off a terminal");
    assert!(!go(true).contains("progress:"));
}

/// Nothing but `keep` in `dir`.
fn only(dir: &Path, keep: &[&str]) {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, keep, "left behind in {}", dir.display());
}

#[test]
fn bad_input_is_an_error_naming_the_file_and_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let good = run(dir.path(), "ch7-case1.toml", &["--t-final", "0.2"]);
    let outputs = dir.path().join("outputs");
    std::fs::create_dir(&outputs).unwrap();
    let targets =
        [("view", "--html", outputs.join("page.html")), ("export", "--mcap", outputs.join("run.mcap"))];
    let copy = |name: &str| {
        let d = dir.path().join(name);
        std::fs::create_dir(&d).unwrap();
        for f in ["trajectory.csv", "summary.json"] {
            std::fs::copy(good.join(f), d.join(f)).unwrap();
        }
        d
    };
    let csv_text = std::fs::read_to_string(good.join("trajectory.csv")).unwrap();
    // Truncated mid-row, and cut after a whole row.
    let cut = copy("cut");
    std::fs::write(cut.join("trajectory.csv"), &csv_text[..csv_text.len() - 40]).unwrap();
    let short = copy("short");
    let keep: Vec<&str> = csv_text.lines().take(100).collect();
    std::fs::write(short.join("trajectory.csv"), keep.join("\n") + "\n").unwrap();
    // Columns of other robots.
    let other = copy("other");
    std::fs::write(
        other.join("trajectory.csv"),
        csv_text.replacen("C.x,C.y,C.vx,C.vy", "D.x,D.y,D.vx,D.vy", 1),
    )
    .unwrap();
    // No summary.
    let bare = copy("bare");
    std::fs::remove_file(bare.join("summary.json")).unwrap();
    let missing = dir.path().join("missing");
    for (cmd, flag, target) in &targets {
        let t = target.to_str().unwrap();
        let e = fails(&[cmd, missing.to_str().unwrap(), flag, t]);
        assert!(e.contains(&format!("{}: no such run folder", missing.display())), "{e}");
        let e = fails(&[cmd, cut.to_str().unwrap(), flag, t]);
        assert!(
            e.contains(&format!("{}/trajectory.csv: line ", cut.display()))
                && e.contains("cells, the header has"),
            "{e}"
        );
        let e = fails(&[cmd, short.to_str().unwrap(), flag, t]);
        assert!(
            e.contains(&format!("{}/trajectory.csv: 99 rows", short.display())) && e.contains("truncated"),
            "{e}"
        );
        let e = fails(&[cmd, other.to_str().unwrap(), flag, t]);
        assert!(
            e.contains(&format!("{}/trajectory.csv: robots A, B, D in the header", other.display()))
                && e.contains("has A, B, C"),
            "{e}"
        );
        let e = fails(&[cmd, bare.to_str().unwrap(), flag, t]);
        assert!(e.contains(&format!("{}/summary.json", bare.display())), "{e}");
        // An output path that cannot be written: its folder is a file.
        let blocked = outputs.join("file");
        std::fs::write(&blocked, "x").unwrap();
        let bad = blocked.join("out");
        let e = fails(&[cmd, good.to_str().unwrap(), flag, bad.to_str().unwrap()]);
        assert!(e.contains(&format!("cannot create {}", bad.display())), "{e}");
        std::fs::remove_file(&blocked).unwrap();
        only(&outputs, &[]);
    }
    // And a good run writes exactly its file.
    for (cmd, flag, target) in &targets {
        formation(&[cmd, good.to_str().unwrap(), flag, target.to_str().unwrap()]);
    }
    only(&outputs, &["page.html", "run.mcap"]);
}
