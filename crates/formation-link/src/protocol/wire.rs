//! The wire format: the one place where frames are encoded and decoded (the fixed-layout
//! messages by hand, the variable ones with bincode 2.0.1 — swap the codec here and nowhere
//! else). Every transport carries these bytes unchanged.
//!
//! A frame, all integers and floats little-endian:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 2 | magic `FM` |
//! | 2 | 1 | [`WIRE_VERSION`] |
//! | 3 | 1 | [`Kind`] |
//! | 4 | 4 | sender: robot index, [`COORDINATOR_ID`](crate::ids::COORDINATOR_ID) or [`TOOL_ID`](crate::ids::TOOL_ID) |
//! | 8 | 8 | run tag ([`RunId::tag`](crate::ids::RunId::tag)) |
//! | 16 | 8 | sender instance ([`Member`](crate::ids::Member)) |
//! | 24 | 8 | sequence number: per sender instance and channel, from 0, no gaps |
//! | 32 | 4 | body length |
//! | 36 | 4 | reserved, 0 |
//! | 40 | body length | body (layout per kind, below) |
//! | 40 + len | 16 | MAC: SipHash-2-4-128 of bytes 0 … 40 + len, keyed with the first 16 bytes of the run's secret |
//!
//! Bodies: `Up` (72 bytes) step u64, stage u32, reserved u32 (0), t, q₀, q₁, a₀, a₁, b₀, b₁;
//! `Down` (48) step u64, stage u32, robot u32, a₀, a₁, b₀, b₁; `Record` (72) step u64, len u32
//! (≤ 6), reserved u32 (0), t, state₀ … state₅; `Force` (48, real time: the coordinator's
//! command to one robot) tick u64, robot u32, reserved u32 (0), t, t_data, g₀, g₁; `Status` and
//! `Control` bincode (standard configuration) of [`Status`] and [`Control`], at most
//! [`MAX_BLOB`] bytes.
//!
//! [`Codec::open`] checks, in this order, the length against the header, magic, version, kind,
//! reserved bytes, the run tag, the MAC, and the body's layout; a failure is a [`WireError`]
//! (the receiver adds who sent it), never a panic, whatever the bytes.

use serde::{de::DeserializeOwned, Serialize};
use siphasher::sip128::SipHasher24;

use crate::protocol::agent_to_coordinator::{RecMsg, Status, UpMsg, RECORD_STATE_MAX};
use crate::protocol::coordinator_to_agent::{Control, DownMsg, ForceFrame};
use crate::secret::RunSecret;

/// Version of this layout (2: the start names every admitted process's pid; 3: the MAC is
/// SipHash-2-4-128).
pub const WIRE_VERSION: u8 = 3;
/// Magic bytes of every frame.
pub const MAGIC: [u8; 2] = *b"FM";
/// Header length.
pub const HEADER_LEN: usize = 40;
/// MAC length.
pub const MAC_LEN: usize = 16;
/// Longest variable body (status and control blobs).
pub const MAX_BLOB: usize = 2048;
/// Body length of an uplink.
pub const UP_LEN: usize = 72;
/// Body length of a downlink.
pub const DOWN_LEN: usize = 48;
/// Body length of a step record.
pub const RECORD_LEN: usize = 72;
/// Body length of a real-time force command.
pub const FORCE_LEN: usize = 48;
/// Longest frame of a fixed-size kind (what the stage and record channels must carry).
pub const MAX_SMALL_FRAME: usize = HEADER_LEN + UP_LEN + MAC_LEN;
/// Longest frame of any kind.
pub const MAX_FRAME: usize = HEADER_LEN + MAX_BLOB + MAC_LEN;

/// What a frame carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Kind {
    /// A stage uplink.
    Up = 1,
    /// A stage downlink.
    Down = 2,
    /// A step record.
    Record = 3,
    /// An agent's (or tool's) status blob.
    Status = 4,
    /// The coordinator's control blob.
    Control = 5,
    /// The coordinator's timestamped force command to one robot (real time).
    Force = 6,
}

impl Kind {
    fn from_u8(b: u8) -> Option<Self> {
        Some(match b {
            1 => Kind::Up,
            2 => Kind::Down,
            3 => Kind::Record,
            4 => Kind::Status,
            5 => Kind::Control,
            6 => Kind::Force,
            _ => return None,
        })
    }

