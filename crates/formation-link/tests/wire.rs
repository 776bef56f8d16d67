//! Properties of the wire decoders (the proptest versions of fuzz/'s targets): random bytes
//! never panic any decoder, a correctly authenticated frame around an arbitrary body never
//! panics one either, every valid frame of every kind round-trips bit for bit, and every
//! single-byte change or truncation of a valid frame is rejected.

use formation_link::fault::PeerFault;
use formation_link::ids::Role;
use formation_link::protocol::agent_to_agent::UpMsg;
use formation_link::protocol::agent_to_coordinator::{AgentReport, Hello, RecMsg, Status};
use formation_link::protocol::control::Request;
use formation_link::protocol::coordinator_to_agent::{Admitted, Control, DownMsg};
use formation_link::protocol::wire::{
    Codec, WireError, HEADER_LEN, MAC_LEN, MAGIC, MAX_BLOB, MAX_FRAME, WIRE_VERSION,
};
use formation_link::secret::RunSecret;
use formation_link::transport::Evidence;
use proptest::prelude::*;

const TAG: u64 = 0x005e_ed0f_5eed;
const KEY: [u8; 32] = [3; 32];

fn codec(sender: u32, instance: u64) -> Codec {
    Codec::new(TAG, &RunSecret::from_bytes(KEY), sender, instance)
}

/// Every decoder on `frame`; how many accepted it (panics are what the callers look for).
fn open_all(c: &Codec, frame: &[u8]) -> usize {
    [
        c.open(frame).is_ok(),
        c.open_up(frame).is_ok(),
        c.open_down(frame).is_ok(),
        c.open_record(frame).is_ok(),
        c.open_status(frame).is_ok(),
        c.open_control(frame).is_ok(),
    ]
    .into_iter()
    .filter(|&ok| ok)
    .count()
}

/// A frame of `kind` with `body`, header and MAC as a holder of the run's secret would write
/// them (so that the body decoders behind the MAC are reached).
fn sealed(kind: u8, sender: u32, seq: u64, body: &[u8]) -> Vec<u8> {
    let mut f = Vec::with_capacity(HEADER_LEN + body.len() + MAC_LEN);
    f.extend_from_slice(&MAGIC);
    f.push(WIRE_VERSION);
    f.push(kind);
    f.extend_from_slice(&sender.to_le_bytes());
    f.extend_from_slice(&TAG.to_le_bytes());
    f.extend_from_slice(&77u64.to_le_bytes());
    f.extend_from_slice(&seq.to_le_bytes());
    f.extend_from_slice(&(body.len() as u32).to_le_bytes());
    f.extend_from_slice(&0u32.to_le_bytes());
    f.extend_from_slice(body);
    // The layout's MAC, computed here from its description: SipHash-2-4-128 keyed with the
    // secret's first 16 bytes.
    let key: [u8; 16] = KEY[..16].try_into().unwrap();
    let mac = siphasher::sip128::SipHasher24::new_with_key(&key).hash(&f).as_bytes();
    f.extend_from_slice(&mac[..MAC_LEN]);
    f
}

/// Any f64 bit pattern (NaNs, infinities, subnormals, −0).
fn bits() -> impl Strategy<Value = f64> {
    any::<u64>().prop_map(f64::from_bits)
}

fn pair() -> impl Strategy<Value = [f64; 2]> {
    [bits(), bits()]
}

fn up() -> impl Strategy<Value = UpMsg> {
    (any::<u64>(), any::<u32>(), bits(), pair(), pair(), pair()).prop_map(|(step, stage, t, q, a, b)| UpMsg {
        step,
        stage,
        t,
        q,
        a,
        b,
    })
}

fn down() -> impl Strategy<Value = DownMsg> {
    (any::<u64>(), any::<u32>(), any::<u32>(), pair(), pair())
        .prop_map(|(step, stage, robot, a, b)| DownMsg { step, stage, robot, a, b })
}

