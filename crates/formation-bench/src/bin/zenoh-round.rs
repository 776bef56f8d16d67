//! `zenoh-round`: the lock-step round of a formation over bare Zenoh, the yardstick of the
//! runtime's per-stage round over `--transport zenoh` (scripts/bench-zenoh.sh).
//!
//! ```text
//! zenoh-round router --listen ENDPOINT
//! zenoh-round peer --connect ENDPOINT --index I --peers N --rounds R
//! ```
//!
//! The same shape as a Method II run: one router process (the coordinator's place, which routes
//! and does no stage work) and N peers, clients of it as the agents are, each publishing one 128-byte payload per
//! round on `bench/<run>/up/<i>` (reliable, blocking congestion control, express: what the
//! transport uses) and waiting for that round from every other peer. Nothing else: no frames, no
//! MAC, no records, no liveness; it waits as the runtime does by default (`--polls`: polls with
//! `sched_yield`, then blocks). A peer waits until every peer is subscribed (liveliness
//! tokens), runs `--warmup` rounds, then times R rounds and prints
//! `RESULT index=I rounds=R seconds=S round_us=U`. The router runs until every peer's token has
//! come and gone. Plain TCP only (a benchmark on this machine's own addresses).

use std::collections::HashSet;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use formation_link::ids::Role;
use formation_link::WaitStrategy;
use formation_zenoh::ZenohOptions;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};
use zenoh::Wait;

const USAGE: &str = "\
usage: zenoh-round router --listen ENDPOINT [--run ID]
       zenoh-round peer --connect ENDPOINT --index I --peers N --rounds R [--warmup W] [--polls P] [--run ID]

  ENDPOINT is tcp/ADDR:PORT. Every process of one measurement gets the same --run.
  A peer polls its subscriber P times (sched_yield between) before it blocks; the default is the
  runtime's default wait strategy (20), 0 blocks at once.
";

/// Empty polls (each followed by `sched_yield`) before a peer blocks on its subscriber: the
/// runtime's default wait strategy (`WaitStrategy::DEFAULT`), so that both wait alike.
const RUNTIME_POLLS: u32 = match WaitStrategy::DEFAULT {
    WaitStrategy::PollThenBlock { polls, .. } => polls,
    _ => 0,
};

/// The payload: as long as the runtime's stage frame (wire::MAX_SMALL_FRAME).
const PAYLOAD: usize = 128;

struct Args {
    router: bool,
    endpoint: String,
    index: u32,
    peers: u32,
    rounds: u64,
    warmup: u64,
    polls: u32,
    run: String,
}

fn parse() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let router = match it.next().as_deref() {
        Some("router") => true,
        Some("peer") => false,
        _ => return Err(USAGE.into()),
    };
    let mut a = Args {
        router,
        endpoint: String::new(),
        index: 0,
        peers: 0,
        rounds: 0,
        warmup: 200,
        polls: RUNTIME_POLLS,
        run: "round".into(),
    };
    while let Some(flag) = it.next() {
        let v = it.next().ok_or_else(|| format!("{flag} needs a value\n{USAGE}"))?;
        let num = |v: &str| v.parse::<u64>().map_err(|_| format!("{flag}: {v} is not a number"));
        match flag.as_str() {
            "--listen" | "--connect" => a.endpoint = v,
            "--index" => a.index = num(&v)? as u32,
            "--peers" => a.peers = num(&v)? as u32,
            "--rounds" => a.rounds = num(&v)?,
            "--warmup" => a.warmup = num(&v)?,
            "--polls" => a.polls = num(&v)? as u32,
            "--run" => a.run = v,
            _ => return Err(format!("unknown option {flag}\n{USAGE}")),
        }
    }
    if a.endpoint.is_empty() || (!a.router && (a.peers < 2 || a.index >= a.peers || a.rounds == 0)) {
        return Err(USAGE.into());
    }
    Ok(a)
}

/// The runtime's own configuration of the role (formation-zenoh's defaults: router and
/// clients, scouting off, its lease and keep-alives, connection retries), so that the bare round
/// and the runtime's differ only in what the runtime adds.
fn config(a: &Args) -> Result<zenoh::Config, Box<dyn std::error::Error + Send + Sync>> {
    let options = ZenohOptions {
        listen: if a.router { vec![a.endpoint.clone()] } else { Vec::new() },
        connect: if a.router { Vec::new() } else { vec![a.endpoint.clone()] },
        plain_tcp: true,
        ..ZenohOptions::default()
    };
    let role = if a.router { Role::Coordinator } else { Role::Agent(a.index) };
    Ok(options.config(role)?)
}

