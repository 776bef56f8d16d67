//! The designer page of `formation field --html` in a real browser: Debian's chromium, headless,
//! without network. The page's test hook (`?kappa=K` moves the κ slider through its input
//! event, `?drag=x1,y1,x2,y2` drags on the canvas with pointer events, `?export=1` clicks the
//! export button) drives it as a user would; `--dump-dom` returns the page after that and
//! `--screenshot` what it shows (tests/common: the browser).

mod common;

use std::time::Duration;

use common::{decode, pre, run_chromium, WINDOW};

use formation::field_cmd::{designer, navigation_term};
use formation_core::field::{critical_points, CriticalKind, CriticalOptions};
use formation_core::Vec2;
use formation_scenario::Scenario;

/// The case 3 obstacles in a workspace of radius 6, target (3.6, 3.6): a spurious minimum near
/// (−4.1, 3.0) at κ = 2.6 that is gone at κ = 3.6 (thesis Fig. 4-5's behaviour).
const SCENARIO: &str = r#"
[scenario]
name = "case3-small"
method = "free"

[time]
dt = 0.001
t_final = 10.0

[target]
position = [3.6, 3.6]

[[field.terms]]
kind = "navigation"
kappa = 3.6
workspace = { center = [0.0, 0.0], radius = 6.0 }
obstacles = [
  { center = [-3.0, -1.0], radius = 0.5 },
  { center = [0.0, 1.0], radius = 0.5 },
  { center = [0.0, 3.0], radius = 0.5 },
  { center = [0.0, 4.1], radius = 0.5 },
]

[drive]
mode = "unit"
k_f = 10.0

[[robots]]
name = "A"
position = [-2.0, 4.0]
damping = 5.0
"#;

const LIMIT: Duration = Duration::from_secs(120);

struct Page {
    dir: tempfile::TempDir,
    url: String,
    scenario: Scenario,
}

/// Writes the scenario and its designer page (as `formation field --html` does).
fn page() -> Page {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("case3-small.toml");
    std::fs::write(&path, SCENARIO).unwrap();
    let scenario = Scenario::load(&path).expect("scenario");
    let nf = navigation_term(&scenario).expect("navigation term").clone();
    let html = designer::page(&designer::World::new(&scenario, &nf)).expect("page");
    for forbidden in ["http:", "https:", "src=", "@import", "<link href"] {
        assert!(!html.contains(forbidden), "the page must be self-contained, found {forbidden:?}");
    }
    let file = dir.path().join("designer.html");
    std::fs::write(&file, html).unwrap();
    Page { url: format!("file://{}", file.display()), dir, scenario }
}

fn dump(p: &Page, query: &str, profile: &str) -> String {
    run_chromium(
        &p.dir.path().join(profile),
        &format!("{}?{query}", p.url),
        &["--dump-dom".to_string()],
        LIMIT,
    )
}

/// Loads exported TOML as `formation run` would.
fn load_export(p: &Page, toml: &str, name: &str) -> Scenario {
    let file = p.dir.path().join(name);
    std::fs::write(&file, toml).unwrap();
    Scenario::load(&file).unwrap_or_else(|e| panic!("the exported scenario does not validate: {e}\n{toml}"))
}