    /// The body length of a fixed-size kind.
    fn fixed_len(self) -> Option<usize> {
        match self {
            Kind::Up => Some(UP_LEN),
            Kind::Down => Some(DOWN_LEN),
            Kind::Record => Some(RECORD_LEN),
            Kind::Force => Some(FORCE_LEN),
            Kind::Status | Kind::Control => None,
        }
    }
}

/// The header of a frame that passed every check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    /// What it carries.
    pub kind: Kind,
    /// Sender id.
    pub sender: u32,
    /// The sender's instance.
    pub instance: u64,
    /// Sequence number on its channel.
    pub seq: u64,
}

/// Why bytes are not a frame of this run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    /// Shorter than a header and a MAC.
    #[error("{len} bytes are too short for a frame ({} at least)", HEADER_LEN + MAC_LEN)]
    TooShort {
        /// Bytes received.
        len: usize,
    },
    /// Not a frame of this program.
    #[error("bad magic {0:02x?}")]
    Magic([u8; 2]),
    /// Another wire version.
    #[error("wire version {got}, this program speaks {WIRE_VERSION}")]
    Version {
        /// The frame's version.
        got: u8,
    },
    /// An unknown kind byte.
    #[error("unknown frame kind {0}")]
    Kind(u8),
    /// Reserved bytes not zero.
    #[error("reserved header bytes are not zero")]
    Reserved,
    /// The declared body length disagrees with the bytes.
    #[error("the header declares {declared} body bytes, the frame holds {actual}")]
    Length {
        /// Declared.
        declared: usize,
        /// Present.
        actual: usize,
    },
    /// Another run's frame.
    #[error("a frame of another run (tag {got:016x}, this run {want:016x})")]
    RunTag {
        /// The frame's tag.
        got: u64,
        /// This run's.
        want: u64,
    },
    /// The MAC does not verify: forged, corrupted, or sent with another secret.
    #[error("the MAC does not verify (forged, corrupted, or sent without this run's secret)")]
    Mac,
    /// The kind was not the one expected on this channel.
    #[error("a {got:?} frame where a {want:?} frame was expected")]
    Unexpected {
        /// Received.
        got: Kind,
        /// Expected.
        want: Kind,
    },
    /// The body does not parse.
    #[error("malformed {kind:?} body: {reason}")]
    Body {
        /// Its kind.
        kind: Kind,
        /// Why.
        reason: String,
    },
    /// A value too large to encode.
    #[error("a {kind:?} body of {len} bytes exceeds {MAX_BLOB}")]
    TooLarge {
        /// Its kind.
        kind: Kind,
        /// Its length.
        len: usize,
    },
}

impl WireError {
    /// Whether the frame's MAC verified before this error was found: a member of the run sent
    /// it malformed (a protocol error of that member). Otherwise no member vouches for the
    /// frame — forged, corrupted, of another run or another program — and a receiver ignores
    /// it, so that nobody without the run's secret can disturb the run.
    pub fn verified(&self) -> bool {
        matches!(self, WireError::Unexpected { .. } | WireError::Body { .. })
    }
}

/// The sender a frame claims (bytes 4 … 8), unchecked: for naming what was ignored.
pub fn claimed_sender(frame: &[u8]) -> Option<u32> {
    (frame.len() >= 8).then(|| le_u32(frame, 4))
}

/// Encodes and checks the frames of one run for one sender: holds the run's tag and secret and
/// the sender's identity. Encoding writes into a caller-owned buffer (no allocation once it has
/// grown to [`MAX_FRAME`]).
#[derive(Clone)]
pub struct Codec {
    run_tag: u64,
    mac: SipHasher24,
    sender: u32,
    instance: u64,
}

fn le_u32(b: &[u8], at: usize) -> u32 {
    let mut a = [0u8; 4];
    a.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(a)
}

fn le_u64(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

fn le_f64(b: &[u8], at: usize) -> f64 {
    f64::from_bits(le_u64(b, at))
}

fn pairs<const N: usize>(b: &[u8], at: usize) -> [f64; N] {
    let mut v = [0.0; N];
    for (i, x) in v.iter_mut().enumerate() {
        *x = le_f64(b, at + 8 * i);
    }
    v
}

fn bincode_config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_BLOB>()
}

