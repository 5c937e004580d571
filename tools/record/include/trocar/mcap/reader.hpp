#pragma once
/// @file
/// A sequential MCAP scanner (the whole data section, record by record, chunks decompressed and
/// CRC-checked) and the recovery built on it: a file cut short (a killed recorder, a full disk)
/// is rewritten whole, with its summary and index, from every complete record it holds.

#include <cstdint>
#include <functional>
#include <span>
#include <string>

#include "trocar/mcap/records.hpp"

namespace trocar::mcap {

/// What the scan meets, in file order (messages of a chunk in their order inside it).
struct ScanVisitor {
  std::function<void(const Schema&)> on_schema;
  std::function<void(const Channel&)> on_channel;
  std::function<void(const Metadata&)> on_metadata;
  std::function<void(const MessageHeader&, std::span<const std::uint8_t>)> on_message;
};

/// How a scan ended.
struct ScanResult {
  Header header;
  std::uint64_t messages = 0;
  std::uint64_t chunks = 0;
  /// Bytes from the file start through the last complete, valid record.
  std::uint64_t good_bytes = 0;
  /// The data section ended with DataEnd (the writer closed the file).
  bool complete = false;
  /// The file ends inside a record (cut short, e.g. by a killed writer or a full disk).
  bool truncated = false;
  /// A record that is complete but invalid (bad CRC, undecodable chunk, inconsistent
  /// lengths): what and where. Empty when none; the scan stops there.
  std::string corruption;
};

/// Scans `path`. Stops at DataEnd, at the end of the file, or at the first corrupt record.
/// @throws McapError when `path` cannot be read or does not start with the MCAP magic and a
///   Header (nothing in it can be recovered).
ScanResult scan(const std::string& path, const ScanVisitor& visitor);

/// What recover() did.
struct RecoverReport {
  ScanResult scan;
  std::uint64_t messages_written = 0;
  std::uint64_t chunks_written = 0;
};

/// Rewrites every complete record of `in` to a complete, indexed file `out` (schemas,
/// channels, metadata and messages with their ids, sequences and times).
/// @throws McapError as scan() does, or when `out` cannot be written.
RecoverReport recover(const std::string& in, const std::string& out);

}  // namespace trocar::mcap