#[test]
fn slider_moves_kappa_and_the_export_validates() {
    let p = page();
    let dom = dump(&p, "kappa=2.6&export=1", "profile-a");
    let toml = pre(&dom, "toml");
    let sc = load_export(&p, &toml, "designed-2.6.toml");
    let nf = navigation_term(&sc).expect("navigation term");
    assert_eq!(nf.kappa(), 2.6, "the slider's κ is exported:\n{toml}");
    let original = navigation_term(&p.scenario).unwrap();
    assert_eq!(nf.obstacles(), original.obstacles());
    assert_eq!(nf.target(), original.target());
    assert_eq!(sc.names, vec!["A".to_string()]);
    assert_eq!(sc.init[0].position, Vec2::new(-2.0, 4.0));
    assert_eq!(sc.problem.robots[0].damping, 5.0);

    // The page's critical points are formation-core's.
    let page_points: serde_json::Value = serde_json::from_str(&pre(&dom, "critical-json")).expect("JSON");
    assert_eq!(page_points["kappa"], 2.6);
    let ours = critical_points(nf, &CriticalOptions::default());
    let theirs = page_points["points"].as_array().expect("points");
    assert_eq!(theirs.len(), ours.len(), "{theirs:?}\nvs\n{ours:#?}");
    for q in &ours {
        let kind = match q.kind {
            CriticalKind::Minimum => "minimum",
            CriticalKind::Saddle => "saddle",
            CriticalKind::Maximum => "maximum",
            CriticalKind::Degenerate => "degenerate",
        };
        let close = theirs.iter().any(|t| {
            let (x, y) = (t["x"].as_f64().unwrap(), t["y"].as_f64().unwrap());
            (x - q.position.x).hypot(y - q.position.y) < 1e-6 && t["kind"] == kind
        });
        assert!(close, "{q:?} not on the page: {theirs:?}");
    }
    assert_eq!(ours.iter().filter(|q| q.is_spurious_minimum()).count(), 1);
    assert!(dom.contains("not a navigation function at κ = 2.6: 1 spurious minimum"), "verdict");

    // At κ = 3.6 the page sees no spurious minimum.
    let dom = dump(&p, "kappa=3.6", "profile-b");
    let v: serde_json::Value = serde_json::from_str(&pre(&dom, "critical-json")).unwrap();
    let spurious = v["points"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["kind"] == "minimum" && t["isTarget"] == false)
        .count();
    assert_eq!(spurious, 0, "{v}");
    assert!(dom.contains("κ = 3.6: the target is the only minimum"), "verdict");
}

#[test]
fn dragging_an_obstacle_moves_it_in_the_export() {
    let p = page();
    let dom = dump(&p, "drag=-3,-1,-3.5,-1.8&kappa=3&export=1", "profile-c");
    let sc = load_export(&p, &pre(&dom, "toml"), "designed-drag.toml");
    let nf = navigation_term(&sc).unwrap();
    let (c, r) = nf.obstacles()[0];
    assert!((c - Vec2::new(-3.5, -1.8)).norm() < 0.01, "obstacle 0 at {c:?}");
    assert_eq!(r, 0.5);
    assert_eq!(nf.kappa(), 3.0);
    // An invalid world is not exported: drag obstacle 2 onto obstacle 3.
    let dom = dump(&p, "drag=0,3,0,3.9&export=1", "profile-d");
    let toml = pre(&dom, "toml");
    assert!(toml.starts_with("# cannot export"), "{toml}");
    assert!(toml.contains("obstacles 2 and 3 overlap: (4.11)"), "{toml}");
}

#[test]
fn screenshot_shows_the_field_and_the_spurious_minimum() {
    let p = page();
    let shoot = |query: &str, name: &str| {
        let png = p.dir.path().join(name);
        run_chromium(
            &p.dir.path().join(format!("profile-{name}")),
            &format!("{}?{query}", p.url),
            &[format!("--screenshot={}", png.display())],
            LIMIT,
        );
        decode(&png)
    };
    let (w, h, px) = shoot("kappa=2.6", "shot-2.6.png");
    assert_eq!((w, h), WINDOW);
    let distinct: std::collections::HashSet<[u8; 4]> = px.iter().copied().collect();
    assert!(distinct.len() > 500, "the screenshot looks blank: {} colours", distinct.len());
    // The spurious minimum's marker is filled #dc0000; nothing else on the page is.
    let marker = |px: &[[u8; 4]]| px.iter().filter(|c| c[..3] == [0xdc, 0, 0]).count();
    assert!(marker(&px) > 50, "no spurious-minimum marker at κ = 2.6 ({} px)", marker(&px));
    let (_, _, px) = shoot("kappa=3.6", "shot-3.6.png");
    assert_eq!(marker(&px), 0, "a spurious-minimum marker at κ = 3.6");
}
