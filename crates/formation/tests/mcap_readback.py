"""Reads a recording of `formation export --mcap` back with independent readers and checks it.

    python3 mcap_readback.py RECORDING.mcap RUN_DIR

Readers: the `mcap` package (PyPI, the MCAP project's own Python reader) for the file, and
`foxglove-schemas-protobuf` (PyPI, Foxglove's published protobuf classes) for the messages and
as the reference for the schemas. `.ci/run` installs both, pinned.

Checks, each an assertion that names what differs:
- channels, schema names and encodings (protobuf schemas, protobuf messages);
- every Foxglove schema in the file is the published one: each message of its FileDescriptorSet
  has the fields (name, number, label, type, type name) and enums of the published descriptor;
- every robot's position at every row of /robots and /tf equals trajectory.csv's, exactly, at
  the row's time; headings as the pose's yaw where the CSV has them;
- /metrics: formation error and rcond equal the CSV's (decoded with the file's own schema);
- the failure of a failed run is one ERROR log message at its time;
- the scenario file and summary.json are attached byte for byte.
"""

import csv
import importlib
import json
import math
import sys

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

FOXGLOVE = {
    "/robots": "foxglove.PosesInFrame",
    "/tf": "foxglove.FrameTransforms",
    "/formation": "foxglove.SceneUpdate",
    "/world": "foxglove.SceneUpdate",
    "/events": "foxglove.Log",
}


def shape(msg):
    """A DescriptorProto without json_name (which only some generators fill in), comparable."""
    return (
        msg.name,
        sorted((f.name, f.number, f.label, f.type, f.type_name) for f in msg.field),
        sorted((e.name, [(v.name, v.number) for v in e.value]) for e in msg.enum_type),
        sorted(shape(m) for m in msg.nested_type),
    )


def published(file_name):
    """The published descriptor of a .proto file: Foxglove's package, or protobuf's own."""
    if file_name.startswith("foxglove/"):
        importlib.import_module("foxglove_schemas_protobuf." + file_name[len("foxglove/"):-len(".proto")] + "_pb2")
    else:
        importlib.import_module("google.protobuf." + file_name.split("/")[-1][:-len(".proto")] + "_pb2")
    proto = descriptor_pb2.FileDescriptorProto()
    descriptor_pool.Default().FindFileByName(file_name).CopyToProto(proto)
    return proto


def check_schema(name, data):
    fds = descriptor_pb2.FileDescriptorSet.FromString(data)
    files = {f.name: f for f in fds.file}
    want_file = "foxglove/" + name.split(".")[1] + ".proto"
    assert want_file in files, f"{name}: no {want_file} in its FileDescriptorSet ({sorted(files)})"
    for f in fds.file:
        ref = published(f.name)
        assert f.package == ref.package, f"{name}: {f.name} package {f.package} != {ref.package}"
        got = sorted(shape(m) for m in f.message_type)
        want = sorted(shape(m) for m in ref.message_type)
        assert got == want, f"{name}: {f.name} differs from the published definition:\n{got}\nvs\n{want}"
        assert sorted(f.dependency) == sorted(ref.dependency), f"{name}: {f.name} imports differ"


def num(cell):
    return math.nan if cell == "" else float(cell)