fn record() -> impl Strategy<Value = RecMsg> {
    (any::<u64>(), bits(), 0u32..=6, [bits(), bits(), bits(), bits(), bits(), bits()])
        .prop_map(|(step, t, len, state)| RecMsg { step, t, len, state })
}

fn text() -> impl Strategy<Value = String> {
    ".{0,40}"
}

fn status() -> impl Strategy<Value = Status> {
    let role = prop_oneof![any::<u32>().prop_map(Role::Agent), Just(Role::Coordinator)];
    let fault = prop_oneof![
        (role.clone(), any::<bool>()).prop_map(|(role, d)| PeerFault::Gone {
            role,
            evidence: if d { Evidence::Dead } else { Evidence::Vanished }
        }),
        (role.clone(), any::<u32>()).prop_map(|(role, ms)| PeerFault::Stuck {
            role,
            silent: std::time::Duration::from_millis(ms.into())
        }),
        (role, text()).prop_map(|(role, what)| PeerFault::Protocol { role, what }),
        text().prop_map(PeerFault::Transport),
    ];
    prop_oneof![
        (any::<u32>(), text(), any::<u32>(), any::<u64>(), any::<u32>(), any::<u64>(), text()).prop_map(
            |(robot, name, pid, instance, protocol, scenario_hash, method)| Status::Hello(Hello {
                robot,
                name,
                pid,
                instance,
                protocol,
                scenario_hash,
                method
            })
        ),
        (any::<u32>(), any::<u64>(), bits(), text()).prop_map(|(robot, step, t, cause)| Status::Failed {
            robot,
            step,
            t,
            cause
        }),
        (any::<u32>(), any::<u64>(), fault).prop_map(|(robot, step, fault)| Status::Peer {
            robot,
            step,
            fault
        }),
        (any::<u32>(), any::<[u64; 4]>(), [bits(), bits(), bits(), bits()]).prop_map(|(robot, c, w)| {
            Status::Done(AgentReport {
                robot,
                steps: c[0],
                sent: c[1],
                received: c[2],
                skipped: c[3],
                wait_s: w[0],
                wait_max_s: w[1],
                flow_wait_s: w[2],
                wall_s: w[3],
            })
        }),
        pair().prop_map(|target| Status::Request(Request::Steer { target })),
    ]
}

fn control() -> impl Strategy<Value = Control> {
    prop_oneof![
        (
            proptest::collection::vec((any::<u32>(), any::<u64>(), any::<u32>()), 0..40),
            any::<u64>(),
            any::<u32>()
        )
            .prop_map(|(m, coordinator, coordinator_pid)| Control::Start {
                members: m
                    .into_iter()
                    .map(|(robot, instance, pid)| Admitted { robot, instance, pid })
                    .collect(),
                coordinator,
                coordinator_pid,
            }),
        (any::<u32>(), any::<u64>(), text()).prop_map(|(robot, instance, reason)| Control::Refused {
            robot,
            instance,
            reason
        }),
        any::<u64>().prop_map(|step| Control::Ack { step }),
        (any::<bool>(), text()).prop_map(|(ok, reason)| Control::Stop { ok, reason }),
    ]
}

/// One valid frame of any kind, with the encoder that made it.
#[derive(Debug, Clone)]
enum Msg {
    Up(UpMsg),
    Down(DownMsg),
    Rec(RecMsg),
    Status(Status),
    Control(Control),
}

fn msg() -> impl Strategy<Value = Msg> {
    prop_oneof![
        up().prop_map(Msg::Up),
        down().prop_map(Msg::Down),
        record().prop_map(Msg::Rec),
        status().prop_map(Msg::Status),
        control().prop_map(Msg::Control),
    ]
}

