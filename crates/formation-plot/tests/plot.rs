//! The plotting crate: files written, their sizes and contents, degenerate data.

use std::path::Path;

use formation_plot::{lines, robot_color, workspace, LinePlot, Obstacle, Rgb, Series, WorkspacePlot};

/// Width and height from a PNG's signature and IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(b.len() > 24, "{} is too short", path.display());
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{} is no PNG", path.display());
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

fn svg(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// SVG colour string of an `Rgb`, as plotters writes it.
fn hex(c: Rgb) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// The `<polyline>` elements of an SVG: (stroke, number of points).
fn polylines(svg: &str) -> Vec<(String, usize)> {
    svg.lines()
        .filter(|l| l.starts_with("<polyline"))
        .map(|l| {
            let attr = |name: &str| {
                let key = format!(" {name}=\"");
                let i = l.find(&key).map(|i| i + key.len()).unwrap_or(l.len());
                l[i..].split('"').next().unwrap_or("").to_string()
            };
            (attr("stroke"), attr("points").split_whitespace().count())
        })
        .collect()
}

/// Three robots circling towards the origin.
fn robot_paths() -> Vec<Series> {
    (0..3)
        .map(|k| {
            let a0 = k as f64 * 2.1;
            Series {
                label: format!("robot {}", ["A", "B", "C"][k]),
                color: robot_color(k),
                points: (0..200)
                    .map(|i| {
                        let s = i as f64 / 199.0;
                        let (r, a) = (4.0 * (1.0 - 0.8 * s), a0 + 2.0 * s);
                        (r * a.cos(), r * a.sin())
                    })
                    .collect(),
            }
        })
        .collect()
}

fn quadratic(x: f64, y: f64) -> f64 {
    x * x + 2.0 * y * y
}

fn demo<'a>(
    paths: &'a [Series],
    obstacles: &'a [Obstacle],
    snaps: &'a [Vec<[f64; 2]>],
    contours: Option<&'a dyn Fn(f64, f64) -> f64>,
) -> WorkspacePlot<'a> {
    WorkspacePlot {
        title: "Quadratic well test",
        bounds: ([-5.0, 5.0], [-5.0, 5.0]),
        obstacles,
        workspace_disc: Some(([0.0, 0.0], 4.8)),
        target: Some([0.0, 0.0]),
        contours,
        paths,
        formation_snapshots: snaps,
        snapshot_edges: &[(0, 1), (1, 2), (2, 0)],
        x_label: "x [m]",
        y_label: "y [m]",
        ..WorkspacePlot::default()
    }
}

#[test]
fn workspace_writes_both_files_with_labels_paths_and_contours() {
    let dir = tempfile::tempdir().unwrap();
    let paths = robot_paths();
    let obstacles = [
        Obstacle::Disc { center: [2.0, -2.0], radius: 0.7 },
        Obstacle::Rect { center: [-2.5, 2.5], size: [1.0, 0.5] },
    ];
    let snaps: Vec<Vec<[f64; 2]>> = [0, 100, 199]
        .iter()
        .map(|&i| paths.iter().map(|p| [p.points[i].0, p.points[i].1]).collect())
        .collect();
    let f: &dyn Fn(f64, f64) -> f64 = &quadratic;

    let with = dir.path().join("with");
    workspace(&demo(&paths, &obstacles, &snaps, Some(f)), &with).unwrap();
    let (svg_path, png_path) = (with.with_extension("svg"), with.with_extension("png"));
    assert_eq!(png_size(&png_path), (900, 900));
    let text = svg(&svg_path);
    for s in ["Quadratic well test", "x [m]", "y [m]", "robot A", "robot B", "robot C", "target"] {
        assert!(text.contains(s), "the SVG lacks {s:?}");
    }
    let lines_with = polylines(&text);
    // One long polyline per robot in its colour (the legend's sample has two points).
    let expected = ["#009900", "#CC0000", "#0000CC"];
    for (k, want) in expected.iter().enumerate() {
        assert_eq!(&hex(robot_color(k)), want);
        let n = lines_with.iter().filter(|(c, n)| c == want && *n > 2).count();
        assert_eq!(n, 1, "paths stroked {want}: {n}");
    }

    // Contour lines: the same figure without the field has at least ten fewer lines, and the
    // extra ones are none of the robots' colours.
    let without = dir.path().join("without");
    workspace(&demo(&paths, &obstacles, &snaps, None), &without).unwrap();
    let lines_without = polylines(&svg(&without.with_extension("svg")));
    assert!(lines_with.len() >= lines_without.len() + 10, "{} vs {}", lines_with.len(), lines_without.len());
    let contour_strokes: Vec<&String> =
        lines_with.iter().map(|(c, _)| c).filter(|c| !lines_without.iter().any(|(d, _)| &d == c)).collect();
    assert!(contour_strokes.len() >= 10, "{contour_strokes:?}");
    assert!(contour_strokes.iter().all(|c| !expected.contains(&c.as_str())));
}

