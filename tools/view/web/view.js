// trocar-view's page: a Foxglove WebSocket protocol (foxglove.websocket.v1) client that plots one
// joint's desired/measured position, error, torques and learning rates, every joint's error, and
// shows the arm's state and faults. It only subscribes: it never advertises or calls anything.
"use strict";

const SUBPROTOCOL = "foxglove.websocket.v1";
const MAX_POINTS = 60000;       // samples kept: the longest window (60 s) of the 1 kHz stream
const TRIM = 5000;              // dropped at once beyond MAX_POINTS (a shift per sample is O(n))
const LATENCY_KEEP = 20000;     // frame latencies kept for latencies()

const $ = (id) => document.getElementById(id);
const plots = $("plots");

const buf = {                    // received telemetry, oldest first
  t: [], tick: [], stamp: [], rows: [],
};
let names = [];
let latestTick = 0, latestStampMs = 0, drawnTick = 0, frames = 0, dirty = false;
const latencies = [];            // per drawn frame: now − newest drawn sample's tick stamp [ms]
let charts = null;

function wsUrl() {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  return proto + "//" + location.host + "/";
}

function makeChart(title, series, width, height, target) {
  const opts = {
    title, width, height,
    scales: { x: { time: false } },
    axes: [{ label: "t [s]" }, {}],
    series: [{ label: "t" }].concat(series.map((s) => ({ label: s[0], stroke: s[1], width: 1 }))),
    legend: { show: true },
  };
  return new uPlot(opts, [[]].concat(series.map(() => [])), target);
}

const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
                "#7f7f7f", "#bcbd22", "#17becf", "#393b79", "#637939", "#8c6d31", "#843c39",
                "#7b4173", "#3182bd"];

function buildCharts() {
  const w = Math.max(320, Math.floor((window.innerWidth - 60) / 4));
  $("joint-row").innerHTML = "";
  $("all-row").innerHTML = "";
  charts = {
    position: makeChart("position (desired, measured)", [["desired", "#1f77b4"], ["measured", "#d62728"]], w, 220, $("joint-row")),
    error: makeChart("error e = θd − θ", [["e", "#d62728"]], w, 220, $("joint-row")),
    torque: makeChart("torque (network N, PD)", [["N", "#2ca02c"], ["PD", "#ff7f0e"]], w, 220, $("joint-row")),
    rates: makeChart("learning rates (δ1, δ2, δ3)", [["δ1", "#1f77b4"], ["δ2", "#9467bd"], ["δ3", "#8c564b"]], w, 220, $("joint-row")),
    all: makeChart("error, every joint", names.map((n, i) => [n, COLORS[i % COLORS.length]]), Math.min(4 * w, window.innerWidth - 40), 260, $("all-row")),
  };
}

function setJoints(list) {
  if (list.length === names.length && list.every((n, i) => n === names[i])) return;
  names = list;
  const sel = $("joint");
  sel.innerHTML = "";
  names.forEach((n, i) => { const o = document.createElement("option"); o.value = i; o.textContent = n; sel.appendChild(o); });
  buildCharts();
}

function onTelemetry(m) {
  setJoints(m.name);
  const stampMs = m.stamp.sec * 1000 + m.stamp.nanosec / 1e6;
  buf.t.push(stampMs / 1000);
  buf.tick.push(m.tick);
  buf.rows.push(m);
  if (buf.t.length > MAX_POINTS + TRIM) {
    buf.t.splice(0, TRIM); buf.tick.splice(0, TRIM); buf.rows.splice(0, TRIM);
  }
  latestTick = m.tick;
  latestStampMs = stampMs;
  dirty = true;
}