/// Without the key: a codec in a log line must not carry the run's secret.
impl core::fmt::Debug for Codec {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Codec")
            .field("run_tag", &format_args!("{:016x}", self.run_tag))
            .field("sender", &self.sender)
            .field("instance", &format_args!("{:016x}", self.instance))
            .finish_non_exhaustive()
    }
}

/// The MAC of every frame: SipHash-2-4 with its 128-bit output, keyed with the first 16 bytes
/// of the run's secret. A keyed PRF made for short inputs: 200 ns to encode, MAC, open and
/// verify an uplink frame where keyed BLAKE3 took 374 ns (`--example wire_cost`, one session);
/// a 10-agent Method II run went from 1.18x to 1.10x the time of the runtime before
/// authentication (docs/runtime-scaling.md). A forger without the secret passes with probability 2⁻⁶⁴
/// per frame at the least (the 64-bit variant's analysed bound): beyond reach of a process that
/// can try millions a second.
fn frame_mac_key(secret: &RunSecret) -> SipHasher24 {
    let mut key = [0u8; 16];
    key.copy_from_slice(&secret.bytes()[..16]);
    SipHasher24::new_with_key(&key)
}

impl Codec {
    /// The codec of `sender` (instance `instance`) in the run with tag `run_tag` and `secret`.
    pub fn new(run_tag: u64, secret: &RunSecret, sender: u32, instance: u64) -> Self {
        Self { run_tag, mac: frame_mac_key(secret), sender, instance }
    }

    fn mac(&self, bytes: &[u8]) -> [u8; MAC_LEN] {
        self.mac.hash(bytes).as_bytes()
    }

    /// Starts a frame of `kind` with sequence number `seq` in `out` (cleared), leaving room for
    /// the body; [`Codec::seal`] finishes it.
    fn begin(&self, kind: Kind, seq: u64, out: &mut Vec<u8>) {
        out.clear();
        out.extend_from_slice(&MAGIC);
        out.push(WIRE_VERSION);
        out.push(kind as u8);
        out.extend_from_slice(&self.sender.to_le_bytes());
        out.extend_from_slice(&self.run_tag.to_le_bytes());
        out.extend_from_slice(&self.instance.to_le_bytes());
        out.extend_from_slice(&seq.to_le_bytes());
        out.extend_from_slice(&[0u8; 8]); // body length, reserved: set by seal
    }

    fn seal(&self, out: &mut Vec<u8>) {
        let len = (out.len() - HEADER_LEN) as u32;
        out[32..36].copy_from_slice(&len.to_le_bytes());
        let mac = self.mac(out);
        out.extend_from_slice(&mac);
    }

