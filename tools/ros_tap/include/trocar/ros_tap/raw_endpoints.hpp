#pragma once
/// @file
/// A reader that hands out the serialized bytes of the samples it receives, and a writer that
/// puts given bytes on the wire as they are, both for one ROS 2 type (ros_types.hpp).
///
/// The reader is an ordinary Cyclone reader of the type's descriptor: Cyclone checks each
/// incoming sample against the type and drops what does not deserialize (as every peer's reader
/// does); what it keeps, dds_takecdr gives as the serialized sample, encapsulation header
/// included.
///
/// The writer's topic has a sertype of its own that carries bytes and never looks into them, so
/// bytes another encoder made reach the wire unchanged, malformed ones included (Cyclone's own
/// sertype would check them and refuse what does not deserialize). It announces the type's
/// name and XTypes type information from the descriptor, so peers match it as they match a writer
/// of the generated type. DDSI pads a payload to a multiple of 4 bytes: a sample whose size is not
/// one arrives with up to 3 zero bytes after it. The bytes are not delivered to readers in the
/// same process (those would have to deserialize them here): read them from another process.
/// Non-RT: every call may allocate and throw.

#include <dds/dds.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "trocar/dds/entity.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/ros_tap/ros_types.hpp"
#include "trocar/ros_tap/sample_file.hpp"

struct ddsi_sertype;

namespace trocar::ros_tap {

/// The QoS of an endpoint of the tap: ROS 2's default profile (reliable, keep-last 10, volatile,
/// plain CDR: XCDR1 only),
/// in the default partition unless one is named.
struct EndpointQos {
  bool transient_local = false;  ///< what ROS 2 calls latched (CRTK's operating_state)
  std::int32_t depth = 10;       ///< keep-last depth, ≥ 1
  std::string partition;         ///< empty: the default partition (where ROS 2 nodes are)
};

/// Takes the serialized samples of one topic.
class RawReader {
 public:
  /// @throws dds::Error when Cyclone refuses the topic (e.g. its name is in use with another type
  /// in this participant) or the reader.
  RawReader(const dds::Participant& participant, const std::string& topic, const RosType& type,
            const EndpointQos& qos);
  ~RawReader();
  RawReader(const RawReader&) = delete;
  RawReader& operator=(const RawReader&) = delete;

  /// Waits up to `timeout` for data, then takes every sample there is (valid data only, in order
  /// of arrival), each stamped with its source timestamp.
  [[nodiscard]] std::vector<RawSample> take(std::chrono::nanoseconds timeout);

  /// Writers matched now.
  [[nodiscard]] std::uint32_t matched() const;

 private:
  dds::Entity topic_;
  dds::Entity reader_;
  dds::Entity waitset_;
};

/// Writes serialized samples to one topic as they are.
class RawWriter {
 public:
  /// @throws dds::Error when Cyclone refuses the topic or the writer.
  RawWriter(const dds::Participant& participant, const std::string& topic, const RosType& type,
            const EndpointQos& qos);
  ~RawWriter();
  RawWriter(const RawWriter&) = delete;
  RawWriter& operator=(const RawWriter&) = delete;

  /// Readers matched now.
  [[nodiscard]] std::uint32_t matched() const;
  /// Waits until at least `readers` readers are matched. @return false on timeout.
  [[nodiscard]] bool wait_matched(std::uint32_t readers, std::chrono::nanoseconds timeout) const;
  /// Writes `bytes` (a whole serialized sample, its encapsulation header included) unchanged.
  /// @throws dds::Error when Cyclone refuses the write (e.g. a reliable write blocked too long);
  /// std::invalid_argument for an empty sample.
  void write(std::span<const std::uint8_t> bytes);
  /// Waits until every matched reliable reader acknowledged everything written.
  /// @return false on timeout.
  [[nodiscard]] bool wait_acknowledged(std::chrono::nanoseconds timeout) const;

 private:
  ddsi_sertype* sertype_ = nullptr;  // the topic's (owned by Cyclone once the topic exists)
  dds::Entity topic_;
  dds::Entity writer_;
};

}  // namespace trocar::ros_tap
