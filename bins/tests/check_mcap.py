#!/usr/bin/env python3
"""Reads a run folder's run.mcap with the Python `mcap` library (an implementation independent of
the Rust writer) and checks it against the folder's log.json: channels and their schemas, message
counts, log times, and the values of the JSON-encoded channels. With `mcap-protobuf-support`
installed, the protobuf channels' transforms and log lines are decoded and checked too.

Usage: check_mcap.py RUN_DIR. Exit status 0 when every check holds; 1 with the failures listed;
77 when python's `mcap` cannot be imported (the caller reports the skip)."""

import json
import math
import sys
from pathlib import Path

try:
    from mcap.reader import make_reader
except ImportError as e:  # pragma: no cover - the caller turns 77 into a printed skip
    print(f"python's mcap cannot be imported ({e}): pip install mcap", file=sys.stderr)
    sys.exit(77)

try:
    from mcap_protobuf.decoder import DecoderFactory
except ImportError:
    DecoderFactory = None

MODES = {0: "idle", 1: "navigate", 2: "approach", 3: "contact", 4: "push", 5: "reorganize",
         6: "standstill", 255: "lost"}
SCENE_PERIOD_S = 1.0
FORCES_PERIOD_S = 0.1

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def ns(t):
    return int(round(t * 1e9))


def slots(times, period):
    """Indices of the samples that start a new period (the first one included)."""
    out, last = [], None
    for i, t in enumerate(times):
        s = math.floor(t / period)
        if s != last:
            out.append(i)
            last = s
    return out


