//! The MCAP recording of a run (`formation export --mcap`, `run --mcap`, `launch --mcap`), with
//! Foxglove's published schemas so that Foxglove, Lichtblick and Rerun open it as it is.
//!
//! Written with the `mcap` crate (not the `foxglove` SDK: measured here, a clean release build
//! of a minimal writer took 35 s and 25 crates with `mcap`, 71 s and 51 crates with `foxglove`
//! without default features, 0.58 MB against 0.74 MB stripped; and the SDK logs through a
//! process-wide context of channels and sinks). The messages are protobuf, encoded by
//! [`super::protobuf`]; their schemas are the published `FileDescriptorSet`s, vendored byte for
//! byte in `replay/foxglove/` (source and licence there). Protobuf rather than JSON because
//! Rerun converts Foxglove schemas in protobuf only.
//!
//! Log time is simulated time in nanoseconds from the run's start. Channels:
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/robots` | `foxglove.PosesInFrame` | every robot's pose in frame `world`, in scenario order, every row |
//! | `/tf` | `foxglove.FrameTransforms` | `world` → `<robot name>` per robot, every row |
//! | `/metrics` | `formation.Metrics` | formation error (7.4), ‖C(q, t)‖, rcond (NaN if none), every row |
//! | `/formation` | `foxglove.SceneUpdate` | entity `formation`: the edges, coloured by length error |
//! | `/world` | `foxglove.SceneUpdate` | entities `obstacles`, `target`, `workspace`, at every change |
//! | `/events` | `foxglove.Log` | the failure of a failed run, at its time |
//!
//! `/formation` is drawn at most [`SCENE_UPDATES`] times over the run (every k-th row); the
//! data channels carry every row. Attachments: the scenario file and `summary.json`; metadata
//! `formation`: scenario, method, status, steps, dt, and the failure.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;

use anyhow::{Context, Result};
use formation_core::time::Instant;
use formation_core::Vec2;

use super::protobuf::{color, metrics_descriptor_set, nanos, pose, timestamp, vec3, Msg};
use super::{world, RunData, Shape};

/// Most `/formation` scene updates in one recording.
pub const SCENE_UPDATES: usize = 2000;

const FRAME: &str = "world";

/// The published schemas: name and `FileDescriptorSet`.
const POSES_IN_FRAME: (&str, &[u8]) = ("foxglove.PosesInFrame", include_bytes!("foxglove/PosesInFrame.bin"));
const FRAME_TRANSFORMS: (&str, &[u8]) =
    ("foxglove.FrameTransforms", include_bytes!("foxglove/FrameTransforms.bin"));
const SCENE_UPDATE: (&str, &[u8]) = ("foxglove.SceneUpdate", include_bytes!("foxglove/SceneUpdate.bin"));
const LOG: (&str, &[u8]) = ("foxglove.Log", include_bytes!("foxglove/Log.bin"));

/// Edge colour from its relative length error, as on the replay page: green at 1e-12, yellow,
/// red at 1e-1 and beyond (log scale).
fn edge_color(rel: f64) -> Msg {
    let u = if rel > 0.0 { ((rel.log10() + 12.0) / 11.0).clamp(0.0, 1.0) } else { 0.0 };
    const STOPS: [[f64; 3]; 3] = [[26.0, 152.0, 80.0], [254.0, 224.0, 139.0], [215.0, 48.0, 39.0]];
    let p = 2.0 * u;
    let i = (p.floor() as usize).min(1);
    let f = p - i as f64;
    let c: Vec<f64> = (0..3).map(|k| (STOPS[i][k] + f * (STOPS[i + 1][k] - STOPS[i][k])) / 255.0).collect();
    color(c[0], c[1], c[2], 1.0)
}

/// One channel per topic, each with its schema.
struct Channels {
    robots: u16,
    tf: u16,
    metrics: u16,
    formation: u16,
    world: u16,
    events: u16,
}

fn channel<W: Write + Seek>(
    w: &mut ::mcap::Writer<W>,
    topic: &str,
    (name, encoding, data): (&str, &str, &[u8]),
) -> Result<u16> {
    let schema = w.add_schema(name, encoding, data)?;
    Ok(w.add_channel(schema, topic, "protobuf", &BTreeMap::new())?)
}

/// A SceneEntity with `id` at time `t` carrying primitives added by `f`.
fn entity(t: f64, id: &str, f: impl FnOnce(&mut Msg)) -> Msg {
    let mut e = Msg::default();
    e.message(1, &timestamp(t)).string(2, FRAME).string(3, id);
    f(&mut e);
    e
}

/// `foxglove.SceneUpdate` of `entities`.
fn scene(entities: &[Msg]) -> Msg {
    let mut m = Msg::default();
    for e in entities {
        m.message(2, e);
    }
    m
}

/// The world's entities at keyframe time `t`.
fn world_entities(t: f64, w: &super::WorldState, disc: Option<([f64; 2], f64)>) -> Vec<Msg> {
    let grey = color(0.6, 0.6, 0.6, 1.0);
    let obstacles = entity(t, "obstacles", |e| {
        for o in &w.obstacles {
            match *o {
                Shape::Disc { center, radius } => e.with(10, |c| {
                    c.message(1, &pose(center[0], center[1], 0.0))
                        .message(2, &vec3(2.0 * radius, 2.0 * radius, 0.2))
                        .double(3, 1.0)
                        .double(4, 1.0)
                        .message(5, &grey);
                }),
                Shape::Rect { center, size } => e.with(8, |c| {
                    c.message(1, &pose(center[0], center[1], 0.0))
                        .message(2, &vec3(size[0], size[1], 0.2))
                        .message(3, &grey);
                }),
            };
        }
    });
    let target = entity(t, "target", |e| {
        e.with(9, |s| {
            s.message(1, &pose(w.target[0], w.target[1], 0.0))
                .message(2, &vec3(0.3, 0.3, 0.3))
                .message(3, &color(1.0, 0.84, 0.0, 1.0));
        });
    });
    let mut out = vec![obstacles, target];
    if let Some((c, r)) = disc {
        out.push(entity(t, "workspace", |e| {
            e.with(11, |l| {
                l.uint(1, 1) // LINE_LOOP
                    .message(2, &pose(0.0, 0.0, 0.0))
                    .double(3, 0.05);
                for k in 0..180 {
                    let a = std::f64::consts::TAU * f64::from(k) / 180.0;
                    l.message(5, &vec3(c[0] + r * a.cos(), c[1] + r * a.sin(), 0.0));
                }
                l.message(6, &color(0.0, 0.0, 0.0, 1.0));
            });
        }));
    }
    out
}

/// Writes the recording of `run` to `out`.
pub fn write<W: Write + Seek>(run: &RunData, out: W) -> Result<()> {
    let (sc, tr, summary) = (&run.scenario, &run.trajectory, &run.summary);
    let mut w = ::mcap::WriteOptions::new()
        .compression(None)
        .profile("")
        .library(concat!("formation ", env!("CARGO_PKG_VERSION"), " (mcap crate)"))
        .create(out)?;
    let pb = |(name, data): (&'static str, &'static [u8])| (name, "protobuf", data);
    let metrics_schema = metrics_descriptor_set();
    let ch = Channels {
        robots: channel(&mut w, "/robots", pb(POSES_IN_FRAME))?,
        tf: channel(&mut w, "/tf", pb(FRAME_TRANSFORMS))?,
        metrics: channel(&mut w, "/metrics", ("formation.Metrics", "protobuf", &metrics_schema))?,
        formation: channel(&mut w, "/formation", pb(SCENE_UPDATE))?,
        world: channel(&mut w, "/world", pb(SCENE_UPDATE))?,
        events: channel(&mut w, "/events", pb(LOG))?,
    };
    let mut seq = [0u32; 6];
    let mut put = |w: &mut ::mcap::Writer<W>, channel: u16, t: f64, m: &Msg| -> Result<()> {
        let s = &mut seq[usize::from(channel) % 6];
        *s += 1;
        let time = nanos(t);
        let header = ::mcap::records::MessageHeader {
            channel_id: channel,
            sequence: *s,
            log_time: time,
            publish_time: time,
        };
        Ok(w.write_to_known_channel(&header, &m.0)?)
    };

    let (_, disc) = crate::figures::obstacles(sc);
    let mut keyframes = world::keyframes(sc, &tr.t).into_iter().peekable();
    let formation = &sc.problem.formation;
    let n = tr.names.len();
    let rows = tr.t.len();
    let scene_every = rows.div_ceil(SCENE_UPDATES).max(1);
    let mut q = vec![Vec2::zeros(); n];
    let mut c = vec![0.0; formation.len()];
    let failure = run.failure_time();
    let mut failure_logged = false;
    for row in 0..rows {
        let t = tr.t[row];
        let heading = |r: usize| tr.heading.get(r).map_or(f64::NAN, |h| h[row]);
        for (r, p) in tr.pos.iter().enumerate() {
            q[r] = Vec2::new(p[row][0], p[row][1]);
        }
        while keyframes.peek().is_some_and(|k| k.t <= t) {
            let k = keyframes.next().expect("peeked");
            put(&mut w, ch.world, t, &scene(&world_entities(t, &k.world, disc)))?;
        }
        let mut poses = Msg::default();
        poses.message(1, &timestamp(t)).string(2, FRAME);
        let mut tf = Msg::default();
        for (r, p) in q.iter().enumerate() {
            poses.message(3, &pose(p.x, p.y, heading(r)));
            tf.with(1, |f| {
                f.message(1, &timestamp(t))
                    .string(2, FRAME)
                    .string(3, &tr.names[r])
                    .message(4, &vec3(p.x, p.y, 0.0))
                    .message(5, &super::protobuf::yaw(if heading(r).is_finite() { heading(r) } else { 0.0 }));
            });
        }
        put(&mut w, ch.robots, t, &poses)?;
        put(&mut w, ch.tf, t, &tf)?;
        let at = Instant::at(t);
        formation.residuals(&q, at, &mut c);
        let residual = c.iter().fold(0.0, |acc, c| acc + c * c).sqrt();
        let mut m = Msg::default();
        m.message(1, &timestamp(t))
            .double(2, tr.formation_error[row])
            .double(3, residual)
            .double(4, tr.rcond[row].unwrap_or(f64::NAN));
        put(&mut w, ch.metrics, t, &m)?;
        if !formation.is_empty() && (row % scene_every == 0 || row + 1 == rows) {
            let lines = entity(t, "formation", |e| {
                e.with(11, |l| {
                    l.uint(1, 2) // LINE_LIST
                        .message(2, &pose(0.0, 0.0, 0.0))
                        .double(3, 0.04);
                    let mut colors = Vec::with_capacity(2 * formation.len());
                    for edge in formation.edges() {
                        let want = edge.length.eval(at).c;
                        let rel = ((q[edge.i] - q[edge.j]).norm() - want).abs() / want;
                        l.message(5, &vec3(q[edge.i].x, q[edge.i].y, 0.0))
                            .message(5, &vec3(q[edge.j].x, q[edge.j].y, 0.0));
                        let col = edge_color(rel);
                        colors.push(col.clone());
                        colors.push(col);
                    }
                    l.message(6, &color(0.0, 0.0, 0.0, 1.0));
                    for col in &colors {
                        l.message(7, col);
                    }
                });
            });
            put(&mut w, ch.formation, t, &scene(&[lines]))?;
        }
        if let Some(tf_) = failure.filter(|&f| !failure_logged && (t >= f || row + 1 == rows)) {
            failure_logged = true;
            let message =
                summary.error.as_ref().map_or_else(|| "the run stopped".to_string(), |e| e.message.clone());
            let mut log = Msg::default();
            log.message(1, &timestamp(tf_)).uint(2, 4).string(3, &message).string(4, "formation");
            put(&mut w, ch.events, tf_.max(t), &log)?;
        }
    }

    let scenario_bytes =
        std::fs::read(&sc.path).with_context(|| format!("cannot read {}", sc.path.display()))?;
    let summary_bytes = std::fs::read(run.dir.join("summary.json"))
        .with_context(|| format!("cannot read {}", run.dir.join("summary.json").display()))?;
    for (name, media, data) in [
        (
            sc.path.file_name().map_or("scenario.toml".into(), |f| f.to_string_lossy().into_owned()),
            "application/toml",
            scenario_bytes,
        ),
        ("summary.json".to_string(), "application/json", summary_bytes),
    ] {
        w.attach(&::mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name,
            media_type: media.into(),
            data: Cow::Owned(data),
        })?;
    }
    let mut meta = BTreeMap::new();
    meta.insert("scenario".to_string(), sc.name().to_string());
    meta.insert("method".to_string(), summary.method.name().to_string());
    meta.insert("status".to_string(), format!("{:?}", summary.status).to_lowercase());
    meta.insert("steps".to_string(), summary.steps.to_string());
    meta.insert("dt".to_string(), summary.dt.to_string());
    meta.insert("robots".to_string(), tr.names.join(","));
    if let Some(e) = &summary.error {
        meta.insert("failure".to_string(), e.message.clone());
    }
    w.write_metadata(&::mcap::records::Metadata { name: "formation".into(), metadata: meta })?;
    w.finish()?;
    Ok(())
}

/// `formation export --mcap FILE`: writes the recording of the run in `dir` (atomically).
pub fn export(dir: &Path, scenario: Option<&Path>, file: &Path) -> Result<()> {
    let run = RunData::load(dir, scenario)?;
    super::write_atomically(file, |out| {
        write(&run, out).with_context(|| format!("cannot write {}", file.display()))
    })
}
