//! The blob decoders (bincode bodies): `open_status`, `open_control`, raw and sealed.
#![no_main]
use formation_fuzz::{codec, sealed, split};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let c = codec();
    let Some((sel, header, body)) = split(data) else { return };
    let status = sel % 2 == 0;
    let f = sealed(if status { 4 } else { 5 }, header, body);
    if status {
        let _ = c.open_status(data);
        let _ = c.open_status(&f);
    } else {
        let _ = c.open_control(data);
        let _ = c.open_control(&f);
    }
});
