//! The protobuf wire format, as much as the MCAP recording writes: varints, doubles, strings
//! and nested messages (<https://protobuf.dev/programming-guides/encoding/>). Every field is
//! written, defaults included (valid protobuf; readers take the value either way).

/// A message being encoded.
#[derive(Debug, Default, Clone)]
pub(crate) struct Msg(pub Vec<u8>);

const VARINT: u32 = 0;
const I64: u32 = 1;
const LEN: u32 = 2;

impl Msg {
    fn varint(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.0.push((v as u8) | 0x80);
            v >>= 7;
        }
        self.0.push(v as u8);
    }

    fn key(&mut self, field: u32, wire: u32) {
        self.varint(u64::from(field << 3 | wire));
    }

    /// `double` field.
    pub fn double(&mut self, field: u32, v: f64) -> &mut Self {
        self.key(field, I64);
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// `int64`, `int32` (non-negative here), `uint32`, `bool` or enum field.
    pub fn uint(&mut self, field: u32, v: u64) -> &mut Self {
        self.key(field, VARINT);
        self.varint(v);
        self
    }

    /// `string` or `bytes` field.
    pub fn bytes(&mut self, field: u32, v: &[u8]) -> &mut Self {
        self.key(field, LEN);
        self.varint(v.len() as u64);
        self.0.extend_from_slice(v);
        self
    }

    /// `string` field.
    pub fn string(&mut self, field: u32, v: &str) -> &mut Self {
        self.bytes(field, v.as_bytes())
    }

    /// Embedded message field.
    pub fn message(&mut self, field: u32, m: &Msg) -> &mut Self {
        self.bytes(field, &m.0)
    }

    /// Embedded message field, built by `f`.
    pub fn with(&mut self, field: u32, f: impl FnOnce(&mut Msg)) -> &mut Self {
        let mut m = Msg::default();
        f(&mut m);
        self.message(field, &m)
    }
}

/// `google.protobuf.Timestamp` of simulated time `t` (seconds since the run's start).
pub(crate) fn timestamp(t: f64) -> Msg {
    let ns = nanos(t);
    let mut m = Msg::default();
    m.uint(1, ns / 1_000_000_000).uint(2, ns % 1_000_000_000);
    m
}

/// `t` seconds (≥ 0) in whole nanoseconds.
pub(crate) fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

/// `foxglove.Vector3` / `foxglove.Point3` (the same layout).
pub(crate) fn vec3(x: f64, y: f64, z: f64) -> Msg {
    let mut m = Msg::default();
    m.double(1, x).double(2, y).double(3, z);
    m
}

/// `foxglove.Quaternion` of a rotation by `yaw` about z.
pub(crate) fn yaw(yaw: f64) -> Msg {
    let (s, c) = (0.5 * yaw).sin_cos();
    let mut m = Msg::default();
    m.double(1, 0.0).double(2, 0.0).double(3, s).double(4, c);
    m
}

/// `foxglove.Pose` at (x, y, 0) turned by `heading` (identity without one).
pub(crate) fn pose(x: f64, y: f64, heading: f64) -> Msg {
    let mut m = Msg::default();
    m.message(1, &vec3(x, y, 0.0)).message(2, &yaw(if heading.is_finite() { heading } else { 0.0 }));
    m
}

/// `foxglove.Color`.
pub(crate) fn color(r: f64, g: f64, b: f64, a: f64) -> Msg {
    let mut m = Msg::default();
    m.double(1, r).double(2, g).double(3, b).double(4, a);
    m
}

/// A `FileDescriptorProto` field (`google/protobuf/descriptor.proto`): name, number,
/// LABEL_OPTIONAL, type, and the type name of a message field.
fn field_descriptor(name: &str, number: u64, kind: u64, type_name: Option<&str>) -> Msg {
    let mut f = Msg::default();
    f.string(1, name).uint(3, number).uint(4, 1).uint(5, kind);
    if let Some(t) = type_name {
        f.string(6, t);
    }
    f.string(10, name);
    f
}

/// FieldDescriptorProto types.
const TYPE_DOUBLE: u64 = 1;
const TYPE_INT64: u64 = 3;
const TYPE_INT32: u64 = 5;
const TYPE_MESSAGE: u64 = 11;

/// A proto3 file with one message of `fields` (name, number, type, message type name).
fn file_descriptor(name: &str, package: &str, deps: &[&str], message: &str, fields: &[Msg]) -> Msg {
    let mut d = Msg::default();
    d.string(1, message);
    for f in fields {
        d.message(2, f);
    }
    let mut file = Msg::default();
    file.string(1, name).string(2, package);
    for dep in deps {
        file.string(3, dep);
    }
    file.message(4, &d).string(12, "proto3");
    file
}

/// The `FileDescriptorSet` of `formation.Metrics`, the recording's numeric series:
///
/// ```proto
/// syntax = "proto3";
/// package formation;
/// import "google/protobuf/timestamp.proto";
/// message Metrics {
///   google.protobuf.Timestamp timestamp = 1;
///   double formation_error = 2;  // (7.4), m
///   double residual = 3;         // ‖C(q, t)‖₂
///   double rcond = 4;            // NaN when the method factors nothing
/// }
/// ```
pub(crate) fn metrics_descriptor_set() -> Vec<u8> {
    let timestamp = file_descriptor(
        "google/protobuf/timestamp.proto",
        "google.protobuf",
        &[],
        "Timestamp",
        &[field_descriptor("seconds", 1, TYPE_INT64, None), field_descriptor("nanos", 2, TYPE_INT32, None)],
    );
    let metrics = file_descriptor(
        "formation/Metrics.proto",
        "formation",
        &["google/protobuf/timestamp.proto"],
        "Metrics",
        &[
            field_descriptor("timestamp", 1, TYPE_MESSAGE, Some(".google.protobuf.Timestamp")),
            field_descriptor("formation_error", 2, TYPE_DOUBLE, None),
            field_descriptor("residual", 3, TYPE_DOUBLE, None),
            field_descriptor("rcond", 4, TYPE_DOUBLE, None),
        ],
    );
    let mut set = Msg::default();
    set.message(1, &timestamp).message(1, &metrics);
    set.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodings_match_the_protobuf_documentation() {
        // "150 in field 1" is 08 96 01; the string "testing" in field 2 is 12 07 74 65 73 74 69 6e 67.
        let mut m = Msg::default();
        m.uint(1, 150).string(2, "testing");
        assert_eq!(m.0, [0x08, 0x96, 0x01, 0x12, 0x07, b't', b'e', b's', b't', b'i', b'n', b'g']);
        let mut d = Msg::default();
        d.double(1, 1.0);
        assert_eq!(d.0, [0x09, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f]);
        let ts = timestamp(1.25);
        assert_eq!(ts.0, [0x08, 1, 0x10, 0x80, 0xe5, 0x9a, 0x77]);
    }
}