fn router(a: &Args) -> zenoh::Result<()> {
    let s = zenoh::open(config(a)?).wait()?;
    let live = s.liveliness().declare_subscriber(format!("bench/{}/ready/*", a.run)).history(true).wait()?;
    let (mut seen, mut alive) = (0u32, 0i64);
    let deadline = Instant::now() + Duration::from_secs(600);
    while Instant::now() < deadline {
        match live.recv_timeout(Duration::from_millis(200)) {
            Ok(Some(sample)) if sample.kind() == SampleKind::Put => {
                seen += 1;
                alive += 1;
            }
            Ok(Some(_)) => alive -= 1,
            Ok(None) => {}
            Err(e) => return Err(e),
        }
        if seen > 0 && alive <= 0 {
            break;
        }
    }
    s.close().wait()
}

fn peer(a: &Args) -> zenoh::Result<()> {
    let s = zenoh::open(config(a)?).wait()?;
    let sub = s.declare_subscriber(format!("bench/{}/up/*", a.run)).wait()?;
    let publisher = s
        .declare_publisher(format!("bench/{}/up/{}", a.run, a.index))
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()?;
    let ready = s.liveliness().declare_subscriber(format!("bench/{}/ready/*", a.run)).history(true).wait()?;
    let _token = s.liveliness().declare_token(format!("bench/{}/ready/{}", a.run, a.index)).wait()?;
    let mut present = HashSet::new();
    let start = Instant::now();
    while present.len() < a.peers as usize {
        if start.elapsed() > Duration::from_secs(60) {
            return Err(format!("only {} of {} peers after 60 s", present.len(), a.peers).into());
        }
        if let Some(sm) = ready.recv_timeout(Duration::from_millis(200))? {
            if sm.kind() == SampleKind::Put {
                present.insert(sm.key_expr().as_str().to_string());
            }
        }
    }
    // Each peer counts, per round, the others' payloads; a faster peer's next round may
    // arrive early and is kept for then.
    let others = u64::from(a.peers - 1);
    let mut have = std::collections::BTreeMap::<u64, u64>::new();
    let mut payload = [0u8; PAYLOAD];
    let mut timed = Instant::now();
    for round in 0..a.warmup + a.rounds {
        if round == a.warmup {
            timed = Instant::now();
        }
        payload[..8].copy_from_slice(&round.to_le_bytes());
        payload[8..12].copy_from_slice(&a.index.to_le_bytes());
        publisher.put(&payload[..]).wait()?;
        while have.get(&round).copied().unwrap_or(0) < others {
            let sm = match poll(&sub, a.polls)? {
                Some(sm) => sm,
                None => sub
                    .recv_timeout(Duration::from_secs(10))?
                    .ok_or_else(|| format!("round {round}: nothing for 10 s"))?,
            };
            let b = sm.payload().to_bytes();
            if b.len() >= 12 && b[8..12] != a.index.to_le_bytes() {
                let r = u64::from_le_bytes(b[..8].try_into().expect("8 bytes"));
                *have.entry(r).or_default() += 1;
            }
        }
        have.remove(&round);
    }
    let secs = timed.elapsed().as_secs_f64();
    println!(
        "RESULT index={} rounds={} seconds={secs:.6} round_us={:.2}",
        a.index,
        a.rounds,
        secs * 1e6 / a.rounds as f64
    );
    // Stay until every peer is done with its last round (they read our payloads).
    std::thread::sleep(Duration::from_millis(300));
    s.close().wait()
}

/// Up to `polls` non-blocking reads, yielding the core after each empty one.
fn poll(sub: &Subscriber<FifoChannelHandler<Sample>>, polls: u32) -> zenoh::Result<Option<Sample>> {
    for _ in 0..polls {
        if let Some(sm) = sub.try_recv()? {
            return Ok(Some(sm));
        }
        std::thread::yield_now();
    }
    Ok(None)
}

fn main() -> ExitCode {
    let a = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let r = if a.router { router(&a) } else { peer(&a) };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("zenoh-round: {e}");
            ExitCode::from(1)
        }
    }
}
