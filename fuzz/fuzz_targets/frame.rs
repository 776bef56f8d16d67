//! `Codec::open` on raw bytes (every header check) and on sealed frames of any kind byte.
#![no_main]
use formation_fuzz::{codec, sealed, split};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let c = codec();
    let _ = c.open(data);
    if let Some((kind, header, body)) = split(data) {
        let f = sealed(kind, header, body);
        if let Ok((h, b)) = c.open(&f) {
            assert_eq!(h.kind as u8, kind);
            assert_eq!(b, body);
        }
    }
});
