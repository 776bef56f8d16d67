//! Property tests of the wire decoders: whatever bytes arrive (random, truncated, a single bit
//! flipped, or a correctly authenticated frame around an arbitrary body), opening a frame returns
//! a value or a `WireError`, never panics, and only an untouched frame opens.

use formation_runtime::protocol::agent_to_agent::UpMsg;
use formation_runtime::protocol::agent_to_coordinator::Status;
use formation_runtime::protocol::wire::{Codec, HEADER_LEN, MAC_LEN, MAGIC, MAX_BLOB, WIRE_VERSION};
use formation_runtime::secret::RunSecret;
use proptest::prelude::*;

const TAG: u64 = 0x0123_4567_89ab_cdef;
const KEY: [u8; 32] = [9; 32];

fn codec() -> Codec {
    Codec::new(TAG, &RunSecret::from_bytes(KEY), 1, 77)
}

/// Every decoder on `frame`; panics are the failure this test looks for.
fn open_all(c: &Codec, frame: &[u8]) -> usize {
    let mut ok = 0;
    ok += usize::from(c.open(frame).is_ok());
    ok += usize::from(c.open_up(frame).is_ok());
    ok += usize::from(c.open_down(frame).is_ok());
    ok += usize::from(c.open_record(frame).is_ok());
    ok += usize::from(c.open_status(frame).is_ok());
    ok += usize::from(c.open_control(frame).is_ok());
    ok
}

/// A frame of `kind` with `body`, header and MAC as a key holder would write them.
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
    let mac = blake3::keyed_hash(&KEY, &f);
    f.extend_from_slice(&mac.as_bytes()[..MAC_LEN]);
    f
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_bytes_never_open_and_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2200)) {
        prop_assert_eq!(open_all(&codec(), &bytes), 0);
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
        prop_assert!(open_all(&codec(), &f) <= 2);
    }

    #[test]
    fn any_change_to_a_valid_frame_is_refused(
        step in 1u64..1_000_000,
        stage in 0u32..6,
        t in -1e6f64..1e6,
        at in any::<prop::sample::Index>(),
        flip in 1u8..=255,
        cut in any::<prop::sample::Index>(),
    ) {
        let c = codec();
        let mut frame = Vec::new();
        c.up(3, &UpMsg { step, stage, t, q: [t, -t], a: [1.0, 2.0], b: [3.0, 4.0] }, &mut frame);
        let (_, m) = c.open_up(&frame).expect("an untouched frame opens");
        prop_assert_eq!(m.step, step);
        let mut bad = frame.clone();
        bad[at.index(frame.len())] ^= flip;
        prop_assert_eq!(open_all(&c, &bad), 0);
        let short = &frame[..cut.index(frame.len())];
        prop_assert_eq!(open_all(&c, short), 0);
        let mut status = Vec::new();
        c.status(0, &Status::Failed { robot: 1, step, t, cause: "x".into() }, &mut status).unwrap();
        let mut bad = status.clone();
        bad[at.index(status.len())] ^= flip;
        prop_assert_eq!(open_all(&c, &bad), 0);
    }
}
