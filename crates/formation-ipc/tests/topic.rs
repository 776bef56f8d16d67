//! In-process tests of the Topic / Liveness API (two participants of one run in one process).

use std::time::{Duration, Instant};

use formation_ipc::{
    DeathEvidence, Flow, Limits, Liveness, NodeStatus, Participant, PeerSet, RecvError, Role, RunId,
    TopicOptions, WaitStrategy, ZeroCopySend,
};

#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
struct Ping {
    seq: u64,
    from: u32,
    value: f32,
}

fn opts(wait: WaitStrategy) -> TopicOptions {
    let mut o = TopicOptions::new(Limits::for_agents(2)).wait(wait);
    o.liveness_interval = Duration::from_millis(20);
    o
}

#[test]
fn publish_receive_timeout_and_vanished_peer() {
    let run = RunId::unique("t-topic").unwrap();
    let a = Participant::join(&run, Role::Agent(0)).unwrap();
    let b = Participant::join(&run, Role::Coordinator).unwrap();
    assert_eq!(b.node_name(), format!("{run}/coordinator"));

    for wait in [WaitStrategy::Block, WaitStrategy::DEFAULT, WaitStrategy::Yield { polls: 1 }] {
        let mut ta = a.topic::<Ping>("ping", opts(wait)).unwrap();
        let tb = b.topic::<Ping>("ping", opts(wait)).unwrap();
        assert_eq!(ta.service_name(), format!("formation/{run}/ping"));
        let peers = PeerSet::new([b.node_name()]);
        ta.wait_ready(&PeerSet::new([a.node_name(), b.node_name()]), Instant::now() + Duration::from_secs(5))
            .unwrap();

        // Both subscribers (a's and b's) receive.
        assert_eq!(tb.publish(&Ping { seq: 1, from: 1, value: 0.5 }).unwrap(), 2);
        tb.publish(&Ping { seq: 2, from: 1, value: 1.5 }).unwrap();
        let got = ta.recv_matching(Instant::now() + Duration::from_secs(2), &peers, |p| p.seq == 2).unwrap();
        assert_eq!(got, Ping { seq: 2, from: 1, value: 1.5 });

        // Nothing more arrives: bounded by the deadline, reporting whom we waited for.
        let t0 = Instant::now();
        let mut awaited = peers.clone();
        let err = ta
            .recv_until(Instant::now() + Duration::from_millis(150), &mut awaited, |_, _| Flow::Continue)
            .unwrap_err();
        let waited = t0.elapsed();
        match err {
            RecvError::Timeout { awaited, .. } => assert_eq!(awaited, vec![b.node_name().to_owned()]),
            e => panic!("expected timeout, got {e:?}"),
        }
        assert!(waited >= Duration::from_millis(150) && waited < Duration::from_secs(2), "{waited:?}");
    }

    // The liveness monitor lists both nodes of the run.
    let mut liveness = Liveness::new(&run);
    let mut names: Vec<String> = liveness.nodes().unwrap().into_iter().filter_map(|n| n.name).collect();
    names.sort();
    assert_eq!(names, vec![format!("{run}/agent-0"), format!("{run}/coordinator")]);
    assert!(liveness.nodes().unwrap().iter().all(|n| n.status == NodeStatus::Alive));
    let coordinator = PeerSet::new([b.node_name()]);
    liveness.check(&coordinator).unwrap();

    // A peer seen alive that disappears counts as dead.
    let mut ta = a.topic::<Ping>("ping", opts(WaitStrategy::DEFAULT)).unwrap();
    ta.liveness_mut().check(&coordinator).unwrap();
    let b_name = b.node_name().to_owned();
    drop(b);
    let mut awaited = coordinator.clone();
    let t0 = Instant::now();
    let err = ta
        .recv_until(Instant::now() + Duration::from_secs(5), &mut awaited, |_, _| Flow::Continue)
        .unwrap_err();
    assert_eq!(err, RecvError::PeerDead { name: b_name, evidence: DeathEvidence::Vanished });
    assert!(t0.elapsed() < Duration::from_millis(500), "{:?}", t0.elapsed());

    drop(ta);
    drop(a);
    assert!(Liveness::new(&run).nodes().unwrap().is_empty());
    formation_ipc::purge_run_files(&run).unwrap();
    assert!(formation_ipc::run_files(&run).is_empty());
}