def same(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == b


def main(path, run_dir):
    with open(f"{run_dir}/trajectory.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, rows = rows[0], [[num(c) for c in r] for r in rows[1:] if r]
    names = [h[:-2] for h in header if h.endswith(".x")]
    n = len(names)
    phi = [header.index(f"{name}.phi") if f"{name}.phi" in header else None for name in names]
    summary = json.load(open(f"{run_dir}/summary.json"))

    from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from foxglove_schemas_protobuf.Log_pb2 import Log

    with open(path, "rb") as f:
        reader = make_reader(f)
        s = reader.get_summary()
        topics = {c.topic: c for c in s.channels.values()}
        assert set(topics) == set(FOXGLOVE) | {"/metrics"}, sorted(topics)
        for topic, c in topics.items():
            schema = s.schemas[c.schema_id]
            assert c.message_encoding == "protobuf", (topic, c.message_encoding)
            assert schema.encoding == "protobuf", (topic, schema.encoding)
            if topic in FOXGLOVE:
                assert schema.name == FOXGLOVE[topic], (topic, schema.name)
                check_schema(schema.name, schema.data)
        metrics_schema = s.schemas[topics["/metrics"].schema_id]
        assert metrics_schema.name == "formation.Metrics"
        fds = descriptor_pb2.FileDescriptorSet.FromString(metrics_schema.data)
        pool = descriptor_pool.DescriptorPool()
        for fd in fds.file:
            pool.Add(fd)
        Metrics = message_factory.GetMessageClass(pool.FindMessageTypeByName("formation.Metrics"))

        decode = {"/robots": PosesInFrame, "/tf": FrameTransforms, "/formation": SceneUpdate,
                  "/world": SceneUpdate, "/events": Log, "/metrics": Metrics}
        by_topic = {t: [] for t in decode}
        for _, channel, message in reader.iter_messages(log_time_order=True):
            by_topic[channel.topic].append((message.log_time, decode[channel.topic].FromString(message.data)))

        assert len(by_topic["/robots"]) == len(rows), f"/robots: {len(by_topic['/robots'])} messages, {len(rows)} rows"
        assert len(by_topic["/tf"]) == len(rows) and len(by_topic["/metrics"]) == len(rows)
        for k, row in enumerate(rows):
            t_ns = round(row[0] * 1e9)
            log_time, poses = by_topic["/robots"][k]
            assert log_time == t_ns, f"row {k}: log time {log_time} != {t_ns}"
            assert poses.timestamp.seconds * 10**9 + poses.timestamp.nanos == t_ns
            assert poses.frame_id == "world" and len(poses.poses) == n
            _, tf = by_topic["/tf"][k]
            assert [x.child_frame_id for x in tf.transforms] == names
            for r in range(n):
                x, y = row[1 + 4 * r], row[2 + 4 * r]
                p = poses.poses[r].position
                assert (p.x, p.y, p.z) == (x, y, 0.0), f"row {k}, robot {names[r]}: pose {p} != ({x}, {y})"
                tr = tf.transforms[r].translation
                assert (tr.x, tr.y) == (x, y), f"row {k}, robot {names[r]}: transform {tr} != ({x}, {y})"
                if phi[r] is not None and not math.isnan(row[phi[r]]):
                    q = poses.poses[r].orientation
                    yaw = 2 * math.atan2(q.z, q.w)
                    d = (yaw - row[phi[r]] + math.pi) % (2 * math.pi) - math.pi
                    assert abs(d) < 1e-12, f"row {k}, robot {names[r]}: yaw {yaw} != heading {row[phi[r]]}"
            _, m = by_topic["/metrics"][k]
            assert same(m.formation_error, row[1 + 4 * n]), (k, m.formation_error, row[1 + 4 * n])
            assert same(m.rcond, row[2 + 4 * n]), (k, m.rcond, row[2 + 4 * n])
            assert m.residual >= 0.0

        assert by_topic["/world"], "no /world scene"
        entities = {e.id for e in by_topic["/world"][0][1].entities}
        assert {"obstacles", "target"} <= entities, entities
        if summary["parameters"]["scenario"] and summary["parameters"]["scenario"].get("formation"):
            assert by_topic["/formation"], "no /formation scene"
        events = by_topic["/events"]
        if summary["status"] == "completed":
            assert not events, events
        else:
            assert len(events) == 1, events
            log = events[0][1]
            assert log.level == Log.ERROR and log.message == summary["error"]["message"], log
            t = summary["error"]["t"]
            assert abs(log.timestamp.seconds + log.timestamp.nanos * 1e-9 - t) < 1e-9, (log.timestamp, t)

        attachments = {a.name: a for a in reader.iter_attachments()}
        scenario = summary["file"]
        assert attachments[scenario.split("/")[-1]].data == open(scenario, "rb").read()
        assert attachments["summary.json"].data == open(f"{run_dir}/summary.json", "rb").read()
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["formation"]["status"] == summary["status"], meta
    print(f"ok: {path}: {len(rows)} rows × {n} robots, schemas as published")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
