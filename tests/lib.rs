//! Helpers shared by the end-to-end tests.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use formation_core::method::MethodKind;
use formation_core::sim::{Outcome, Simulation};
use formation_scenario::{Form, Scenario};

/// Repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_path_buf()
}

/// A file under `configs/`.
pub fn config(name: &str) -> PathBuf {
    repo().join("configs").join(name)
}

/// Loads `configs/<name>`.
pub fn scenario(name: &str) -> Scenario {
    Scenario::load(&config(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs a scenario in one process (split form) without writing anything.
pub fn simulate(sc: &Scenario, kind: MethodKind) -> Outcome {
    let method = sc.build_method(kind, Form::Split).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(sc.problem.clone(), method, &sc.init, sc.sim).expect("valid run");
    sim.run(|_| {})
}

/// The built `formation` binary next to this test executable (`target/<profile>/formation`;
/// `cargo test --workspace` builds it).
pub fn formation_bin() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>/deps");
    let bin = dir.join("formation");
    assert!(bin.exists(), "{} is missing: build it first (cargo build --workspace)", bin.display());
    bin
}

/// The tests of one file start whole runs and time how fast failures propagate: one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Holds the file's lock for the rest of a test (a panicked test does not poison it).
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

/// Starts `formation <args>` under `taskset -c 0,1`.
pub fn start(args: &[&str]) -> Child {
    Command::new("taskset")
        .arg("-c")
        .arg("0,1")
        .arg(formation_bin())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("taskset and the formation binary run")
}

/// Waits for `child` at most `limit`; kills it (and fails) beyond.
pub fn finish(mut child: Child, limit: Duration) -> (ExitStatus, String, String) {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().expect("wait") {
            let out = child.wait_with_output().expect("output");
            return (
                s,
                String::from_utf8_lossy(&out.stdout).into(),
                String::from_utf8_lossy(&out.stderr).into(),
            );
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("process did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Runs `formation <args>` to its end, at most `limit`.
pub fn run_to(args: &[&str], limit: Duration) -> (ExitStatus, String, String) {
    finish(start(args), limit)
}

/// The data rows of a trajectory CSV (empty cells are NaN).
pub fn csv_rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap_or(f64::NAN)).collect())
        .collect()
}

/// The run folder's summary.json, untyped.
pub fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json"))
        .expect("json")
}

/// Largest position difference between two trajectories (every robot, every step), asserting
/// they have the same steps.
pub fn max_position_difference(a: &Path, b: &Path, robots: usize) -> f64 {
    let (ra, rb) = (csv_rows(a), csv_rows(b));
    assert_eq!(ra.len(), rb.len(), "{} and {} have different lengths", a.display(), b.display());
    let mut worst = 0.0_f64;
    for (x, y) in ra.iter().zip(&rb) {
        assert_eq!(x[0], y[0], "times differ");
        for r in 0..robots {
            for c in [1 + 4 * r, 2 + 4 * r] {
                worst = worst.max((x[c] - y[c]).abs());
            }
        }
    }
    worst
}

/// Files of the run in /dev/shm and /tmp/iceoryx2 (iceoryx2 prefixes them with the run id).
pub fn leftovers(run: &str) -> Vec<PathBuf> {
    let needle = format!("iox2_fm_{run}.");
    let mut found = Vec::new();
    let mut stack = vec![PathBuf::from("/dev/shm"), PathBuf::from("/tmp/iceoryx2")];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if e.file_name().to_string_lossy().starts_with(&needle) {
                found.push(p);
            }
        }
    }
    found
}