def main(run_dir):
    log = json.loads((run_dir / "log.json").read_text())
    samples, events, header = log["samples"], log["events"], log["header"]
    times = [s["t"] for s in samples]
    # The run's start: its first sample or, if earlier, its first event (the robots' first
    # statuses come at t = 0, before the first sample).
    start = min([ns(times[0])] + [ns(e["t"]) for e in events]) if times else 0
    n = header["robots"]

    expected = {
        "/tf": ("foxglove.FrameTransforms", "protobuf", "protobuf", [ns(t) for t in times]),
        "/scene": ("foxglove.SceneUpdate", "protobuf", "protobuf",
                   [ns(times[i]) for i in slots(times, SCENE_PERIOD_S)]),
        "/forces": ("foxglove.SceneUpdate", "protobuf", "protobuf",
                    [ns(times[i]) for i in slots(times, FORCES_PERIOD_S)]),
        "/object": ("cotransport.ObjectState", "jsonschema", "json", [ns(t) for t in times]),
        "/wrench": ("cotransport.Wrench", "jsonschema", "json", [ns(t) for t in times]),
        "/events": ("foxglove.Log", "protobuf", "protobuf", sorted(ns(e["t"]) for e in events)),
        "/formation": ("cotransport.Event", "jsonschema", "json",
                       sorted(ns(e["t"]) for e in events if e["kind"] == "formation")),
        "/standstill": ("cotransport.Event", "jsonschema", "json",
                        sorted(ns(e["t"]) for e in events if e["kind"] == "safety")),
        "/run": ("cotransport.Run", "jsonschema", "json", [start]),
        "/outcome": ("cotransport.Outcome", "jsonschema", "json",
                     [max([ns(log["outcome"]["end_time"])] + [ns(t) for t in times[-1:]]
                          + [ns(e["t"]) for e in events])]),
    }
    for i in range(n):
        expected[f"/robot/{i}"] = ("cotransport.RobotState", "jsonschema", "json",
                                   [ns(t) for t in times])

    got_times = {}
    payloads = {}
    decoded = {}
    factories = [DecoderFactory()] if DecoderFactory else []
    with open(run_dir / "run.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=factories)
        summary = reader.get_summary()
        topics = {ch.topic: ch for ch in summary.channels.values()}
        check(set(topics) == set(expected),
              f"channels {sorted(topics)} != expected {sorted(expected)}")
        for topic, (schema, schema_enc, msg_enc, _) in expected.items():
            ch = topics.get(topic)
            if ch is None:
                continue
            sc = summary.schemas.get(ch.schema_id)
            check(sc is not None and sc.name == schema and sc.encoding == schema_enc,
                  f"{topic}: schema {sc and (sc.name, sc.encoding)} != {(schema, schema_enc)}")
            check(ch.message_encoding == msg_enc,
                  f"{topic}: message encoding {ch.message_encoding} != {msg_enc}")
            if sc is not None and schema_enc == "jsonschema":
                js = json.loads(sc.data)
                check(js.get("title") == schema and js.get("type") == "object",
                      f"{topic}: JSON schema title/type {js.get('title')}/{js.get('type')}")
                payloads.setdefault(topic, {"schema": js})
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            got_times.setdefault(channel.topic, []).append(message.log_time)
            check(message.publish_time == message.log_time,
                  f"{channel.topic}: publish time {message.publish_time} != log time")
            if channel.message_encoding == "json":
                payloads.setdefault(channel.topic, {}).setdefault("msgs", []).append(
                    json.loads(message.data))
        if factories:
            for schema, channel, message, proto in reader.iter_decoded_messages(
                    topics=["/tf", "/events"], log_time_order=False):
                decoded.setdefault(channel.topic, []).append(proto)
        stats = summary.statistics
        if times:
            check(stats.message_start_time == start,
                  f"start time {stats.message_start_time} != the run's start {start}")
        total = sum(len(v[3]) for v in expected.values())
        check(stats.message_count == total, f"message count {stats.message_count} != {total}")
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        run_meta = meta.get("cotransport.run", {})
        check(run_meta.get("scenario") == header["scenario"]
              and run_meta.get("seed") == str(header["seed"]),
              f"metadata cotransport.run = {run_meta}")

    for topic, (_, _, _, want) in expected.items():
        got = got_times.get(topic, [])
        check(len(got) == len(want), f"{topic}: {len(got)} messages, log.json gives {len(want)}")
        check(sorted(got) == want, f"{topic}: log times differ from log.json's")

    def close(a, b):
        return a == b or (isinstance(a, float) and isinstance(b, float) and abs(a - b) <= 1e-12)

    objs = payloads.get("/object", {}).get("msgs", [])
    for s, m in zip(samples, objs):
        ok = all(close(m["pose"][k], s["object"][j]) for j, k in enumerate(["x", "y", "theta"]))
        ok = ok and close(m["path_error"], s["path_error"]) and close(m["progress"], s["progress"])
        if not ok:
            check(False, f"/object at t = {s['t']}: {m} does not match the sample")
            break
    for i in range(n):
        for s, m in zip(samples, payloads.get(f"/robot/{i}", {}).get("msgs", [])):
            r = s["robots"][i]
            # A robot without a pose (log.json's null: a hardware run's tracker did not see it)
            # has none in its message either.
            seen = r["pose"][0] is not None
            ok = (m["robot"] == i and m["mode_code"] == r["mode"]
                  and m["mode"] == MODES.get(r["mode"])
                  and close(m["f_meas"], r["f_meas"]) and close(m["f_des"], r["f_des"])
                  and (close(m["pose"]["x"], r["pose"][0]) if seen else m["pose"] is None))
            if not ok:
                check(False, f"/robot/{i} at t = {s['t']}: {m} does not match {r}")
                break
    for s, m in zip(samples, payloads.get("/wrench", {}).get("msgs", [])):
        if not all(close(m[k], s["wrench"][j]) for j, k in enumerate(["fx", "fy", "tau"])):
            check(False, f"/wrench at t = {s['t']}: {m} != {s['wrench']}")
            break
    prov = header.get("provenance") or {}
    for m in payloads.get("/run", {}).get("msgs", []):
        check(m["poses_from"] == prov.get("poses_from", "simulator")
              and m["lacks"] == prov.get("lacks", []) and m["robots"] == n,
              f"/run {m} does not match the header's provenance {prov}")
    check(run_meta.get("poses_from") == prov.get("poses_from", "simulator"),
          f"metadata cotransport.run poses_from = {run_meta.get('poses_from')}")
    forms = [e for e in events if e["kind"] == "formation"]
    for e, m in zip(forms, payloads.get("/formation", {}).get("msgs", [])):
        check(m["text"] == e["text"] and m["robot"] == e["robot"], f"/formation {m} != {e}")
    for topic, p in payloads.items():
        props = set(p["schema"].get("properties", {}))
        for m in p.get("msgs", [])[:1]:
            check(set(m) == props, f"{topic}: message keys {sorted(m)} != schema's {sorted(props)}")
    if factories:
        tfs = decoded.get("/tf", [])
        for s, tf in zip(samples, tfs):
            frames = {t.child_frame_id: t for t in tf.transforms}
            o = frames.get("object")
            ok = (o is not None and close(o.translation.x, s["object"][0])
                  and abs(math.remainder(2 * math.atan2(o.rotation.z, o.rotation.w)
                                         - s["object"][2], 2 * math.pi)) < 1e-9)
            for i in range(n):
                y = s["robots"][i]["pose"][1]
                f = frames.get(f"robot_{i}")
                # No transform for a robot without a pose: Foxglove keeps its last one.
                ok = ok and (f is None if y is None else f is not None and close(f.translation.y, y))
            if not ok:
                check(False, f"/tf at t = {s['t']} does not match the sample")
                break
        lines = decoded.get("/events", [])
        texts = sorted(f"{e['kind']}: {e['text']}" for e in events)
        check(sorted(line.message for line in lines) == texts, "/events: log lines differ from the events")
    else:
        print("mcap-protobuf-support not installed: protobuf payloads not decoded", file=sys.stderr)

    if failures:
        print("\n".join(failures), file=sys.stderr)
        return 1
    counts = {t: len(v) for t, v in got_times.items()}
    print(f"run.mcap matches log.json: {sum(counts.values())} messages on {len(counts)} channels")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1])))
