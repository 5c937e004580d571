// Drives a real browser at trocar-view's page, for tests/view: headless Chromium (Debian's
// `chromium`) over its remote debugging protocol (CDP, through npm ws). Loads the page, then every
// --poll-ms reads from the DOM the tick the plots last drew (#plots[data-tick]), the frames drawn
// and the state shown (#state[data-state]), and at the end the page's tick → frame latencies.
// Prints one JSON line: {polls: [{wall_ms, tick, frames, state, decimation}], latency: {...}}.
//
//   node browser.mjs --url http://127.0.0.1:PORT/ --seconds S [--poll-ms P] [--warmup-s W]
//                    [--chromium PATH] [--screenshot FILE.png]
import { spawn } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import WebSocket from "ws";

const args = Object.fromEntries(
  process.argv.slice(2).reduce((acc, a, i, all) => {
    if (a.startsWith("--")) acc.push([a.slice(2), all[i + 1]]);
    return acc;
  }, []));
const url = args.url;
const seconds = Number(args.seconds ?? 5);
const pollMs = Number(args["poll-ms"] ?? 250);
// Latencies count from this long after the page loaded (its first frames draw the backlog).
const warmupMs = Number(args["warmup-s"] ?? 2) * 1000;
const chromiumPath = args.chromium ?? "/usr/bin/chromium";
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function fail(message) {
  process.stdout.write(JSON.stringify({ error: message }) + "\n");
  process.exit(1);
}

const profile = fs.mkdtempSync(path.join(os.tmpdir(), "trocar-view-chromium-"));
const chromium = spawn(chromiumPath, [
  "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run", "--no-default-browser-check",
  "--disable-extensions", "--disable-background-networking",
  // The page must keep drawing at the display rate although nobody looks at it.
  "--disable-background-timer-throttling", "--disable-renderer-backgrounding",
  "--disable-backgrounding-occluded-windows",
  "--remote-debugging-port=0", "--remote-debugging-address=127.0.0.1",
  `--user-data-dir=${profile}`, "--window-size=1600,1000", "about:blank",
], { stdio: ["ignore", "ignore", "pipe"] });
let chromiumLog = "";
chromium.stderr.on("data", (d) => { chromiumLog += d; });
const cleanup = () => {
  try { chromium.kill("SIGKILL"); } catch { /* gone */ }
  try { fs.rmSync(profile, { recursive: true, force: true }); } catch { /* best effort */ }
};
process.on("exit", cleanup);

// The port chromium chose is in <profile>/DevToolsActivePort.
let port = null;
for (let i = 0; i < 300 && port === null; i++) {
  try { port = Number(fs.readFileSync(path.join(profile, "DevToolsActivePort"), "utf8").split("\n")[0]); }
  catch { await sleep(100); }
}
if (!port) fail("chromium did not open its debugging port in 30 s: " + chromiumLog.slice(-2000));

const targets = await (await fetch(`http://127.0.0.1:${port}/json/list`)).json();
const page = targets.find((t) => t.type === "page");
if (!page) fail("no page target in chromium");
const cdp = new WebSocket(page.webSocketDebuggerUrl);
await new Promise((resolve, reject) => { cdp.on("open", resolve); cdp.on("error", reject); });
let nextId = 1;
const pending = new Map();
cdp.on("message", (raw) => {
  const m = JSON.parse(raw);
  if (m.id && pending.has(m.id)) { pending.get(m.id)(m); pending.delete(m.id); }
});
const call = (method, params = {}) => new Promise((resolve) => {
  const id = nextId++;
  pending.set(id, resolve);
  cdp.send(JSON.stringify({ id, method, params }));
});
const evaluate = async (expression) => {
  const r = await call("Runtime.evaluate", { expression, returnByValue: true });
  return r.result?.result?.value;
};

await call("Page.enable");
await call("Page.navigate", { url });
const polls = [];
const start = Date.now();
const end = start + seconds * 1000;
let warm = false;
while (Date.now() < end) {
  if (!warm && Date.now() - start >= warmupMs) {
    await evaluate("window.trocarView && window.trocarView.resetLatencies()");
    warm = true;
  }
  await sleep(pollMs);
  const v = await evaluate(`(() => {
    const p = document.getElementById("plots"), s = document.getElementById("state"),
          l = document.getElementById("link");
    // The instant of the reading itself (the debugging round trip may take long on a busy machine).
    const wall_ms = performance.timeOrigin + performance.now();
    return p ? { wall_ms, tick: Number(p.dataset.tick), frames: Number(p.dataset.frames),
                 state: s.dataset.state, decimation: l.dataset.decimation ?? null,
                 canvases: document.querySelectorAll("canvas").length } : null;
  })()`);
  polls.push(v ?? { wall_ms: Date.now(), tick: 0, frames: 0, state: "" });
}
if (args.screenshot) {
  const shot = await call("Page.captureScreenshot", { format: "png" });
  if (shot.result?.data) fs.writeFileSync(args.screenshot, Buffer.from(shot.result.data, "base64"));
}
const lat = (await evaluate("window.trocarView ? window.trocarView.latencies() : []")) ?? [];
const sorted = lat.slice().sort((a, b) => a - b);
const pct = (q) => sorted.length ? sorted[Math.min(sorted.length - 1, Math.ceil(q * sorted.length) - 1)] : null;
process.stdout.write(JSON.stringify({
  polls,
  latency: { frames: sorted.length, p50_ms: pct(0.5), p99_ms: pct(0.99), max_ms: sorted.at(-1) ?? null },
}) + "\n");
cdp.close();
process.exit(0);