function draw() {
  requestAnimationFrame(draw);
  if (!dirty || !charts || buf.t.length === 0) return;
  dirty = false;
  const windowS = Math.max(0.5, Number($("window").value) || 5);
  const every = Math.max(1, Math.floor(Number($("decimation").value) || 1));
  const j = Number($("joint").value) || 0;
  const tEnd = buf.t[buf.t.length - 1];
  let i0 = buf.t.length - 1;
  while (i0 > 0 && buf.t[i0 - 1] >= tEnd - windowS) i0--;
  const x = [], des = [], meas = [], err = [], nn = [], pd = [], d1 = [], d2 = [], d3 = [];
  const all = names.map(() => []);
  // Always keep the newest sample, so the plot ends at the latest tick.
  for (let i = buf.t.length - 1; i >= i0; i -= every) {
    const r = buf.rows[i];
    x.push(buf.t[i] - tEnd);
    des.push(r.desired_position[j]); meas.push(r.position[j]); err.push(r.position_error[j]);
    nn.push(r.nn_torque[j]); pd.push(r.pd_torque[j]);
    d1.push(r.learning_rate_input[j]); d2.push(r.learning_rate_feedback[j]); d3.push(r.learning_rate_output[j]);
    for (let k = 0; k < names.length; k++) all[k].push(r.position_error[k]);
  }
  const rev = (a) => a.reverse();
  rev(x); [des, meas, err, nn, pd, d1, d2, d3].forEach(rev); all.forEach(rev);
  charts.position.setData([x, des, meas]);
  charts.error.setData([x, err]);
  charts.torque.setData([x, nn, pd]);
  charts.rates.setData([x, d1, d2, d3]);
  charts.all.setData([x].concat(all));
  drawnTick = latestTick;
  frames++;
  const nowMs = performance.timeOrigin + performance.now();
  latencies.push(nowMs - latestStampMs);
  if (latencies.length > LATENCY_KEEP) latencies.shift();
  plots.dataset.tick = String(drawnTick);
  plots.dataset.frames = String(frames);
  $("tick").textContent = String(drawnTick);
}

function onArmStatus(m) {
  $("arm").textContent = m.arm_id;
  const s = $("state");
  s.textContent = m.state;
  s.dataset.state = m.state;
  $("mode").textContent = m.mode;
}

function onFaults(m) {
  const ul = $("faults");
  ul.innerHTML = "";
  ul.dataset.count = String(m.faults.length);
  for (const f of m.faults) {
    const li = document.createElement("li");
    li.textContent = `${f.code}${f.joint ? " [" + f.joint + "]" : ""}: ${f.text}`;
    ul.appendChild(li);
  }
}

function onLink(m) {
  const l = $("link");
  l.dataset.decimation = String(m.decimation);
  l.dataset.decimated = String(m.decimated);
  l.dataset.dropped = String(m.dropped);
  l.textContent = `decimation 1/${m.decimation} (skipped ${m.decimated}, dropped ${m.dropped})`;
}

const HANDLERS = {
  "/trocar/arm_status": onArmStatus,
  "/trocar/faults": onFaults,
  "/trocar/view/link": onLink,
};

function connect() {
  const ws = new WebSocket(wsUrl(), [SUBPROTOCOL]);
  ws.binaryType = "arraybuffer";
  const bySub = new Map();       // subscription id → handler
  const channelOf = new Map();   // topic → channel id
  let nextSub = 1, telemetrySub = null;
  const decoder = new TextDecoder();
  const subscribe = (topic, handler) => {
    const id = nextSub++;
    bySub.set(id, handler);
    ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id, channelId: channelOf.get(topic) }] }));
    return id;
  };
  const subscribeTelemetry = () => {
    if (telemetrySub !== null) {
      ws.send(JSON.stringify({ op: "unsubscribe", subscriptionIds: [telemetrySub] }));
      bySub.delete(telemetrySub);
      telemetrySub = null;
    }
    const topic = $("stream").value;
    if (channelOf.has(topic)) telemetrySub = subscribe(topic, onTelemetry);
  };
  $("stream").onchange = subscribeTelemetry;
  ws.onopen = () => { $("conn").textContent = "connected"; };
  ws.onclose = () => { $("conn").textContent = "disconnected, retrying"; setTimeout(connect, 1000); };
  ws.onmessage = (ev) => {
    if (typeof ev.data === "string") {
      const msg = JSON.parse(ev.data);
      if (msg.op === "advertise") {
        for (const ch of msg.channels) channelOf.set(ch.topic, ch.id);
        for (const [topic, handler] of Object.entries(HANDLERS)) {
          if (channelOf.has(topic)) subscribe(topic, handler);
        }
        subscribeTelemetry();
      } else if (msg.op === "status") {
        $("conn").textContent = msg.message;
      }
      return;
    }
    const view = new DataView(ev.data);
    if (view.getUint8(0) !== 1) return;
    const handler = bySub.get(view.getUint32(1, true));
    if (handler) handler(JSON.parse(decoder.decode(new Uint8Array(ev.data, 13))));
  };
}

// For tests and the benchmark (read over the remote debugging protocol).
window.trocarView = {
  latencies: () => latencies.slice(),
  resetLatencies: () => { latencies.length = 0; },
  state: () => ({ tick: drawnTick, latestTick, frames, points: buf.t.length }),
};

connect();
requestAnimationFrame(draw);
