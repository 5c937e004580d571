#!/usr/bin/env node
// Encodes messages with @foxglove/rosmsg2-serialization's MessageWriter into a sample file that
// trocar-ros-tap writes unchanged onto the wire.
// Input: JSON lines {"t_ns": <send offset>, "message": {...}, "truncate": <bytes, optional>}.
// Numbers may be given as "NaN", "Infinity", "-Infinity" (JSON has no such numbers). "truncate"
// cuts the encoded sample to that many bytes (its header included): a short buffer, as a broken
// peer would send it.
// Usage: node encode.js <type> <input jsonl> <output sample file>
// Exit 0 on success, 1 when a message cannot be encoded (names its line and why), 2 on bad usage.
"use strict";

const fs = require("fs");
const { MessageWriter } = require("@foxglove/rosmsg2-serialization");
const { definitionsFor } = require("./lib/ros2_types");
const { formatSample } = require("./lib/sample_file");

const kSpecial = { NaN: NaN, Infinity: Infinity, "-Infinity": -Infinity };

function revive(_key, value) {
  return typeof value === "string" && value in kSpecial ? kSpecial[value] : value;
}

function main(argv) {
  if (argv.length !== 3) {
    process.stderr.write("usage: node encode.js <ros2 type> <input jsonl> <output sample file>\n");
    return 2;
  }
  const [type, input, output] = argv;
  let writer, lines;
  try {
    writer = new MessageWriter(definitionsFor(type));
    lines = fs.readFileSync(input, "utf8").split("\n");
  } catch (e) {
    process.stderr.write(`encode.js: ${e.message}\n`);
    return 2;
  }
  const out = [];
  for (let i = 0; i < lines.length; ++i) {
    const text = lines[i].trim();
    if (text === "") continue;
    const where = `${input}:${i + 1}`;
    try {
      // The command string of a StringStamped is a field named "string": keep it as text.
      const item = JSON.parse(text, (k, v) => (k === "string" ? v : revive(k, v)));
      if (typeof item.t_ns !== "number" || !Number.isInteger(item.t_ns) || item.t_ns < 0) {
        throw new Error(`t_ns: ${JSON.stringify(item.t_ns)} (a non-negative integer offset)`);
      }
      let bytes = writer.writeMessage(item.message);
      if (item.truncate !== undefined) {
        if (!Number.isInteger(item.truncate) || item.truncate < 0 || item.truncate >= bytes.length) {
          throw new Error(`truncate: ${item.truncate} (0 .. ${bytes.length - 1}, the encoded size)`);
        }
        bytes = bytes.subarray(0, item.truncate);
      }
      out.push(formatSample(item.t_ns, bytes));
    } catch (e) {
      process.stderr.write(`encode.js: ${where}: ${e.message}\n`);
      return 1;
    }
  }
  fs.writeFileSync(output, out.join("\n") + "\n");
  return 0;
}

process.exitCode = main(process.argv.slice(2));