/// The PNG's pixels (8-bit RGB) and width.
fn png_pixels(path: &Path) -> (Vec<u8>, usize) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Rgb, png::BitDepth::Eight));
    buf.truncate(info.buffer_size());
    (buf, info.width as usize)
}

/// The PNG is its SVG rendered: each robot's path shows in its own colour, anti-aliased (pixels
/// between the colour and the white behind it), and the title's text is drawn with the
/// embedded font (resvg looks at no system font, so without it the title would be blank).
#[test]
fn the_png_draws_the_paths_and_the_text_of_the_svg() {
    let dir = tempfile::tempdir().unwrap();
    let paths = robot_paths();
    let stem = dir.path().join("fig");
    workspace(&demo(&paths, &[], &[], None), &stem).unwrap();
    let (px, w) = png_pixels(&stem.with_extension("png"));
    let at = |x: usize, y: usize| [px[3 * (y * w + x)], px[3 * (y * w + x) + 1], px[3 * (y * w + x) + 2]];
    let h = px.len() / 3 / w;
    let near = |p: [u8; 3], c: Rgb, tol: i32| {
        (i32::from(p[0]) - i32::from(c.0)).abs() <= tol
            && (i32::from(p[1]) - i32::from(c.1)).abs() <= tol
            && (i32::from(p[2]) - i32::from(c.2)).abs() <= tol
    };
    for k in 0..3 {
        let c = robot_color(k);
        let full =
            (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).filter(|&(x, y)| near(at(x, y), c, 8)).count();
        assert!(full > 300, "robot {k}: {full} pixels of its colour");
        // Edge pixels: the colour blended with white, halfway.
        let half = Rgb(c.0 / 2 + 128, c.1 / 2 + 128, c.2 / 2 + 128);
        let blended = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| near(at(x, y), half, 40))
            .count();
        assert!(blended > 100, "robot {k}: {blended} anti-aliased edge pixels");
    }
    // The title is centred in the top 40 px: dark glyph pixels there, and nothing else is.
    let ink =
        (0..40).flat_map(|y| (0..w).map(move |x| (x, y))).filter(|&(x, y)| at(x, y).iter().all(|&v| v < 90));
    let xs: Vec<usize> = ink.map(|(x, _)| x).collect();
    assert!(xs.len() > 300, "{} dark pixels in the title band", xs.len());
    let (lo, hi) = (*xs.iter().min().unwrap(), *xs.iter().max().unwrap());
    assert!(lo > w / 5 && hi < w - w / 5, "the title spans x = {lo}..{hi} of {w}");
}

/// `<polygon>` elements filled in `color` (plotters writes `fill="#RRGGBB"`).
fn polygons_filled(svg: &str, color: &str) -> usize {
    svg.lines().filter(|l| l.starts_with("<polygon") && l.contains(&format!("fill=\"{color}\""))).count()
}

