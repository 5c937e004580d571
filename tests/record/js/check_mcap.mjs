// The independent reader of the recording tests: opens an MCAP file with @mcap/core (npm, not
// trocar's code) and checks it. Prints one JSON line of what it found; exits 1 naming every
// failed check.
//
//   node check_mcap.mjs FILE [--indexed | --stream] [--config YAML] [--min-ticks N]
//        [--first-tick-at-most N] [--expect-lossless] [--print-metadata NAME KEY]
//        [--ros-ns NS --expect-ros | --expect-no-ros-telemetry] [--expect-state-commands A,B,...] [--expect-no-daemon-info]
//        [--expect-weights-final]
//
// --indexed (default): the summary and index are read and cross-checked with the messages.
// --stream: the file is read front to back (a cut file: what a reader's recovery sees).
// --config YAML: the trocar.daemon metadata (from the daemon's DaemonInfo) holds YAML whole.
// --expect-ros: the ROS 2 profile's per-tick channels (NS/measured_js, setpoint_js, measured_cp)
//   hold one message per telemetry tick, measured_js's header.stamp the telemetry's stamps.
// --expect-no-ros-telemetry: no channel of those per-tick topics (recorded without
//   --ros2-telemetry).
// Every ROS channel (ros2msg schema) is decoded with Foxglove's ROS 2 packages (@foxglove/rosmsg
// parses the schema, @foxglove/rosmsg2-serialization reads the CDR), and its schema's definitions
// are compared with @foxglove/rosmsg-msgs-common's ROS 2 Humble ones.
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { parse as parseMsg } from "@foxglove/rosmsg";
import { ros2humble } from "@foxglove/rosmsg-msgs-common";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { decompress } from "fzstd";
import fs from "node:fs/promises";

const args = process.argv.slice(2);
const file = args[0];
const opt = (name) => {
  const i = args.indexOf(name);
  return i < 0 ? undefined : args[i + 1];
};
const mode = args.includes("--stream") ? "stream" : "indexed";
const failures = [];
const check = (ok, what) => {
  if (!ok) failures.push(what);
};
const decompressHandlers = {
  zstd: (buf, size) => decompress(buf, new Uint8Array(Number(size))),
};

// XCDR2 (encapsulation D_CDR2_LE, 0x0009) of trocar's @appendable types: a DHEADER before each
// struct, 8-byte values aligned to 4.
class Cdr {
  constructor(bytes) {
    this.v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    this.kind = this.v.getUint16(0, false);
    this.p = 4;
  }
  align(n) {
    const off = this.p - 4;
    this.p += (n - (off % n)) % n;
  }
  u32() {
    this.align(4);
    const x = this.v.getUint32(this.p, true);
    this.p += 4;
    return x;
  }
  u64() {
    this.align(4);
    const x = this.v.getBigUint64(this.p, true);
    this.p += 8;
    return x;
  }
  string() {
    const n = this.u32();
    const s = new TextDecoder().decode(new Uint8Array(this.v.buffer, this.v.byteOffset + this.p, n - 1));
    this.p += n;
    return s;
  }
  skipDelimited() {
    const n = this.u32();
    this.p += n;
  }
}
const telemetryTick = (data) => {
  const c = new Cdr(data);
  if (c.kind !== 0x0009) throw new Error(`telemetry encapsulation 0x${c.kind.toString(16)}, not D_CDR2_LE`);
  c.u32(); // DHEADER
  c.string(); // arm_id
  return c.u64();
};
const telemetryStamp = (data) => {
  const c = new Cdr(data);
  c.u32(); // DHEADER
  c.string(); // arm_id
  c.u64(); // tick
  c.u32(); // stamp's DHEADER (Time is @appendable)
  const sec = c.u32();
  const nanosec = c.u32();
  return `${sec}.${String(nanosec).padStart(9, "0")}`;
};
// The ros2msg channels: the schema parsed and checked, every message decoded.
const rosReaders = new Map(); // schema id -> MessageReader
const rosDecoded = new Map(); // topic -> decoded messages
const fieldsOf = (def) => def.definitions.map((f) => `${f.type}${f.isArray ? "[]" : ""} ${f.name}${f.isConstant ? "=" + f.valueText : ""}`).join("; ");
const rosReaderFor = (schema, topic) => {
  if (rosReaders.has(schema.id)) return rosReaders.get(schema.id);
  check(/^[a-z_]+\/msg\/[A-Z][A-Za-z0-9]*$/.test(schema.name), `${topic}: ros2msg schema name ${schema.name} is <package>/msg/<Name>`);
  const text = new TextDecoder().decode(schema.data);
  const defs = parseMsg(text, { ros2: true });
  const [pkg, , name] = schema.name.split("/");
  const names = [`${pkg}/${name}`, ...defs.slice(1).map((d) => d.name)];
  for (let i = 0; i < defs.length; i++) {
    const want = ros2humble[names[i]];
    if (names[i].startsWith("crtk_msgs/")) continue; // not a common message
    check(want !== undefined && fieldsOf(want) === fieldsOf(defs[i]),
      `${topic}: schema ${names[i]} is ROS 2 Humble's (${fieldsOf(defs[i])} vs ${want && fieldsOf(want)})`);
  }
  const reader = new MessageReader(defs);
  rosReaders.set(schema.id, reader);
  return reader;
};
const armCounters = (data) => {
  const c = new Cdr(data);
  c.u32(); // DHEADER
  c.string(); // arm_id
  c.skipDelimited(); // stamp
  c.u32(); // state
  c.u32(); // mode
  c.string(); // active_trajectory_id
  c.skipDelimited(); // faults (sequence of structs: DHEADER)
  c.skipDelimited(); // timing
  c.u32(); // counters' DHEADER
  const f = [];
  for (let i = 0; i < 8; i++) f.push(c.u64());
  return { ticks: f[0], telemetry_dropped: f[7] };
};

