// An independent Foxglove WebSocket protocol client of trocar-view (npm @foxglove/ws-protocol over
// npm ws), for tests/view. Connects, subscribes to every advertised channel, decodes and counts
// for --seconds, then prints one JSON summary line on stdout.
//
//   node fox_client.mjs --url ws://127.0.0.1:PORT [--seconds S] [--mode normal|throttled|publish]
//                       [--stall-ms S] [--read-ms R]
//
// throttled: once subscribed, the client stops reading its socket for S ms, then reads for R ms,
// and so on (R 0: one stall, then it reads to the end). A stalled reader is the slow client at its
// worst: the kernel's buffers fill within a second and the rest waits in the server. publish: also tries every way of commanding through the
// socket — client advertise + message data, a service call, parameters — and records the
// server's answers (status messages).
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const args = Object.fromEntries(
  process.argv.slice(2).reduce((acc, a, i, all) => {
    if (a.startsWith("--")) acc.push([a.slice(2), all[i + 1]]);
    return acc;
  }, []));
const url = args.url;
const seconds = Number(args.seconds ?? 5);
const mode = args.mode ?? "normal";
const stallMs = Number(args["stall-ms"] ?? 3000);
const readMs = Number(args["read-ms"] ?? 0);

const decoder = new TextDecoder();
const summary = {
  mode, serverInfo: null, channels: [], statuses: [], errors: [], topics: {},
  telemetry: { count: 0, first_tick: null, last_tick: null, tick_gaps: 0, tick_backwards: 0 },
  link: null, max_decimation: 0, closed: false,
};
const subToTopic = new Map();
let throttle = mode === "throttled";

const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
client.on("error", (e) => summary.errors.push(String(e?.message ?? e)));
client.on("close", () => { summary.closed = true; });
client.on("serverInfo", (info) => { summary.serverInfo = info; });
client.on("status", (s) => summary.statuses.push({ level: s.level, message: s.message }));
client.on("advertise", (channels) => {
  for (const ch of channels) {
    summary.channels.push({ id: ch.id, topic: ch.topic, encoding: ch.encoding,
                            schemaName: ch.schemaName, schemaEncoding: ch.schemaEncoding,
                            schemaValid: (() => { try { JSON.parse(ch.schema); return true; } catch { return false; } })() });
    const sub = client.subscribe(ch.id);
    subToTopic.set(sub, ch.topic);
    summary.topics[ch.topic] = { count: 0, seqs: [], seq_gaps: 0, first_seq: null, last_seq: null };
  }
  if (mode === "publish") tryToCommand();
  if (mode === "throttled") stall();
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const topic = subToTopic.get(subscriptionId);
  if (!topic) { summary.errors.push(`message for unknown subscription ${subscriptionId}`); return; }
  const m = JSON.parse(decoder.decode(data));
  const t = summary.topics[topic];
  t.count++;
  if (t.last_seq !== null && m.seq !== t.last_seq + 1) t.seq_gaps++;
  if (t.first_seq === null) t.first_seq = m.seq;
  t.last_seq = m.seq;
  if (topic !== "/trocar/joint_telemetry" && topic !== "/trocar/view/link") t.seqs.push(m.seq);
  if (topic === "/trocar/joint_telemetry") {
    const tel = summary.telemetry;
    if (tel.last_tick !== null) {
      if (m.tick <= tel.last_tick) tel.tick_backwards++;
      else if (m.tick !== tel.last_tick + 1) tel.tick_gaps++;
    }
    if (tel.first_tick === null) tel.first_tick = m.tick;
    tel.last_tick = m.tick;
    tel.count++;
    tel.last_timestamp_ns = String(timestamp);
    tel.joints = m.name.length;
  } else if (topic === "/trocar/view/link") {
    summary.link = m;
    summary.max_decimation = Math.max(summary.max_decimation, m.decimation);
  } else if (topic === "/trocar/arm_status") {
    t.last_state = m.state;
  }
});

// Stops reading (ws's own pause: its receiver does not resume the socket behind our back).
function stall() {
  if (!throttle) return;
  ws.pause();
  summary.stalls = (summary.stalls ?? 0) + 1;
  setTimeout(() => {
    if (!throttle) return;
    ws.resume();
    if (readMs > 0) setTimeout(stall, readMs);
  }, stallMs);
}

function tryToCommand() {
  // 1. A client channel and a message on it (what a publisher of trocar/v1/command would do).
  const channel = client.advertise({ topic: "/trocar/command", encoding: "json", schemaName: "trocar.v1.Command" });
  client.sendMessage(channel, new TextEncoder().encode(JSON.stringify({ kind: "COMMAND_ENABLE" })));
  // 2. A service call.
  client.sendServiceCallRequest({ serviceId: 1, callId: 1, encoding: "json", data: new DataView(new ArrayBuffer(2)) });
  // 3. Parameters.
  client.setParameters([{ name: "mode", value: "ADAPTIVE" }], "p1");
  client.getParameters(["mode"], "p2");
}

setTimeout(() => {
  // The throttled client reads again and catches up with what the server still holds for it.
  if (throttle) { throttle = false; ws.resume(); }
  setTimeout(() => {
    process.stdout.write(JSON.stringify(summary) + "\n");
    client.close();
    setTimeout(() => process.exit(0), 100);
  }, mode === "throttled" ? 3000 : 200);
}, seconds * 1000);
