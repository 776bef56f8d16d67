//! What the fuzz targets share: the codec under test, and a way to turn fuzz bytes into a frame
//! whose header and MAC are right, so that the decoders' body checks are reached too (random
//! bytes alone stop at the MAC).

use formation_link::protocol::wire::{Codec, HEADER_LEN, MAGIC, WIRE_VERSION};
use formation_link::secret::RunSecret;

/// The run tag and key every target uses.
pub const TAG: u64 = 0x0123_4567_89ab_cdef;
const KEY: [u8; 32] = [0x5a; 32];

/// The receiving codec.
pub fn codec() -> Codec {
    Codec::new(TAG, &RunSecret::from_bytes(KEY), 0, 1)
}

/// A frame of `kind` around `body`, with `header` bytes (sender, instance, sequence) taken from
/// the input, the length set and the MAC made with the run's key.
pub fn sealed(kind: u8, header: &[u8], body: &[u8]) -> Vec<u8> {
    let mut f = Vec::with_capacity(HEADER_LEN + body.len() + 16);
    f.extend_from_slice(&MAGIC);
    f.push(WIRE_VERSION);
    f.push(kind);
    let mut rest = [0u8; 20]; // sender 4, instance 8, sequence 8
    for (d, s) in rest.iter_mut().zip(header) {
        *d = *s;
    }
    f.extend_from_slice(&rest[..4]);
    f.extend_from_slice(&TAG.to_le_bytes());
    f.extend_from_slice(&rest[4..]);
    f.extend_from_slice(&(body.len() as u32).to_le_bytes());
    f.extend_from_slice(&[0u8; 4]);
    f.extend_from_slice(body);
    let key: [u8; 16] = KEY[..16].try_into().unwrap();
    f.extend_from_slice(&siphasher::sip128::SipHasher24::new_with_key(&key).hash(&f).as_bytes());
    f
}

/// Splits fuzz input into (selector, header bytes, body).
pub fn split(data: &[u8]) -> Option<(u8, &[u8], &[u8])> {
    let (&sel, rest) = data.split_first()?;
    let cut = rest.len().min(20);
    Some((sel, &rest[..cut], &rest[cut..]))
}
