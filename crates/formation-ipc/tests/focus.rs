//! A wait focused on one uplink ([`Inputs::Up`]) wakes for that uplink's frames, not for the
//! others' (whose notifications stay pending, so their senders send no further wake-up), while an
//! unfocused wait wakes for any. One coordinator and two agents of one run, as threads.

use std::sync::{Arc, Barrier};
use std::time::{Duration, Instant};

use formation_ipc::Iceoryx2;
use formation_link::ids::{Member, Role, RunId};
use formation_link::transport::{AgentPlan, CoordinatorPlan, Inputs, Transport};

/// A frame as the transport carries it: 40 header bytes whose length field says "no body",
/// then the 16 MAC bytes (the transport does not open frames).
fn frame(tag: u8) -> Vec<u8> {
    let mut f = vec![0u8; 56];
    f[0] = tag;
    f
}

#[test]
fn a_wait_on_one_uplink_does_not_wake_for_another() {
    let run = RunId::unique("focus").unwrap();
    let degrees = vec![0, 0];
    // 1: every link is open; 2: agent 1 has sent; 3: the coordinator has checked its waits
    // (agent 0 sends after it).
    let gate = Arc::new(Barrier::new(3));
    let agents: Vec<_> = (0..2u32)
        .map(|k| {
            let (run, gate, degrees) = (run.clone(), Arc::clone(&gate), degrees.clone());
            std::thread::spawn(move || {
                let me = Member::new(Role::Agent(k)).unwrap();
                let plan = AgentPlan { robot: k, neighbours: vec![], downlink: true, degrees };
                Iceoryx2
                    .agent(&run, me, &plan, |link| {
                        gate.wait();
                        if k == 1 {
                            link.send_up(&frame(1)).unwrap();
                        }
                        gate.wait();
                        gate.wait();
                        if k == 0 {
                            link.send_up(&frame(0)).unwrap();
                        }
                        // Stay until the coordinator has taken the frame.
                        gate.wait();
                    })
                    .unwrap();
            })
        })
        .collect();
    let me = Member::new(Role::Coordinator).unwrap();
    let plan = CoordinatorPlan { uplinks: true, downlinks: true, degrees };
    let soon = || Instant::now() + Duration::from_millis(200);
    let (focused, taken, any, own, got) = Iceoryx2
        .coordinator(&run, me, &plan, |link| {
            gate.wait();
            gate.wait();
            // Robot 1's frame (and its wake-up) is in; robot 0's is not.
            let focused = link.wait_on(soon(), Inputs::Up(0)).unwrap();
            let taken = link.take_wakeups(Inputs::Up(0)).unwrap();
            let any = link.wait(soon()).unwrap();
            gate.wait();
            let own = link.wait_on(Instant::now() + Duration::from_secs(10), Inputs::Up(0)).unwrap();
            let mut buf = Vec::new();
            let got = [0, 1].map(|r| link.recv_up(r, &mut buf).unwrap().then(|| buf[0]));
            gate.wait();
            (focused, taken, any, own, got)
        })
        .unwrap();
    for a in agents {
        a.join().unwrap();
    }
    assert!(!focused, "a wait on robot 0's uplink woke for robot 1's frame");
    assert!(!taken, "robot 1's wake-up was consumed by a wait on robot 0's uplink");
    assert!(any, "a wait on every input did not wake for robot 1's frame");
    assert!(own, "a wait on robot 0's uplink did not wake for robot 0's frame");
    assert_eq!(got, [Some(0), Some(1)], "both frames arrive");
    let _ = Iceoryx2.cleanup(&run);
}
