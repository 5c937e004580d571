// The ROS 2 message definitions these scripts decode and encode with, taken from packages that
// are not trocar's: sensor_msgs, geometry_msgs, std_msgs and builtin_interfaces from
// @foxglove/rosmsg-msgs-common (ROS 2 Humble), crtk_msgs parsed by @foxglove/rosmsg from the .msg
// texts kept in tools/ros2/msg. Nothing here is derived from idl/ros2.idl: that is the point.
"use strict";

const fs = require("fs");
const path = require("path");
const { parse } = require("@foxglove/rosmsg");
const common = require("@foxglove/rosmsg-msgs-common").ros2humble;

const kMsgDir = path.resolve(__dirname, "..", "..", "msg");
const kCrtkTypes = ["OperatingState", "StringStamped"];

// "sensor_msgs/msg/JointState" (ROS 2's name) or "sensor_msgs/JointState" → "sensor_msgs/JointState".
function normalize(type) {
  const parts = type.split("/");
  if (parts.length === 3 && parts[1] === "msg") return `${parts[0]}/${parts[2]}`;
  if (parts.length === 2) return type;
  throw new Error(`type "${type}": expected <package>/msg/<Name> or <package>/<Name>`);
}

function crtkDefinition(name) {
  const file = path.join(kMsgDir, `${name}.msg`);
  const parsed = parse(fs.readFileSync(file, "utf8"), { ros2: true, skipTypeFixup: true });
  if (parsed.length !== 1) throw new Error(`${file}: expected one message, got ${parsed.length}`);
  return { name: `crtk_msgs/${name}`, definitions: parsed[0].definitions };
}

function lookup(name) {
  if (name.startsWith("crtk_msgs/")) {
    const short = name.slice("crtk_msgs/".length);
    if (!kCrtkTypes.includes(short)) throw new Error(`type "${name}": not in ${kMsgDir}`);
    return crtkDefinition(short);
  }
  const def = common[name];
  if (def === undefined) throw new Error(`type "${name}": not a ROS 2 Humble common message`);
  return def;
}

/// The definitions MessageReader/MessageWriter take for `type`: the root first, then every
/// complex type it uses (transitively).
function definitionsFor(type) {
  const root = normalize(type);
  const out = [];
  const seen = new Set();
  const visit = (name) => {
    if (seen.has(name)) return;
    seen.add(name);
    const def = lookup(name);
    out.push(def);
    for (const field of def.definitions) {
      if (field.isComplex === true) visit(field.type);
    }
  };
  visit(root);
  return out;
}

module.exports = { definitionsFor, normalize };