#[test]
fn wheeled_robots_moving_obstacles_and_the_target_path_are_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let paths = robot_paths();
    let at = [0, 100, 199];
    let snaps: Vec<Vec<[f64; 2]>> =
        at.iter().map(|&i| paths.iter().map(|p| [p.points[i].0, p.points[i].1]).collect()).collect();
    // B is wheeled: a triangle at each snapshot instead of a dot; A and C stay dots.
    let headings: Vec<Vec<Option<f64>>> =
        at.iter().map(|&i| vec![None, Some(i as f64 / 50.0), None]).collect();
    let moving: Vec<Vec<Obstacle>> =
        (0..3).map(|k| vec![Obstacle::Disc { center: [3.0, -3.0 + 2.0 * k as f64], radius: 0.5 }]).collect();
    let track: Vec<(f64, f64)> = (0..50).map(|i| (-4.0 + 0.1 * i as f64, 0.05 * i as f64)).collect();
    let plot = WorkspacePlot {
        snapshot_headings: &headings,
        moving_obstacles: &moving,
        snapshot_times: &[0.0, 2.5, 5.0],
        target_path: &track,
        ..demo(&paths, &[], &snaps, None)
    };
    let stem = dir.path().join("moving");
    workspace(&plot, &stem).unwrap();
    let text = svg(&stem.with_extension("svg"));
    let red = hex(robot_color(1));
    assert_eq!(polygons_filled(&text, &red), 3, "one triangle per snapshot of B");
    for t in ["0.0 s", "2.5 s", "5.0 s", "target path"] {
        assert!(text.contains(t), "the SVG lacks {t:?}");
    }
    // The moving obstacle at three times, the later the darker.
    let fills: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("<polygon") && !l.contains(&red))
        .filter_map(|l| l.split("fill=\"").nth(1)?.split('"').next())
        .collect();
    assert!(fills.len() >= 3, "{fills:?}");
    let grey = |c: &str| u8::from_str_radix(&c[1..3], 16).unwrap();
    assert!(grey(fills[0]) > grey(fills[1]) && grey(fills[1]) > grey(fills[2]), "{fills:?}");
    // Without headings B is three dots again.
    let plain = dir.path().join("plain");
    workspace(&demo(&paths, &[], &snaps, None), &plain).unwrap();
    assert_eq!(polygons_filled(&svg(&plain.with_extension("svg")), &red), 0);
}

#[test]
fn workspace_stem_keeps_its_dots_and_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("fig.v2");
    workspace(&demo(&[], &[], &[], None), &stem).unwrap();
    assert!(dir.path().join("fig.v2.svg").is_file() && dir.path().join("fig.v2.png").is_file());

    let missing = dir.path().join("no/such/dir/fig");
    let err = format!("{:#}", workspace(&demo(&[], &[], &[], None), &missing).unwrap_err());
    assert!(err.contains("no/such/dir/fig.svg"), "{err}");
    let err = format!(
        "{:#}",
        lines(
            &LinePlot { title: "t", x_label: "x", y_label: "y", series: &[], log_x: false, log_y: false },
            &missing
        )
        .unwrap_err()
    );
    assert!(err.contains("no/such/dir/fig."), "{err}");
}

