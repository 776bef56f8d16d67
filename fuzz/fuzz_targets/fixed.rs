//! The fixed-layout decoders: `open_up`, `open_down`, `open_record`, raw and sealed.
#![no_main]
use formation_fuzz::{codec, sealed, split};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let c = codec();
    let Some((sel, header, body)) = split(data) else { return };
    let kind = 1 + sel % 3; // Up, Down, Record
    for f in [data.to_vec(), sealed(kind, header, body)] {
        match kind {
            1 => drop(c.open_up(&f)),
            2 => drop(c.open_down(&f)),
            _ => drop(c.open_record(&f)),
        }
    }
});