const result = { file, mode, channels: {}, messages: 0 };
const channelTopics = new Set(); // every channel's topic, with messages or not
const byTopic = new Map();
const onMessage = (topic, data, logTime) => {
  result.messages++;
  result.channels[topic] = (result.channels[topic] ?? 0) + 1;
  if (!byTopic.has(topic)) byTopic.set(topic, []);
  byTopic.get(topic).push({ data, logTime });
};

try {
  const bytes = await fs.readFile(file);
  let metadata = new Map();
  if (mode === "indexed") {
    const readable = {
      size: async () => BigInt(bytes.length),
      read: async (off, len) => bytes.subarray(Number(off), Number(off + len)),
    };
    const r = await McapIndexedReader.Initialize({ readable, decompressHandlers });
    const stats = r.statistics;
    check(stats !== undefined, "the summary has a Statistics record");
    check(r.chunkIndexes.length > 0 || stats?.messageCount === 0n, "the summary indexes at least one chunk (or the file has no message)");
    let inChunks = 0n;
    const perChannel = new Map();
    for await (const m of r.readMessages({ validateCrcs: true })) {
      const ch = r.channelsById.get(m.channelId);
      onMessage(ch.topic, m.data, m.logTime);
      const schema = r.schemasById.get(ch.schemaId);
      if (schema?.encoding === "ros2msg") {
        if (!rosDecoded.has(ch.topic)) rosDecoded.set(ch.topic, []);
        try {
          rosDecoded.get(ch.topic).push(rosReaderFor(schema, ch.topic).readMessage(m.data));
        } catch (e) {
          check(false, `${ch.topic}: message ${m.sequence} does not decode: ${e.message}`);
        }
      }
      perChannel.set(m.channelId, (perChannel.get(m.channelId) ?? 0n) + 1n);
      const inside = r.chunkIndexes.some(
        (ci) => m.logTime >= ci.messageStartTime && m.logTime <= ci.messageEndTime,
      );
      if (inside) inChunks++;
    }
    check(inChunks === BigInt(result.messages), `every message lies in an indexed chunk's time range (${inChunks} of ${result.messages})`);
    if (stats) {
      check(stats.messageCount === BigInt(result.messages), `Statistics.message_count ${stats.messageCount} = messages read ${result.messages}`);
      check(stats.chunkCount === r.chunkIndexes.length, `Statistics.chunk_count ${stats.chunkCount} = chunk indexes ${r.chunkIndexes.length}`);
      check(stats.channelCount === r.channelsById.size, "Statistics.channel_count = channels");
      for (const [id, n] of stats.channelMessageCounts)
        check(perChannel.get(id) === n, `channel ${id}: Statistics says ${n}, read ${perChannel.get(id)}`);
      check(stats.metadataCount === r.metadataIndexes.length, "Statistics.metadata_count = metadata indexes");
    }
    for (const ch of r.channelsById.values()) {
      channelTopics.add(ch.topic);
      const s = r.schemasById.get(ch.schemaId);
      check(ch.messageEncoding === "cdr", `${ch.topic}: message encoding cdr`);
      if (ch.topic.startsWith("/")) {
        check(s && s.encoding === "ros2msg", `${ch.topic}: a ROS topic has a ros2msg schema`);
        check(!ch.topic.startsWith("/rt/") && ch.topic.split("/").length === 3, `${ch.topic}: the ROS name /<ns>/<name>`);
        check(ch.metadata.get("offered_qos_profiles")?.includes("reliability: 1"), `${ch.topic}: offered_qos_profiles`);
      } else {
        check(s && s.encoding === "omgidl" && s.name.startsWith("trocar::v1::"), `${ch.topic}: omgidl schema trocar::v1::*`);
      }
    }
    for await (const m of r.readMetadata()) metadata.set(m.name, m.metadata);
    result.chunks = r.chunkIndexes.length;
    result.chunk_offsets = r.chunkIndexes.map((ci) => ci.chunkStartOffset.toString());
  } else {
    const s = new McapStreamReader({ decompressHandlers, validateCrcs: true });
    s.append(bytes);
    const channels = new Map();
    for (let rec; (rec = s.nextRecord()) !== undefined; ) {
      if (rec.type === "Channel") {
        channels.set(rec.id, rec);
        channelTopics.add(rec.topic);
      }
      if (rec.type === "Message") onMessage(channels.get(rec.channelId).topic, rec.data, rec.logTime);
      if (rec.type === "Metadata") metadata.set(rec.name, rec.metadata);
    }
    result.complete = s.done();
  }
  result.metadata = [...metadata.keys()];
  const pm = args.indexOf("--print-metadata");
  if (pm >= 0) {
    console.log(metadata.get(args[pm + 1])?.get(args[pm + 2]) ?? "");
    process.exit(0);
  }

  const cfg = opt("--config");
  if (cfg !== undefined) {
    const want = await fs.readFile(cfg, "utf8");
    const got = metadata.get("trocar.daemon");
    check(got !== undefined && got.get("config_yaml") === want, `metadata trocar.daemon holds ${cfg} whole (config_yaml)`);
    check(got !== undefined && /^[0-9a-f]{16}$/.test(got.get("weights_hash_start") ?? ""), `trocar.daemon weights_hash_start is 16 hex digits (${got?.get("weights_hash_start")})`);
    check(got !== undefined && /^[0-9]+\.[0-9]{9}$/.test(got.get("started") ?? ""), `trocar.daemon started is sec.nanosec (${got?.get("started")})`);
    if (got) result.daemon = Object.fromEntries([...got].filter(([k]) => !k.endsWith("_yaml")));
  }
  if (args.includes("--expect-no-daemon-info"))
    check(!metadata.has("trocar.daemon"), "no trocar.daemon metadata (no DaemonInfo came)");
  if (args.includes("--expect-weights-final")) {
    const ws = metadata.get("trocar.weights.start");
    const we = metadata.get("trocar.weights.end");
    check(ws !== undefined && we !== undefined, "metadata trocar.weights.start and .end");
    if (ws && we) {
      result.weights = { start: Object.fromEntries(ws), end: Object.fromEntries(we) };
      check(/^[0-9a-f]{16}$/.test(ws.get("hash")) && /^[0-9a-f]{16}$/.test(we.get("hash")), "weights hashes are 16 hex digits");
      check(BigInt(we.get("tick")) > BigInt(ws.get("tick")), `weights end tick ${we.get("tick")} > start tick ${ws.get("tick")}`);
      check(we.get("final") === "true", `the last WeightsDigest is the final one (final=${we.get("final")})`);
      const d = metadata.get("trocar.daemon");
      check(d === undefined || d.get("weights_hash_start") === ws.get("hash") || BigInt(ws.get("tick")) > 0n,
        `trocar.daemon weights_hash_start ${d?.get("weights_hash_start")} is the first digest's hash ${ws.get("hash")} when that one is from before the first tick`);
    }
  }
  const rec = metadata.get("trocar.recorder");
  check(rec !== undefined && rec.get("recorder_version") !== undefined, "metadata trocar.recorder with the version");

  const tel = byTopic.get("trocar/v1/joint_telemetry_reliable") ?? [];
  const ticks = tel.map((m) => telemetryTick(m.data));
  let gaps = 0;
  for (let i = 1; i < ticks.length; i++) if (ticks[i] !== ticks[i - 1] + 1n) gaps++;
  result.telemetry = {
    count: ticks.length,
    first: ticks.length ? ticks[0].toString() : null,
    last: ticks.length ? ticks[ticks.length - 1].toString() : null,
    gaps,
  };
  check(gaps === 0, `telemetry ticks contiguous: ${gaps} gaps`);
  const minTicks = opt("--min-ticks");
  if (minTicks !== undefined) check(ticks.length >= Number(minTicks), `at least ${minTicks} telemetry samples (got ${ticks.length})`);
  const firstMax = opt("--first-tick-at-most");
  if (firstMax !== undefined)
    check(ticks.length > 0 && ticks[0] <= BigInt(firstMax), `the daemon's first tick recorded (first ${ticks[0]})`);

  const status = byTopic.get("trocar/v1/arm_status") ?? [];
  if (status.length > 0 && ticks.length > 0) {
    const last = armCounters(status[status.length - 1].data);
    result.arm_status = { count: status.length, ticks: last.ticks.toString(), telemetry_dropped: last.telemetry_dropped.toString() };
    // Every tick trocard says it ran by its last status (from the first one recorded) is there.
    check(ticks[ticks.length - 1] >= last.ticks - 1n, `telemetry reaches the last ArmStatus's tick count ${last.ticks} (last tick ${ticks[ticks.length - 1]})`);
    check(last.telemetry_dropped === 0n, `trocard dropped no telemetry (${last.telemetry_dropped})`);
  }
  const ns = opt("--ros-ns");
  if (ns !== undefined) {
    result.ros = {};
    for (const [topic, msgs] of rosDecoded) result.ros[topic] = msgs.length;
    const stateOf = rosDecoded.get(`${ns}/operating_state`) ?? [];
    check(stateOf.length >= 1 && stateOf.every((m) => ["DISABLED", "ENABLED", "PAUSED", "FAULT"].includes(m.state)),
      `${ns}/operating_state: at least one CRTK state (${stateOf.map((m) => m.state)})`);
    if (args.includes("--expect-ros")) {
      const stamps = tel.map((m) => telemetryStamp(m.data));
      // Each ROS writer matches the recorder's reader on its own, so a channel may start a few
      // ticks after the telemetry (its samples of those ticks were written before it matched,
      // volatile): from its first message on, one per telemetry tick, none missing.
      const kMaxLateStartTicks = 500;
      result.ros_first_tick_offset = {};
      for (const name of ["measured_js", "setpoint_js", "measured_cp"]) {
        const msgs = rosDecoded.get(`${ns}/${name}`) ?? [];
        const got = msgs.map((m) => `${m.header.stamp.sec}.${String(m.header.stamp.nanosec).padStart(9, "0")}`);
        const k = got.length > 0 ? stamps.indexOf(got[0]) : -1;
        result.ros_first_tick_offset[name] = k;
        check(k >= 0 && k <= kMaxLateStartTicks,
          `${ns}/${name}: its first message is one of the first ${kMaxLateStartTicks + 1} telemetry ticks (offset ${k})`);
        check(k >= 0 && msgs.length === ticks.length - k,
          `${ns}/${name}: ${msgs.length} messages, one per telemetry tick from its first (${ticks.length} - ${k})`);
        const mismatch = k < 0 ? 0 : got.findIndex((st, i) => st !== stamps[k + i]);
        check(mismatch < 0, `${ns}/${name}: header.stamp of every message is its tick's (first mismatch at ${mismatch}: ${got[mismatch]} vs ${stamps[k + mismatch]})`);
      }
      const js = rosDecoded.get(`${ns}/measured_js`) ?? [];
      check(js.length > 0 && js[0].name.length > 0 && js[0].position.length === js[0].name.length,
        `${ns}/measured_js decodes with joint names and positions`);
    }
    if (args.includes("--expect-no-ros-telemetry")) {
      for (const name of ["measured_js", "setpoint_js", "measured_cp"]) {
        check(!rosDecoded.has(`${ns}/${name}`) && !channelTopics.has(`${ns}/${name}`),
          `${ns}/${name}: not recorded without --ros2-telemetry`);
      }
    }
    const cmds = opt("--expect-state-commands");
    if (cmds !== undefined) {
      const got = (rosDecoded.get(`${ns}/state_command`) ?? []).map((m) => m.string);
      result.state_commands = got;
      check(got.join(",") === cmds, `${ns}/state_command: ${got.join(",")} (want ${cmds})`);
    }
  }
  if (args.includes("--expect-lossless")) {
    const end = metadata.get("trocar.recorder.end");
    check(end !== undefined, "metadata trocar.recorder.end");
    if (end) {
      check(end.get("lost_total") === "0", `recorder lost_total ${end.get("lost_total")}`);
      for (const [topic, n] of Object.entries(result.channels))
        check(end.get(`${topic}.written`) === String(n) && end.get(`${topic}.taken`) === String(n),
          `${topic}: taken ${end.get(`${topic}.taken`)} = written ${end.get(`${topic}.written`)} = in the file ${n}`);
    }
  }
} catch (e) {
  failures.push(`reading ${file}: ${e.message}`);
}
result.failures = failures;
console.log(JSON.stringify(result));
process.exit(failures.length === 0 ? 0 : 1);
