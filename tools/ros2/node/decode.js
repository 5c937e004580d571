#!/usr/bin/env node
// Decodes a trocar-ros-tap capture with @foxglove/rosmsg2-serialization's MessageReader: one JSON
// object per sample on stdout, {"line", "stamp_ns", "size", "trailing_bytes", "message"}.
// NaN and ±Infinity print as the strings "NaN", "Infinity", "-Infinity" (JSON has no such numbers).
// Usage: node decode.js <type> <capture file>   e.g. sensor_msgs/msg/JointState capture.txt
// Exit 0 when every sample decoded, 1 when one did not (its line says why), 2 on bad usage.
"use strict";

const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const { definitionsFor } = require("./lib/ros2_types");
const { readSamples } = require("./lib/sample_file");

function jsonValue(_key, value) {
  if (typeof value === "number" && !Number.isFinite(value)) return String(value);
  if (typeof value === "bigint") return value.toString();
  if (ArrayBuffer.isView(value)) return Array.from(value);
  return value;
}

function main(argv) {
  if (argv.length !== 2) {
    process.stderr.write("usage: node decode.js <ros2 type> <capture file>\n");
    return 2;
  }
  const [type, file] = argv;
  let reader, samples;
  try {
    reader = new MessageReader(definitionsFor(type));
    samples = readSamples(file);
  } catch (e) {
    process.stderr.write(`decode.js: ${e.message}\n`);
    return 2;
  }
  let failed = 0;
  for (const s of samples) {
    try {
      const message = reader.readMessage(s.bytes);
      const out = {
        line: s.line,
        stamp_ns: s.stampNs.toString(),
        size: s.bytes.length,
        trailing_bytes: reader.lastReadHadTrailingBytes(),
        message,
      };
      process.stdout.write(JSON.stringify(out, jsonValue) + "\n");
    } catch (e) {
      ++failed;
      process.stdout.write(JSON.stringify({ line: s.line, error: e.message }) + "\n");
    }
  }
  return failed === 0 ? 0 : 1;
}

process.exitCode = main(process.argv.slice(2));