#[test]
fn log_line_plot_has_readable_ticks_and_names_empty_series() {
    let dir = tempfile::tempdir().unwrap();
    let decaying = Series {
        label: "formation error".into(),
        color: robot_color(0),
        // Starts at exactly 0, which a log axis cannot show.
        points: (0..500)
            .map(|i| (i as f64 * 0.01, if i == 0 { 0.0 } else { 1e-2 * (-(i as f64) / 18.0).exp() }))
            .collect(),
    };
    let negative =
        Series { label: "negative".into(), color: robot_color(1), points: vec![(0.0, -1.0), (1.0, 0.0)] };
    let stem = dir.path().join("err");
    lines(
        &LinePlot {
            title: "Formation error",
            x_label: "t [s]",
            y_label: "error [m]",
            series: &[decaying, negative],
            log_x: false,
            log_y: true,
        },
        &stem,
    )
    .unwrap();
    assert_eq!(png_size(&stem.with_extension("png")), (1000, 600));
    let text = svg(&stem.with_extension("svg"));
    for s in ["Formation error", "t [s]", "error [m]", "negative (no positive values)"] {
        assert!(text.contains(s), "the SVG lacks {s:?}");
    }
    // Tick labels like 1e-12 for the decades the data spans (about 1e-14 to 1e-2).
    let powers: Vec<i32> =
        text.lines().filter_map(|l| l.strip_prefix("1e")).filter_map(|e| e.parse().ok()).collect();
    assert!(powers.len() >= 3 && powers.iter().all(|p| (-15..=-1).contains(p)), "{powers:?}");
    let green = hex(robot_color(0));
    assert!(polylines(&text).iter().any(|(c, n)| *c == green && *n > 20));
}

#[test]
fn single_series_has_no_legend_and_linear_ticks() {
    let dir = tempfile::tempdir().unwrap();
    let s = Series { label: "only one".into(), color: robot_color(2), points: vec![(0.0, 0.0), (10.0, 5.0)] };
    let stem = dir.path().join("one");
    lines(
        &LinePlot {
            title: "One",
            x_label: "t [s]",
            y_label: "d [m]",
            series: &[s],
            log_x: false,
            log_y: false,
        },
        &stem,
    )
    .unwrap();
    let text = svg(&stem.with_extension("svg"));
    assert!(!text.contains("only one"), "a lone series needs no legend");
    assert!(text.contains(">\n4\n<") && text.contains(">\n8\n<"), "x ticks at round numbers");
}

fn nan_field(_: f64, _: f64) -> f64 {
    f64::NAN
}
fn flat_field(_: f64, _: f64) -> f64 {
    1.0
}
fn wild_field(x: f64, y: f64) -> f64 {
    if x > 0.0 {
        f64::INFINITY
    } else {
        (x * 1e200).exp() * y
    }
}

#[test]
fn degenerate_workspaces_do_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let weird_paths = vec![
        Series { label: "empty".into(), color: robot_color(0), points: vec![] },
        Series { label: "one point".into(), color: robot_color(1), points: vec![(1.0, 1.0)] },
        Series {
            label: "nan and huge".into(),
            color: robot_color(2),
            points: vec![
                (f64::NAN, 0.0),
                (0.0, 0.0),
                (f64::INFINITY, 1.0),
                (1e308, -1e308),
                (-f64::MAX, f64::MAX),
                (0.5, 0.5),
            ],
        },
        Series {
            label: "outside".into(),
            color: robot_color(3),
            points: vec![(100.0, 100.0), (200.0, 200.0)],
        },
    ];
    let obstacles = [
        Obstacle::Disc { center: [0.0, 0.0], radius: -1.0 },
        Obstacle::Disc { center: [f64::NAN, 0.0], radius: 1.0 },
        Obstacle::Disc { center: [0.0, 0.0], radius: 1e300 },
        Obstacle::Rect { center: [0.0, 0.0], size: [0.0, 1.0] },
        Obstacle::Rect { center: [1e300, 0.0], size: [1e300, 1e300] },
    ];
    let snaps = vec![vec![], vec![[0.0, 0.0]], vec![[f64::NAN, 1.0], [2.0, 2.0], [1e300, 0.0]]];
    let fields: [Option<&dyn Fn(f64, f64) -> f64>; 4] =
        [None, Some(&nan_field), Some(&flat_field), Some(&wild_field)];
    let bounds = [
        ([-5.0, 5.0], [-5.0, 5.0]),
        ([0.0, 0.0], [0.0, 0.0]),
        ([1.0, -1.0], [3.0, 3.0]),
        ([f64::NAN, 1.0], [f64::INFINITY, -f64::INFINITY]),
        ([-1e300, 1e300], [-1.0, 1.0]),
        ([0.0, 1e-12], [0.0, 1e12]),
        ([-f64::MAX, f64::MAX], [-f64::MAX, f64::MAX]),
        ([1e15, 1e15 + 1.0], [-1e-300, 1e-300]),
    ];
    for (n, b) in bounds.into_iter().enumerate() {
        // Every field with every kind of bounds would be slow in a debug build: rotate.
        let f = fields[n % 4];
        let plot = WorkspacePlot {
            title: "",
            bounds: b,
            obstacles: &obstacles,
            workspace_disc: Some(([0.0, 0.0], f64::NAN)),
            target: Some([f64::NAN, 1.0]),
            contours: f,
            paths: &weird_paths,
            formation_snapshots: &snaps,
            snapshot_edges: &[(0, 1), (1, 2), (5, 9)],
            x_label: "",
            y_label: "ÿ [µm] — ∅ 😀",
            snapshot_headings: &[vec![Some(f64::NAN), None], vec![Some(1.0); 9]],
            moving_obstacles: &[vec![Obstacle::Disc { center: [f64::NAN, 0.0], radius: 1.0 }]],
            snapshot_times: &[f64::INFINITY],
            target_path: &[(f64::NAN, 0.0), (1e300, -1e300)],
        };
        let stem = dir.path().join(format!("w{n}-{}", f.is_some()));
        workspace(&plot, &stem).unwrap_or_else(|e| panic!("{b:?}: {e:#}"));
        assert_eq!(png_size(&stem.with_extension("png")), (900, 900));
    }
}