/// Waits until `out`'s trajectory has `rows` rows (the run is going, every process joined):
/// tests act then rather than after a fixed sleep, which a quiet machine can outlast (its long
/// scenarios end in about a second).
pub fn wait_rows(out: &Path, rows: usize, limit: Duration) {
    let t0 = Instant::now();
    while std::fs::read_to_string(out.join("trajectory.csv")).map_or(0, |t| t.lines().count()) < rows + 1 {
        assert!(t0.elapsed() < limit, "no {rows} rows in {} after {limit:?}", out.display());
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Processes whose command line mentions `needle`.
pub fn processes_with(needle: &str) -> Vec<u32> {
    let mut pids = Vec::new();
    for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
        if let Ok(cmd) = std::fs::read(e.path().join("cmdline")) {
            if String::from_utf8_lossy(&cmd).contains(needle) && pid != std::process::id() {
                pids.push(pid);
            }
        }
    }
    pids
}

/// A run id unique to this test process and moment.
pub fn unique(tag: &str) -> String {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().subsec_nanos();
    format!("t{tag}-{}-{nanos:x}", std::process::id())
}

/// A copy of a config with `t_final` changed (so that a run lasts long enough to be killed).
pub fn long_scenario(dir: &Path, name: &str, t_final: f64) -> PathBuf {
    let text = std::fs::read_to_string(config(name)).unwrap();
    let start = text.find("t_final = ").unwrap();
    let end = start + text[start..].find('\n').unwrap();
    let text = format!("{}t_final = {t_final}{}", &text[..start], &text[end..]);
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// PEM files of a test PKI: a CA, a certificate and key it signed (valid for the IP addresses
/// given), and a rogue certificate and key signed by another CA.
pub struct Certs {
    /// The team's CA.
    pub ca: PathBuf,
    /// The team's certificate (every process uses it).
    pub cert: PathBuf,
    /// Its key.
    pub key: PathBuf,
    /// A certificate from another CA.
    pub rogue_cert: PathBuf,
    /// Its key.
    pub rogue_key: PathBuf,
}

fn openssl(dir: &Path, args: &[&str]) {
    let out = Command::new("openssl").args(args).current_dir(dir).output().expect("the openssl command runs");
    assert!(out.status.success(), "openssl {args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

/// Makes a [`Certs`] in `dir` with the `openssl` command (EC P-256 keys, 2 days).
pub fn make_certs(dir: &Path, ips: &[&str]) -> Certs {
    let san: Vec<String> = ips.iter().map(|ip| format!("IP:{ip}")).collect();
    std::fs::write(
        dir.join("leaf.ext"),
        format!(
            "subjectAltName={}\nextendedKeyUsage=serverAuth,clientAuth\nbasicConstraints=CA:FALSE\n",
            san.join(",")
        ),
    )
    .expect("write leaf.ext");
    let ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"];
    for ca in ["ca", "rogue-ca"] {
        let mut a = vec!["req", "-x509"];
        a.extend(ec);
        let (key, pem, subj) = (format!("{ca}.key"), format!("{ca}.pem"), format!("/CN=formation test {ca}"));
        a.extend(["-keyout", &key, "-out", &pem, "-days", "2", "-subj", &subj]);
        openssl(dir, &a);
    }
    for (leaf, ca) in [("team", "ca"), ("rogue", "rogue-ca")] {
        let (key, csr, pem, subj) =
            (format!("{leaf}.key"), format!("{leaf}.csr"), format!("{leaf}.pem"), format!("/CN={leaf}"));
        let mut a = vec!["req"];
        a.extend(ec);
        a.extend(["-keyout", &key, "-out", &csr, "-subj", &subj]);
        openssl(dir, &a);
        let (ca_pem, ca_key) = (format!("{ca}.pem"), format!("{ca}.key"));
        openssl(
            dir,
            &[
                "x509",
                "-req",
                "-in",
                &csr,
                "-CA",
                &ca_pem,
                "-CAkey",
                &ca_key,
                "-CAcreateserial",
                "-out",
                &pem,
                "-days",
                "2",
                "-extfile",
                "leaf.ext",
            ],
        );
    }
    Certs {
        ca: dir.join("ca.pem"),
        cert: dir.join("team.pem"),
        key: dir.join("team.key"),
        rogue_cert: dir.join("rogue.pem"),
        rogue_key: dir.join("rogue.key"),
    }
}

/// A free TCP port on 127.0.0.1 (bound and released: free for the moment).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).expect("a free port").port()
}

/// Asserts that a multi-process run's files equal `formation run`'s byte for byte (the
/// trajectory) and in every metric (the summary), for the same scenario and options.
pub fn assert_same_as_formation_run(mp: &Path, scenario: &Path, method: &str, extra: &[&str], work: &Path) {
    let sp = work.join(format!("sp-{}-{method}", mp.file_name().and_then(|f| f.to_str()).unwrap_or("x")));
    let mut args = vec!["run", scenario.to_str().expect("utf-8 path"), "--method", method, "-q", "--out"];
    args.push(sp.to_str().expect("utf-8 path"));
    args.extend(extra);
    let (st, _, err) = run_to(&args, Duration::from_secs(300));
    assert!(st.success(), "formation run: {err}");
    let (a, b) = (
        std::fs::read(mp.join("trajectory.csv")).expect("the run's trajectory.csv"),
        std::fs::read(sp.join("trajectory.csv")).expect("formation run's trajectory.csv"),
    );
    assert!(
        a == b,
        "{}: trajectory.csv differs from formation run's ({} vs {} bytes)",
        mp.display(),
        a.len(),
        b.len()
    );
    assert_eq!(summary(mp)["metrics"], summary(&sp)["metrics"], "{}: the same metrics", mp.display());
}

/// The centroid of a three-robot trajectory row (t, then x, y, vx, vy per robot).
pub fn centroid(row: &[f64]) -> [f64; 2] {
    let n = 3.0;
    [(row[1] + row[5] + row[9]) / n, (row[2] + row[6] + row[10]) / n]
}

/// ch7 case 2 with `extra` appended (and `t_final` replaced when given), in `dir/name.toml`:
/// the real-time tests' scenarios.
pub fn ch7_case2_with(dir: &Path, name: &str, t_final: Option<f64>, extra: &str) -> PathBuf {
    let mut base = std::fs::read_to_string(config("ch7-case2.toml")).expect("ch7-case2.toml");
    if let Some(t) = t_final {
        base = base.replace("t_final = 8.0", &format!("t_final = {t}"));
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, format!("{base}\n{extra}\n")).expect("write the variant");
    path
}

/// Controllers at 500 Hz, every link 5 ms of delay; max_age generous so that a process
/// descheduled by the load does not make its neighbours brake (that is the staleness test's
/// business). The delay makes the comparison exact in what the model cannot know: with none, a
/// datum sent at a receiver's own instant is usable there in real time if the sender happened
/// to run first (age ≈ 0.1 ms), and at the next instant in the model (age one period); with
/// 5 ms, both use it at the first instant after 5 ms (age 6 ms).
pub const REALTIME_AGREE: &str = "[control]\nperiod = 0.002\n\n[network]\ndelay = 0.005\nmax_age = 1.0\n";

/// Bands of the real-time agreement tests (tests/realtime.rs, tests/netns.rs): the max formation
/// error's ratio to the sampled model's, and metres between final centroids. The real-time run
/// differs from the model by what the model leaves out: the transport's latency (tens of µs) and, above all, a loaded machine waking each
/// loop late (jitter, missed instants: the previous command is held longer). Measured on the
/// two-core machine at load averages from 6 to 105 (1 to 9 % of the instants missed; see
/// docs/realtime.md), max formation error over the sampled run's: penalty 1.00 to 1.15, lagrange
/// 1.08 to 1.55 (Method I's small error is a transient that a held force lengthens); final
/// centroid apart: penalty 0.6 to 9.5 cm (its path is sensitive: the delay stalls it 2 m short
/// of the target), lagrange 0.7 to 2.4 mm. The bands, about twice the worst seen: the ratio in
/// [1/2, 2] (penalty) and [1/3, 3] (lagrange), the centroid within 25 cm (penalty) and 2 cm
/// (lagrange).
pub const PENALTY_BAND: (f64, f64) = (2.0, 0.25);
/// Method I's band (see [`PENALTY_BAND`]).
pub const LAGRANGE_BAND: (f64, f64) = (3.0, 0.02);

/// The pid of the process of `run` whose command line contains `role` (`coordinator`, or
/// `--robot\0<k>\0`), waiting up to 20 s for it to appear.
pub fn pid_of(run: &str, role: &str) -> i32 {
    let t0 = Instant::now();
    loop {
        let found = processes_with(role).into_iter().find(|&p| {
            let cmd =
                String::from_utf8_lossy(&std::fs::read(format!("/proc/{p}/cmdline")).unwrap_or_default())
                    .into_owned();
            cmd.contains(run) && !cmd.contains("launch")
        });
        if let Some(p) = found {
            return p as i32;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "no process of {run} matching {role:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Sends `sig` to `pid`.
#[allow(unsafe_code)] // libc::kill of a process the test started
pub fn signal(pid: i32, sig: i32) {
    unsafe { libc::kill(pid, sig) };
}

/// Whether the tests that need root (network and mount namespaces) may run: root, or they fail
/// saying so. `FORMATION_SKIP_ROOT_TESTS=1` skips them knowingly (and says so); nothing skips
/// silently.
pub fn root_or_fail(what: &str) -> bool {
    #[allow(unsafe_code)] // geteuid has no side effects
    let root = unsafe { libc::geteuid() } == 0;
    if root {
        return true;
    }
    if std::env::var_os("FORMATION_SKIP_ROOT_TESTS").is_some_and(|v| v == "1") {
        eprintln!("SKIPPED (FORMATION_SKIP_ROOT_TESTS=1): {what} needs root");
        return false;
    }
    panic!(
        "{what} needs root: run the tests as root (.ci/run does, as CI), or set \
         FORMATION_SKIP_ROOT_TESTS=1 to skip these tests knowingly"
    );
}