fn encode(c: &Codec, seq: u64, m: &Msg) -> Vec<u8> {
    let mut f = Vec::new();
    match m {
        Msg::Up(u) => c.up(seq, u, &mut f),
        Msg::Down(d) => c.down(seq, d, &mut f),
        Msg::Rec(r) => c.record(seq, r, &mut f),
        Msg::Status(s) => c.status(seq, s, &mut f).expect("short enough"),
        Msg::Control(x) => c.control(seq, x, &mut f).expect("short enough"),
    }
    f
}

/// Decodes `f` as what `m` is, and re-encodes the result (bit-exact comparison, NaNs included).
fn decode_again(c: &Codec, m: &Msg, f: &[u8]) -> Result<(u64, Vec<u8>), WireError> {
    let (h, back) = match m {
        Msg::Up(_) => c.open_up(f).map(|(h, v)| (h, Msg::Up(v)))?,
        Msg::Down(_) => c.open_down(f).map(|(h, v)| (h, Msg::Down(v)))?,
        Msg::Rec(_) => c.open_record(f).map(|(h, v)| (h, Msg::Rec(v)))?,
        Msg::Status(_) => c.open_status(f).map(|(h, v)| (h, Msg::Status(v)))?,
        Msg::Control(_) => c.open_control(f).map(|(h, v)| (h, Msg::Control(v)))?,
    };
    Ok((h.seq, encode(&codec(h.sender, h.instance), h.seq, &back)))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_open_and_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..MAX_FRAME + 64)) {
        prop_assert_eq!(open_all(&codec(0, 1), &bytes), 0);
    }

    #[test]
    fn an_authenticated_frame_with_any_body_never_panics(
        kind in 0u8..8,
        sender in any::<u32>(),
        seq in any::<u64>(),
        body in proptest::collection::vec(any::<u8>(), 0..(MAX_BLOB + 16)),
    ) {
        let f = sealed(kind, sender, seq, &body);
        // At most the generic open and the kind's own decoder can accept it.
        prop_assert!(open_all(&codec(1, 77), &f) <= 2);
    }

    #[test]
    fn a_random_header_on_a_random_body_never_panics_and_is_refused(
        head in proptest::collection::vec(any::<u8>(), HEADER_LEN..HEADER_LEN + 1),
        body in proptest::collection::vec(any::<u8>(), 0..200),
    ) {
        // A frame-shaped input: right magic and version, random everything else, no valid MAC.
        let mut f = head.clone();
        f[0..3].copy_from_slice(b"FM\x01");
        f.extend_from_slice(&body);
        prop_assert!(codec(0, 1).open(&f).is_err());
    }

    #[test]
    fn every_valid_frame_round_trips(m in msg(), sender in any::<u32>(), instance in any::<u64>(), seq in any::<u64>()) {
        let tx = codec(sender, instance);
        let f = encode(&tx, seq, &m);
        let (h, _) = codec(7, 9).open(&f).expect("a valid frame opens");
        prop_assert_eq!((h.sender, h.instance, h.seq), (sender, instance, seq));
        let (got_seq, again) = decode_again(&codec(7, 9), &m, &f).expect("and decodes");
        prop_assert_eq!(got_seq, seq);
        prop_assert_eq!(again, f, "decode then encode gives the same bytes");
    }

    #[test]
    fn every_single_byte_change_is_rejected(m in msg(), at in any::<prop::sample::Index>(), flip in 1u8..=255) {
        let f = encode(&codec(1, 2), 3, &m);
        let mut g = f.clone();
        let i = at.index(g.len());
        g[i] ^= flip;
        prop_assert!(decode_again(&codec(1, 2), &m, &g).is_err(), "byte {} of {} changed by {:#04x}", i, f.len(), flip);
        prop_assert!(codec(1, 2).open(&g).is_err());
    }

    #[test]
    fn every_truncation_is_rejected(m in msg(), cut in any::<prop::sample::Index>()) {
        let f = encode(&codec(1, 2), 3, &m);
        prop_assert_eq!(open_all(&codec(1, 2), &f[..cut.index(f.len())]), 0);
    }
}
