//! What authenticating every stage message costs: encode + open of an uplink frame (header,
//! 72-byte body, SipHash-2-4-128 MAC) against the same frame's bytes copied without a MAC.
//! `cargo run --release -p formation-runtime --example wire_cost` (numbers in docs/reliability.md).

use std::hint::black_box;
use std::time::Instant;

use formation_link::protocol::agent_to_agent::UpMsg;
use formation_link::protocol::wire::Codec;
use formation_link::secret::RunSecret;

fn main() {
    let codec = Codec::new(0x1234_5678_9abc_def0, &RunSecret::from_bytes([3; 32]), 1, 42);
    let m = UpMsg { step: 1, stage: 2, t: 0.5, q: [1.0, 2.0], a: [3.0, 4.0], b: [5.0, 6.0] };
    let mut frame = Vec::with_capacity(256);
    let n = 2_000_000u64;
    let mut best_mac = f64::INFINITY;
    let mut best_copy = f64::INFINITY;
    for _ in 0..5 {
        let t0 = Instant::now();
        for seq in 0..n {
            codec.up(seq, black_box(&m), &mut frame);
            let (h, got) = codec.open_up(black_box(&frame)).expect("own frame opens");
            black_box((h, got));
        }
        best_mac = best_mac.min(t0.elapsed().as_secs_f64() / n as f64);
        // The floor: the same bytes written and read back field by field, no MAC.
        let mut buf = [0u8; 112];
        let t0 = Instant::now();
        for seq in 0..n {
            let m = black_box(&m);
            buf[..8].copy_from_slice(&seq.to_le_bytes());
            buf[8..16].copy_from_slice(&m.t.to_le_bytes());
            for (i, v) in m.q.iter().chain(&m.a).chain(&m.b).enumerate() {
                buf[16 + 8 * i..24 + 8 * i].copy_from_slice(&v.to_le_bytes());
            }
            let b = black_box(&buf);
            let mut sum = 0.0;
            for i in 0..8 {
                sum += f64::from_le_bytes(b[8 + 8 * i..16 + 8 * i].try_into().unwrap());
            }
            black_box(sum);
        }
        best_copy = best_copy.min(t0.elapsed().as_secs_f64() / n as f64);
    }
    println!(
        "uplink frame of {} bytes: encode + MAC + open + verify {:.0} ns; plain copy in and out {:.0} ns (best of 5 × {n})",
        frame.len(),
        best_mac * 1e9,
        best_copy * 1e9
    );
}
