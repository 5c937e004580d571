#pragma once
/// @file
/// RAII ownership of Cyclone DDS entities and the error type of the C++ layer.
///
/// Every call here is a lifecycle call (non-RT): it may allocate and throw. Nothing in trocar::dds
/// may be called from the RT thread.

#include <dds/dds.h>

#include <stdexcept>
#include <string>
#include <utility>

namespace trocar::dds {

/// A Cyclone call that failed. what() names the call, the subject and Cyclone's return code.
class Error : public std::runtime_error {
 public:
  Error(const std::string& what, dds_return_t code);
  /// Cyclone's return code (DDS_RETCODE_…, negative).
  [[nodiscard]] dds_return_t code() const noexcept { return code_; }

 private:
  dds_return_t code_;
};

/// Throws Error("<call>: <subject>: <Cyclone's text>") when `code` is negative, else returns it.
dds_return_t check(dds_return_t code, const char* call, const std::string& subject = {});

/// Cyclone's short text of a return code ("DDS_RETCODE_TIMEOUT", …).
const char* retcode_text(dds_return_t code) noexcept;

/// Owns one entity handle (participant, domain, topic, reader, writer, waitset, condition) and
/// deletes it, with its children, on destruction. Movable, not copyable.
class Entity {
 public:
  Entity() noexcept = default;
  /// Takes ownership of `handle` (> 0). @throws Error when handle is a (negative) error code.
  Entity(dds_entity_t handle, const char* call, const std::string& subject = {});
  ~Entity() { reset(); }

  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  Entity(Entity&& other) noexcept : handle_(std::exchange(other.handle_, 0)) {}
  Entity& operator=(Entity&& other) noexcept {
    if (this != &other) {
      reset();
      handle_ = std::exchange(other.handle_, 0);
    }
    return *this;
  }

  /// The raw handle for C calls (0 when empty). The Entity keeps ownership.
  [[nodiscard]] dds_entity_t get() const noexcept { return handle_; }
  [[nodiscard]] explicit operator bool() const noexcept { return handle_ > 0; }

  /// Deletes the entity now (children included). Safe when empty or already deleted by a parent.
  void reset() noexcept;

 private:
  dds_entity_t handle_ = 0;
};

}  // namespace trocar::dds
