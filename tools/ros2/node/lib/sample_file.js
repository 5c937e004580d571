// The sample file trocar-ros-tap reads and writes: one sample per line, "<stamp_ns> <hex>" (the
// source timestamp of a captured sample, or the send offset of one to write; the hex is the whole
// serialized sample, its 4-byte encapsulation header included); '#' starts a comment line.
"use strict";

const fs = require("fs");

function readSamples(file) {
  const lines = fs.readFileSync(file, "utf8").split("\n");
  const samples = [];
  lines.forEach((text, i) => {
    const line = text.trim();
    if (line === "" || line.startsWith("#")) return;
    const m = /^(\d+) ([0-9a-fA-F]*)$/.exec(line);
    if (m === null || m[2].length % 2 !== 0) {
      throw new Error(`${file}:${i + 1}: expected "<stamp_ns> <hex bytes>", got "${line}"`);
    }
    samples.push({ line: i + 1, stampNs: BigInt(m[1]), bytes: Buffer.from(m[2], "hex") });
  });
  return samples;
}

function formatSample(stampNs, bytes) {
  return `${stampNs} ${Buffer.from(bytes).toString("hex")}`;
}

module.exports = { readSamples, formatSample };
