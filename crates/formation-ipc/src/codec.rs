//! The one place where variable-size data is encoded and decoded (bincode 2.0.1, serde
//! integration, standard configuration). Swap the codec here and nowhere else.

use serde::{de::DeserializeOwned, Serialize};

use crate::messages::{Blob, BLOB_CAPACITY};

/// Encoding or decoding failed.
#[derive(Debug, thiserror::Error)]
pub enum CodecError {
    /// The value does not encode.
    #[error("cannot encode: {0}")]
    Encode(String),
    /// The bytes do not decode.
    #[error("cannot decode {len} bytes: {reason}")]
    Decode {
        /// Bytes offered.
        len: usize,
        /// Why.
        reason: String,
    },
    /// The encoded value does not fit a blob.
    #[error("encoded value of {len} bytes exceeds the blob capacity of {BLOB_CAPACITY}")]
    TooLarge {
        /// Encoded length.
        len: usize,
    },
}

/// Encodes `value`.
pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>, CodecError> {
    bincode::serde::encode_to_vec(value, bincode::config::standard())
        .map_err(|e| CodecError::Encode(e.to_string()))
}

/// Decodes a whole buffer (trailing bytes are an error).
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CodecError> {
    let (v, used) = bincode::serde::decode_from_slice(bytes, bincode::config::standard())
        .map_err(|e| CodecError::Decode { len: bytes.len(), reason: e.to_string() })?;
    if used != bytes.len() {
        return Err(CodecError::Decode {
            len: bytes.len(),
            reason: format!("{} trailing bytes", bytes.len() - used),
        });
    }
    Ok(v)
}

/// Encodes `value` into a blob from `sender` of run `run_tag`.
pub fn to_blob<T: Serialize>(run_tag: u64, sender: u32, value: &T) -> Result<Blob, CodecError> {
    let bytes = encode(value)?;
    if bytes.len() > BLOB_CAPACITY {
        return Err(CodecError::TooLarge { len: bytes.len() });
    }
    let mut b = Blob { run_tag, sender, len: bytes.len() as u32, bytes: [0; BLOB_CAPACITY] };
    b.bytes[..bytes.len()].copy_from_slice(&bytes);
    Ok(b)
}

/// Decodes a blob's payload.
pub fn from_blob<T: DeserializeOwned>(blob: &Blob) -> Result<T, CodecError> {
    let len = (blob.len as usize).min(BLOB_CAPACITY);
    decode(&blob.bytes[..len])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{Control, Hello, Status};

    #[test]
    fn round_trips_and_rejects_garbage() {
        let s = Status::Hello(Hello {
            robot: 2,
            name: "C".into(),
            pid: 42,
            protocol: 1,
            scenario_hash: 0xdead_beef,
            method: "lagrange".into(),
        });
        let b = to_blob(7, 2, &s).unwrap();
        assert_eq!(from_blob::<Status>(&b).unwrap(), s);
        let c = Control::Stop { ok: false, reason: "x".repeat(100) };
        assert_eq!(decode::<Control>(&encode(&c).unwrap()).unwrap(), c);
        assert!(decode::<Control>(&[0xff, 0xff, 0xff]).is_err());
        let mut bytes = encode(&c).unwrap();
        bytes.push(0);
        assert!(decode::<Control>(&bytes).is_err(), "trailing bytes are an error");
        assert!(matches!(to_blob(0, 0, &"y".repeat(3000)), Err(CodecError::TooLarge { .. })));
    }
}
