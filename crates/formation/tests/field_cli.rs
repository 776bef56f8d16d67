//! `formation field` and `formation kappa` end to end: what they print, the files they write,
//! their exit statuses.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs").join(name)
}

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_formation"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the formation binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{} is no PNG", path.display());
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

/// The case 3 obstacles in a workspace of radius 6, target (3.6, 3.6).
fn small_world(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(config("ch5-case3.toml"))
        .unwrap()
        .replace("position = [15.0, 15.0]", "position = [3.6, 3.6]")
        .replace("radius = 25.0", "radius = 6.0");
    let path = dir.join("small.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn field_prints_the_critical_points_and_writes_the_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plots");
    let o = run_in(
        dir.path(),
        &["field", config("ch5-case3.toml").to_str().unwrap(), "--out", out.to_str().unwrap()],
    );
    let stdout = text(&o.stdout);
    assert!(o.status.success(), "{}{stdout}", text(&o.stderr));
    assert!(stdout.contains("minimum (target)"), "{stdout}");
    assert!(stdout.contains("= 1 − M: the list is complete"), "{stdout}");
    assert!(
        stdout.contains("κ = 3.6: the target is the only minimum (4 saddles): a navigation function"),
        "{stdout}"
    );
    assert_eq!(stdout.matches("  saddle").count(), 4, "{stdout}");
    assert_eq!(png_size(&out.join("field.png")), (900, 900));
    assert_eq!(png_size(&out.join("surface.png")), (900, 760));
    let svg = std::fs::read_to_string(out.join("field.svg")).unwrap();
    assert!(svg.contains("saddle") && svg.contains("target (minimum)"), "legend in the SVG");
}

#[test]
fn field_finds_the_spurious_minimum_of_a_small_workspace() {
    let dir = tempfile::tempdir().unwrap();
    let world = small_world(dir.path());
    let out = dir.path().join("plots");
    let o = run_in(
        dir.path(),
        &["field", world.to_str().unwrap(), "--kappa", "2.6", "--out", out.to_str().unwrap()],
    );
    let stdout = text(&o.stdout);
    assert!(o.status.success(), "{}{stdout}", text(&o.stderr));
    assert!(stdout.contains("SPURIOUS MINIMUM"), "{stdout}");
    assert!(
        stdout.contains("NOT a navigation function: 1 spurious minimum at (-4.1077, 3.0033)"),
        "{stdout}"
    );
    let svg = std::fs::read_to_string(out.join("field.svg")).unwrap();
    assert!(svg.contains("spurious minimum"), "legend in the SVG");
}

#[test]
fn field_html_writes_only_the_designer() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &["field", config("ch5-case3.toml").to_str().unwrap(), "--html", "page/designer.html"],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let page = std::fs::read_to_string(dir.path().join("page/designer.html")).unwrap();
    assert!(page.contains("const WORLD = {\"name\":\"ch5-case3\""), "the world is injected");
    assert!(!dir.path().join("runs").exists(), "no plots without --out");
}

#[test]
fn kappa_scans_and_reports_the_smallest_kappa() {
    let dir = tempfile::tempdir().unwrap();
    let world = small_world(dir.path());
    let o = run_in(
        dir.path(),
        &[
            "kappa",
            world.to_str().unwrap(),
            "--from",
            "2.5",
            "--to",
            "3.6",
            "--step",
            "0.1",
            "--csv",
            "k.csv",
        ],
    );
    let stdout = text(&o.stdout);
    assert!(o.status.success(), "{}{stdout}", text(&o.stderr));
    assert!(
        stdout.contains("smallest κ in [2.5, 3.6] (step 0.1) whose only minimum is the target: 3.2"),
        "{stdout}"
    );
    assert!(stdout.contains("SPURIOUS MINIMUM"), "the full listing shows every point: {stdout}");
    let csv = std::fs::read_to_string(dir.path().join("k.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("kappa,x,y,phi,lambda1,lambda2,kind,is_target"));
    // 12 values of κ, 5 to 7 points each.
    let rows = lines.count();
    assert!((12 * 5..=12 * 7).contains(&rows), "{rows} rows");
    let brief =
        run_in(dir.path(), &["kappa", world.to_str().unwrap(), "--from", "3", "--to", "3.3", "--brief"]);
    assert!(!text(&brief.stdout).contains("lambda1"), "--brief lists no points");
}

#[test]
fn field_without_a_navigation_function_is_refused_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["field", config("ch7-case1.toml").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let stderr = text(&o.stderr);
    assert!(stderr.contains("field.terms") && stderr.contains("no navigation-function term"), "{stderr}");
    assert!(stderr.contains("fix:"), "{stderr}");
    let o = run_in(dir.path(), &["kappa", config("ch7-case1.toml").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn invalid_worlds_and_options_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let bad = std::fs::read_to_string(config("ch5-case3.toml"))
        .unwrap()
        .replace("{ center = [0.0, 4.1], radius = 0.5 }", "{ center = [0.0, 3.9], radius = 0.5 }")
        .replace("{ center = [-3.0, -1.0], radius = 0.5 }", "{ center = [-24.8, -1.0], radius = 0.5 }");
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, bad).unwrap();
    let o = run_in(dir.path(), &["field", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let stderr = text(&o.stderr);
    // Every violation, each on its own field.
    assert!(stderr.contains("field.terms[0].obstacles[0]") && stderr.contains("(4.10)"), "{stderr}");
    assert!(stderr.contains("obstacles 2 and 3 overlap") && stderr.contains("(4.11)"), "{stderr}");
    let o = run_in(dir.path(), &["field", config("ch5-case3.toml").to_str().unwrap(), "--kappa", "-1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("--kappa -1"), "{}", text(&o.stderr));
    let o = run_in(dir.path(), &["kappa", config("ch5-case3.toml").to_str().unwrap(), "--from", "0"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("0 < from"), "{}", text(&o.stderr));
}