#[test]
fn degenerate_line_plots_do_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let series = |pts: Vec<(f64, f64)>| Series { label: "s".into(), color: robot_color(4), points: pts };
    let cases: Vec<Vec<Series>> = vec![
        vec![],
        vec![series(vec![])],
        vec![series(vec![(1.0, 1.0)])],
        vec![series(vec![(1.0, 1.0), (1.0, 1.0), (1.0, 1.0)])],
        vec![series(vec![(0.0, 0.0), (0.0, 0.0)]), series(vec![(f64::NAN, f64::NAN)])],
        vec![series(vec![(-1e300, 1e300), (1e300, -1e300)])],
        vec![series(vec![(-f64::MAX, f64::MIN_POSITIVE), (f64::MAX, f64::MAX)])],
        vec![series(vec![(1e-300, 1e-300), (1e300, 1e300), (f64::INFINITY, 2.0)])],
        vec![series(vec![(1.0, 0.0), (2.0, -3.0)])],
        vec![series((0..100_000).map(|i| (i as f64, ((i * 7919) % 1000) as f64 * 1e-9 + 1e-10)).collect())],
        (0..60).map(|k| series(vec![(k as f64, 1.0 + k as f64), (k as f64 + 1.0, 2.0)])).collect(),
        vec![
            Series {
                label: "long ".repeat(100),
                color: robot_color(5),
                points: vec![(0.0, 1.0), (1.0, 2.0)],
            },
            series(vec![]),
        ],
    ];
    for (n, s) in cases.iter().enumerate() {
        // All four kinds of axes for each case would be slow in a debug build: rotate.
        let logs = [(false, false), (true, false), (false, true), (true, true)];
        for (log_x, log_y) in [logs[n % 4], logs[(n + 3) % 4]] {
            let stem = dir.path().join(format!("l{n}-{log_x}-{log_y}"));
            lines(
                &LinePlot {
                    title: "Degenerate",
                    x_label: "x [1]",
                    y_label: "y [1]",
                    series: s,
                    log_x,
                    log_y,
                },
                &stem,
            )
            .unwrap_or_else(|e| panic!("case {n} log {log_x}/{log_y}: {e:#}"));
            assert_eq!(png_size(&stem.with_extension("png")), (1000, 600));
        }
    }
}