    fn put_f64s(out: &mut Vec<u8>, v: &[f64]) {
        for x in v {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// An uplink frame.
    pub fn up(&self, seq: u64, m: &UpMsg, out: &mut Vec<u8>) {
        self.begin(Kind::Up, seq, out);
        out.extend_from_slice(&m.step.to_le_bytes());
        out.extend_from_slice(&m.stage.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        Self::put_f64s(out, &[m.t, m.q[0], m.q[1], m.a[0], m.a[1], m.b[0], m.b[1]]);
        self.seal(out);
    }

    /// A downlink frame.
    pub fn down(&self, seq: u64, m: &DownMsg, out: &mut Vec<u8>) {
        self.begin(Kind::Down, seq, out);
        out.extend_from_slice(&m.step.to_le_bytes());
        out.extend_from_slice(&m.stage.to_le_bytes());
        out.extend_from_slice(&m.robot.to_le_bytes());
        Self::put_f64s(out, &[m.a[0], m.a[1], m.b[0], m.b[1]]);
        self.seal(out);
    }

    /// A step-record frame.
    pub fn record(&self, seq: u64, m: &RecMsg, out: &mut Vec<u8>) {
        self.begin(Kind::Record, seq, out);
        out.extend_from_slice(&m.step.to_le_bytes());
        out.extend_from_slice(&m.len.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        Self::put_f64s(out, &[m.t]);
        Self::put_f64s(out, &m.state);
        self.seal(out);
    }

    /// A real-time force-command frame.
    pub fn force(&self, seq: u64, m: &ForceFrame, out: &mut Vec<u8>) {
        self.begin(Kind::Force, seq, out);
        out.extend_from_slice(&m.tick.to_le_bytes());
        out.extend_from_slice(&m.robot.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        Self::put_f64s(out, &[m.t, m.t_data, m.g[0], m.g[1]]);
        self.seal(out);
    }

    fn blob<T: Serialize>(&self, kind: Kind, seq: u64, v: &T, out: &mut Vec<u8>) -> Result<(), WireError> {
        let body = bincode::serde::encode_to_vec(v, bincode::config::standard())
            .map_err(|e| WireError::Body { kind, reason: e.to_string() })?;
        if body.len() > MAX_BLOB {
            return Err(WireError::TooLarge { kind, len: body.len() });
        }
        self.begin(kind, seq, out);
        out.extend_from_slice(&body);
        self.seal(out);
        Ok(())
    }

    /// A status frame.
    pub fn status(&self, seq: u64, s: &Status, out: &mut Vec<u8>) -> Result<(), WireError> {
        self.blob(Kind::Status, seq, s, out)
    }

    /// A control frame.
    pub fn control(&self, seq: u64, c: &Control, out: &mut Vec<u8>) -> Result<(), WireError> {
        self.blob(Kind::Control, seq, c, out)
    }

    /// Checks a frame (length, magic, version, kind, reserved bytes, run tag, MAC) and returns
    /// its header and body.
    pub fn open<'b>(&self, frame: &'b [u8]) -> Result<(Header, &'b [u8]), WireError> {
        if frame.len() < HEADER_LEN + MAC_LEN {
            return Err(WireError::TooShort { len: frame.len() });
        }
        if frame[0..2] != MAGIC {
            return Err(WireError::Magic([frame[0], frame[1]]));
        }
        if frame[2] != WIRE_VERSION {
            return Err(WireError::Version { got: frame[2] });
        }
        let kind = Kind::from_u8(frame[3]).ok_or(WireError::Kind(frame[3]))?;
        if le_u32(frame, 36) != 0 {
            return Err(WireError::Reserved);
        }
        let declared = le_u32(frame, 32) as usize;
        let actual = frame.len() - HEADER_LEN - MAC_LEN;
        if declared != actual {
            return Err(WireError::Length { declared, actual });
        }
        match kind.fixed_len() {
            Some(n) if n != declared => return Err(WireError::Length { declared: n, actual: declared }),
            None if declared > MAX_BLOB => return Err(WireError::TooLarge { kind, len: declared }),
            _ => {}
        }
        let tag = le_u64(frame, 8);
        if tag != self.run_tag {
            return Err(WireError::RunTag { got: tag, want: self.run_tag });
        }
        let (signed, mac) = frame.split_at(HEADER_LEN + declared);
        let want = self.mac(signed);
        // Constant-time comparison.
        let diff = want.iter().zip(mac).fold(0u8, |acc, (a, b)| acc | (a ^ b));
        if diff != 0 {
            return Err(WireError::Mac);
        }
        let header =
            Header { kind, sender: le_u32(frame, 4), instance: le_u64(frame, 16), seq: le_u64(frame, 24) };
        Ok((header, &frame[HEADER_LEN..HEADER_LEN + declared]))
    }

    fn open_kind<'b>(&self, frame: &'b [u8], want: Kind) -> Result<(Header, &'b [u8]), WireError> {
        let (h, body) = self.open(frame)?;
        if h.kind != want {
            return Err(WireError::Unexpected { got: h.kind, want });
        }
        Ok((h, body))
    }

    /// Decodes an uplink frame.
    pub fn open_up(&self, frame: &[u8]) -> Result<(Header, UpMsg), WireError> {
        let (h, b) = self.open_kind(frame, Kind::Up)?;
        if le_u32(b, 12) != 0 {
            return Err(WireError::Body { kind: Kind::Up, reason: "reserved bytes are not zero".into() });
        }
        let [t, q0, q1, a0, a1, b0, b1] = pairs::<7>(b, 16);
        Ok((h, UpMsg { step: le_u64(b, 0), stage: le_u32(b, 8), t, q: [q0, q1], a: [a0, a1], b: [b0, b1] }))
    }

    /// Decodes a downlink frame.
    pub fn open_down(&self, frame: &[u8]) -> Result<(Header, DownMsg), WireError> {
        let (h, b) = self.open_kind(frame, Kind::Down)?;
        let [a0, a1, b0, b1] = pairs::<4>(b, 16);
        Ok((
            h,
            DownMsg {
                step: le_u64(b, 0),
                stage: le_u32(b, 8),
                robot: le_u32(b, 12),
                a: [a0, a1],
                b: [b0, b1],
            },
        ))
    }

    /// Decodes a step-record frame.
    pub fn open_record(&self, frame: &[u8]) -> Result<(Header, RecMsg), WireError> {
        let (h, b) = self.open_kind(frame, Kind::Record)?;
        let len = le_u32(b, 8);
        if len as usize > RECORD_STATE_MAX {
            return Err(WireError::Body {
                kind: Kind::Record,
                reason: format!("{len} state entries, at most {RECORD_STATE_MAX}"),
            });
        }
        if le_u32(b, 12) != 0 {
            return Err(WireError::Body { kind: Kind::Record, reason: "reserved bytes are not zero".into() });
        }
        Ok((h, RecMsg { step: le_u64(b, 0), len, t: le_f64(b, 16), state: pairs::<RECORD_STATE_MAX>(b, 24) }))
    }

    /// Decodes a real-time force-command frame.
    pub fn open_force(&self, frame: &[u8]) -> Result<(Header, ForceFrame), WireError> {
        let (h, b) = self.open_kind(frame, Kind::Force)?;
        if le_u32(b, 12) != 0 {
            return Err(WireError::Body { kind: Kind::Force, reason: "reserved bytes are not zero".into() });
        }
        let [t, t_data, g0, g1] = pairs::<4>(b, 16);
        Ok((h, ForceFrame { tick: le_u64(b, 0), robot: le_u32(b, 8), t, t_data, g: [g0, g1] }))
    }

    fn open_blob<T: DeserializeOwned>(&self, frame: &[u8], kind: Kind) -> Result<(Header, T), WireError> {
        let (h, b) = self.open_kind(frame, kind)?;
        let (v, used): (T, usize) = bincode::serde::decode_from_slice(b, bincode_config())
            .map_err(|e| WireError::Body { kind, reason: e.to_string() })?;
        if used != b.len() {
            return Err(WireError::Body { kind, reason: format!("{} trailing bytes", b.len() - used) });
        }
        Ok((h, v))
    }

    /// Decodes a status frame.
    pub fn open_status(&self, frame: &[u8]) -> Result<(Header, Status), WireError> {
        self.open_blob(frame, Kind::Status)
    }

    /// Decodes a control frame.
    pub fn open_control(&self, frame: &[u8]) -> Result<(Header, Control), WireError> {
        self.open_blob(frame, Kind::Control)
    }
}

/// Per-channel sequence numbers: the next number to send, and on the receiving side the next
/// number expected from each sender instance. A frame whose number is not the next one was
/// lost, reordered or replayed.
#[derive(Debug, Clone, Default)]
pub struct Sequence {
    next: u64,
}

impl Sequence {
    /// A sequence whose next number is `next`.
    pub fn starting_at(next: u64) -> Self {
        Self { next }
    }

    /// The number for the next frame sent (and advances).
    pub fn take(&mut self) -> u64 {
        let s = self.next;
        self.next += 1;
        s
    }

    /// Accepts `seq` if it is the next one expected (and advances); otherwise says what was
    /// expected.
    pub fn accept(&mut self, seq: u64) -> Result<(), u64> {
        if seq == self.next {
            self.next += 1;
            Ok(())
        } else {
            Err(self.next)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::agent_to_coordinator::Hello;

    fn codec(sender: u32) -> Codec {
        Codec::new(0xfeed, &RunSecret::from_bytes([7; 32]), sender, 0xabc)
    }

    #[test]
    fn every_kind_round_trips() {
        let c = codec(2);
        let mut f = Vec::new();
        let up = UpMsg {
            step: 5,
            stage: 3,
            t: 0.125,
            q: [1.0, -2.0],
            a: [f64::MIN_POSITIVE, 3.5],
            b: [-0.0, 9e300],
        };
        c.up(7, &up, &mut f);
        assert_eq!(f.len(), MAX_SMALL_FRAME);
        let (h, got) = c.open_up(&f).unwrap();
        assert_eq!((h.kind, h.sender, h.instance, h.seq), (Kind::Up, 2, 0xabc, 7));
        assert_eq!(got, up);
        assert_eq!(got.b[0].to_bits(), (-0.0f64).to_bits(), "bits are kept");
        let down = DownMsg { step: 1, stage: 0, robot: 2, a: [0.5, 0.25], b: [1e-300, -7.0] };
        c.down(0, &down, &mut f);
        assert_eq!(c.open_down(&f).unwrap().1, down);
        let rec = RecMsg { step: 9, t: 0.009, len: 5, state: [1.0, 2.0, 3.0, 4.0, 0.5, 0.0] };
        c.record(1, &rec, &mut f);
        assert_eq!(c.open_record(&f).unwrap().1, rec);
        let force = ForceFrame { tick: 3, robot: 2, t: 0.25, t_data: 0.249, g: [-1.5, 2e-9] };
        c.force(4, &force, &mut f);
        assert_eq!(c.open_force(&f).unwrap().1, force);
        assert!(matches!(c.open_down(&f), Err(WireError::Unexpected { got: Kind::Force, want: Kind::Down })));
        let st = Status::Hello(Hello {
            robot: 2,
            name: "C".into(),
            pid: 42,
            instance: 0xabc,
            protocol: 3,
            scenario_hash: 0xdead_beef,
            method: "lagrange".into(),
        });
        c.status(2, &st, &mut f).unwrap();
        assert_eq!(c.open_status(&f).unwrap().1, st);
        let ctl = Control::Stop { ok: false, reason: "x".repeat(100) };
        c.control(3, &ctl, &mut f).unwrap();
        assert_eq!(c.open_control(&f).unwrap().1, ctl);
        assert!(matches!(
            c.control(4, &Control::Stop { ok: false, reason: "y".repeat(3000) }, &mut f),
            Err(WireError::TooLarge { .. })
        ));
    }

    #[test]
    fn every_field_is_checked() {
        let c = codec(1);
        let mut good = Vec::new();
        c.up(0, &UpMsg::default(), &mut good);
        let flip = |at: usize| {
            let mut f = good.clone();
            f[at] ^= 0x40;
            f
        };
        assert!(matches!(c.open(&good[..20]), Err(WireError::TooShort { len: 20 })));
        assert!(matches!(c.open(&flip(0)), Err(WireError::Magic(_))));
        assert!(matches!(c.open(&flip(2)), Err(WireError::Version { .. })));
        assert!(matches!(c.open(&flip(3)), Err(WireError::Kind(_))));
        assert!(matches!(c.open(&flip(37)), Err(WireError::Reserved)));
        assert!(matches!(c.open(&flip(33)), Err(WireError::Length { .. })));
        assert!(matches!(c.open(&flip(9)), Err(WireError::RunTag { .. })));
        for at in [4, 17, 25, 40, 60, good.len() - 1] {
            assert_eq!(c.open(&flip(at)).unwrap_err(), WireError::Mac, "byte {at}");
        }
        let other = Codec::new(0xfeed, &RunSecret::from_bytes([8; 32]), 1, 0xabc);
        assert_eq!(other.open(&good).unwrap_err(), WireError::Mac, "another secret");
        let mut longer = good.clone();
        longer.insert(50, 0);
        assert!(matches!(c.open(&longer), Err(WireError::Length { .. })));
        assert!(matches!(c.open_down(&good), Err(WireError::Unexpected { got: Kind::Up, want: Kind::Down })));
    }

    #[test]
    fn a_record_claiming_too_many_entries_is_refused() {
        let c = codec(0);
        let mut f = Vec::new();
        c.record(0, &RecMsg { len: 7, ..RecMsg::default() }, &mut f);
        assert!(matches!(c.open_record(&f), Err(WireError::Body { kind: Kind::Record, .. })));
    }

    #[test]
    fn sequences_detect_gaps_and_replays() {
        let mut s = Sequence::default();
        assert_eq!(s.take(), 0);
        assert_eq!(s.take(), 1);
        let mut r = Sequence::default();
        assert_eq!(r.accept(0), Ok(()));
        assert_eq!(r.accept(0), Err(1), "a replay");
        assert_eq!(r.accept(2), Err(1), "a gap");
        assert_eq!(r.accept(1), Ok(()));
    }
}