#[test]
fn invalid_topics_are_rejected() {
    let run = RunId::unique("t-bad").unwrap();
    let a = Participant::join(&run, Role::Agent(0)).unwrap();
    for bad in ["", "a//b", "/a", "a/", "sp ace", "ü", &"x".repeat(65)] {
        assert!(a.topic::<Ping>(bad, opts(WaitStrategy::Block)).is_err(), "{bad:?} accepted");
    }
    assert!(a.topic::<Ping>("agents/state.v1", opts(WaitStrategy::Block)).is_ok());
    drop(a);
    formation_ipc::purge_run_files(&run).unwrap();
}

#[test]
fn fan_in_receives_from_every_topic_with_its_index_and_is_bounded() {
    let run = RunId::unique("t-fanin").unwrap();
    let rx = Participant::join(&run, Role::Coordinator).unwrap();
    let senders: Vec<Participant> =
        (0..3).map(|k| Participant::join(&run, Role::Agent(k)).unwrap()).collect();
    for wait in [WaitStrategy::Block, WaitStrategy::DEFAULT] {
        let one_way = |publish: bool| {
            let mut o = TopicOptions::new(Limits::for_ports(1, 1)).wait(wait);
            o.liveness_interval = Duration::from_millis(20);
            o.publish = publish;
            o.subscribe = !publish;
            o
        };
        // Subscribers first, so that no sample is published before its reader exists.
        let inputs: Vec<_> =
            (0..3).map(|k| rx.topic::<Ping>(&format!("up/{k}"), one_way(false)).unwrap()).collect();
        let outs: Vec<_> = senders
            .iter()
            .enumerate()
            .map(|(k, p)| p.topic::<Ping>(&format!("up/{k}"), one_way(true)).unwrap())
            .collect();
        let mut fan = formation_ipc::FanIn::new(inputs).unwrap();
        assert_eq!(fan.len(), 3);
        let names: Vec<String> = senders.iter().map(|p| p.node_name().to_owned()).collect();
        // Published in reverse order, two from sender 1: each arrives with its topic's index.
        for k in [2u32, 1, 0, 1] {
            outs[k as usize].publish(&Ping { seq: u64::from(k), from: k, value: 0.0 }).unwrap();
        }
        let mut peers = PeerSet::new(names.clone());
        let mut got = Vec::new();
        fan.recv_until(Instant::now() + Duration::from_secs(2), &mut peers, |i, m, peers| {
            assert_eq!(m.from as usize, i, "message of sender {} under index {i}", m.from);
            got.push(i);
            peers.mark_done(i);
            if got.len() == 4 {
                Flow::Done
            } else {
                Flow::Continue
            }
        })
        .unwrap();
        got.sort_unstable();
        assert_eq!(got, vec![0, 1, 1, 2], "{wait:?}");
        // Nothing more: the wait ends at the deadline, naming the peers still awaited.
        let mut peers = PeerSet::new(names.clone());
        peers.mark_done(0);
        let err = fan
            .recv_until(Instant::now() + Duration::from_millis(100), &mut peers, |_, _, _| Flow::Continue)
            .unwrap_err();
        match err {
            RecvError::Timeout { awaited, .. } => assert_eq!(awaited, names[1..].to_vec()),
            e => panic!("expected a timeout, got {e:?}"),
        }
    }
    // Nothing of the run stays in /dev/shm.
    drop(senders);
    drop(rx);
    formation_ipc::purge_run_files(&run).unwrap();
    assert!(formation_ipc::run_files(&run).is_empty());
}
