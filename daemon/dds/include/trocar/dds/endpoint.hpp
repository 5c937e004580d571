#pragma once
/// @file
/// Typed topics, writers and readers over the generated descriptors, owned samples, and a waitset.
///
/// Construction is lifecycle (may throw trocar::dds::Error). write/take/status calls do not throw
/// and return Cyclone's code; they run on non-RT threads only (Cyclone may allocate and lock).

#include <dds/dds.h>

#include <array>
#include <chrono>
#include <concepts>
#include <cstddef>
#include <cstring>
#include <new>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "trocar/dds/entity.hpp"
#include "trocar/dds/participant.hpp"
#include "trocar/dds/qos.hpp"
#include "trocar/dds/topics.hpp"

namespace trocar::dds {

/// A sample type owned in C++: zero-initialised, its sequences freed on destruction
/// (dds_sample_free with DDS_FREE_CONTENTS). Movable, not copyable.
template <TopicType T>
class Sample {
 public:
  Sample() noexcept { std::memset(&value_, 0, sizeof value_); }
  ~Sample() { dds_sample_free(&value_, TopicTraits<T>::descriptor(), DDS_FREE_CONTENTS); }
  Sample(const Sample&) = delete;
  Sample& operator=(const Sample&) = delete;
  Sample(Sample&& other) noexcept : value_(other.value_) {
    std::memset(&other.value_, 0, sizeof other.value_);
  }
  Sample& operator=(Sample&& other) noexcept {
    if (this != &other) {
      dds_sample_free(&value_, TopicTraits<T>::descriptor(), DDS_FREE_CONTENTS);
      value_ = other.value_;
      std::memset(&other.value_, 0, sizeof other.value_);
    }
    return *this;
  }

  T& operator*() noexcept { return value_; }
  const T& operator*() const noexcept { return value_; }
  T* operator->() noexcept { return &value_; }
  const T* operator->() const noexcept { return &value_; }

 private:
  T value_;
};

/// @name Filling sample fields (lifecycle or non-RT; sequences are allocated with dds_alloc).
/// @{
/// Copies `text` into a bounded IDL string (char[N + 1]). @return false (dst untouched) if it
/// does not fit or holds a NUL.
template <std::size_t N>
bool set_string(char (&dst)[N], std::string_view text) noexcept {
  if (text.size() >= N || text.find('\0') != std::string_view::npos) return false;
  std::memcpy(dst, text.data(), text.size());
  dst[text.size()] = '\0';
  return true;
}

/// Makes room for `n` elements in an IDL sequence (keeps the buffer when large enough, so a
/// reused sample stops allocating) and sets its length to n. New buffers are zeroed. Elements that
/// own memory themselves (a sequence of structs with sequences) are not freed on reallocation:
/// free the sample's contents first.
template <class Seq>
void resize_sequence(Seq& seq, std::uint32_t n) {
  using Elem = std::remove_pointer_t<decltype(seq._buffer)>;
  if (seq._buffer == nullptr || seq._maximum < n) {
    const std::size_t bytes = sizeof(Elem) * (n == 0 ? 1 : n);
    auto* buffer = static_cast<Elem*>(dds_alloc(bytes));
    if (buffer == nullptr) throw std::bad_alloc();
    std::memset(static_cast<void*>(buffer), 0, bytes);
    if (seq._buffer != nullptr && seq._release) dds_free(seq._buffer);
    seq._buffer = buffer;
    seq._maximum = n;
    seq._release = true;
  }
  seq._length = n;
}

/// Sets an IDL sequence of arithmetic or enum values from a span.
template <class Seq, class V>
void assign_sequence(Seq& seq, std::span<const V> values) {
  using Elem = std::remove_pointer_t<decltype(seq._buffer)>;
  resize_sequence(seq, static_cast<std::uint32_t>(values.size()));
  for (std::size_t i = 0; i < values.size(); ++i) seq._buffer[i] = static_cast<Elem>(values[i]);
}
template <class Seq, class V>
void assign_sequence(Seq& seq, const std::vector<V>& values) {
  assign_sequence(seq, std::span<const V>(values));
}
/// @}

/// A topic of type T on a participant.
template <TopicType T>
class Topic {
 public:
  /// @param name topic name; empty: TopicTraits<T>::kName.
  explicit Topic(const Participant& participant, std::string name = {})
      : name_(name.empty() ? std::string(TopicTraits<T>::kName) : std::move(name)),
        topic_(dds_create_topic(participant.get(), TopicTraits<T>::descriptor(), name_.c_str(),
                                nullptr, nullptr),
               "dds_create_topic", name_) {}

  [[nodiscard]] dds_entity_t get() const noexcept { return topic_.get(); }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }

 private:
  std::string name_;
  Entity topic_;
};

/// A writer of T. Non-RT only.
template <TopicType T>
class Writer {
 public:
  Writer(const Participant& participant, const Topic<T>& topic, const Qos& qos)
      : writer_(dds_create_writer(participant.get(), topic.get(), qos.get(), nullptr),
                "dds_create_writer", topic.name()) {}

  /// Publishes one sample. @return DDS_RETCODE_OK or Cyclone's error (e.g. DDS_RETCODE_TIMEOUT
  /// when a reliable history stayed full for max_blocking).
  dds_return_t write(const T& sample) noexcept { return dds_write(writer_.get(), &sample); }
  /// Tells readers this writer no longer updates the instance of `sample` (its key).
  dds_return_t unregister(const T& sample) noexcept {
    return dds_unregister_instance(writer_.get(), &sample);
  }

  /// Whether every matched reliable reader has acknowledged every sample written so far. Does
  /// not wait.
  [[nodiscard]] bool acknowledged() const noexcept {
    return dds_wait_for_acks(writer_.get(), 0) == DDS_RETCODE_OK;
  }

  [[nodiscard]] dds_publication_matched_status_t publication_matched() const noexcept {
    dds_publication_matched_status_t s{};
    (void)dds_get_publication_matched_status(writer_.get(), &s);
    return s;
  }
  [[nodiscard]] dds_offered_deadline_missed_status_t offered_deadline_missed() const noexcept {
    dds_offered_deadline_missed_status_t s{};
    (void)dds_get_offered_deadline_missed_status(writer_.get(), &s);
    return s;
  }
  /// Enables the statuses (DDS_…_STATUS bits) that wake a WaitSet this writer is attached to.
  void set_status_mask(std::uint32_t mask) {
    check(dds_set_status_mask(writer_.get(), mask), "dds_set_status_mask");
  }

  [[nodiscard]] dds_entity_t get() const noexcept { return writer_.get(); }

 private:
  Entity writer_;
};

/// A reader of T. Non-RT only.
template <TopicType T>
class Reader {
 public:
  Reader(const Participant& participant, const Topic<T>& topic, const Qos& qos)
      : reader_(dds_create_reader(participant.get(), topic.get(), qos.get(), nullptr),
                "dds_create_reader", topic.name()) {}

  /// Takes up to `max` samples (loaned from Cyclone, returned before this returns) and calls
  /// fn(const T&, const dds_sample_info_t&) for each with valid data; dispose/unregister
  /// notifications are consumed silently. @return samples passed to fn, or Cyclone's error (< 0).
  template <class Fn>
  requires std::invocable<Fn&, const T&, const dds_sample_info_t&> dds_return_t
  take(Fn&& fn, std::size_t max = 16) {
    constexpr std::size_t kBatch = 16;
    std::array<void*, kBatch> buffers{};
    std::array<dds_sample_info_t, kBatch> infos{};
    dds_return_t delivered = 0;
    while (max > 0) {
      const std::size_t batch = max < kBatch ? max : kBatch;
      buffers.fill(nullptr);
      const dds_return_t n = dds_take(reader_.get(), buffers.data(), infos.data(), batch,
                                      static_cast<uint32_t>(batch));
      if (n < 0) return n;
      if (n == 0) break;
      // The loan goes back even when fn throws.
      struct LoanGuard {
        dds_entity_t reader;
        void** buffers;
        dds_return_t n;
        ~LoanGuard() { (void)dds_return_loan(reader, buffers, n); }
      } guard{reader_.get(), buffers.data(), n};
      for (dds_return_t i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        if (infos[k].valid_data) {
          fn(*static_cast<const T*>(buffers[k]), infos[k]);
          ++delivered;
        }
      }
      max -= static_cast<std::size_t>(n);
      if (static_cast<std::size_t>(n) < batch) break;
    }
    return delivered;
  }

  [[nodiscard]] dds_subscription_matched_status_t subscription_matched() const noexcept {
    dds_subscription_matched_status_t s{};
    (void)dds_get_subscription_matched_status(reader_.get(), &s);
    return s;
  }
  /// Reading a status resets its *_change counters.
  [[nodiscard]] dds_liveliness_changed_status_t liveliness_changed() const noexcept {
    dds_liveliness_changed_status_t s{};
    (void)dds_get_liveliness_changed_status(reader_.get(), &s);
    return s;
  }
  [[nodiscard]] dds_requested_deadline_missed_status_t requested_deadline_missed() const noexcept {
    dds_requested_deadline_missed_status_t s{};
    (void)dds_get_requested_deadline_missed_status(reader_.get(), &s);
    return s;
  }
  [[nodiscard]] dds_sample_lost_status_t sample_lost() const noexcept {
    dds_sample_lost_status_t s{};
    (void)dds_get_sample_lost_status(reader_.get(), &s);
    return s;
  }
  /// Enables the statuses (DDS_…_STATUS bits) that wake a WaitSet this reader is attached to.
  void set_status_mask(std::uint32_t mask) {
    check(dds_set_status_mask(reader_.get(), mask), "dds_set_status_mask");
  }

  [[nodiscard]] dds_entity_t get() const noexcept { return reader_.get(); }

 private:
  Entity reader_;
};

/// A waitset for a non-RT DDS loop: attach readers (their enabled statuses), read conditions and
/// a guard condition to wake it (e.g. for shutdown), then wait() with a timeout.
class WaitSet {
 public:
  explicit WaitSet(const Participant& participant);

  /// Attaches an entity; wait() reports `token` when it triggers.
  void attach(dds_entity_t entity, dds_attach_t token);
  void detach(dds_entity_t entity);
  /// Creates a read condition on `reader` (any sample state) and attaches it with `token`; it
  /// triggers as long as the reader holds samples.
  void attach_data(dds_entity_t reader, dds_attach_t token);

  /// Wakes a wait() (from any thread) with the guard token; stays set until clear_wake().
  void wake() noexcept;
  void clear_wake() noexcept;
  /// The token wait() reports for wake().
  static constexpr dds_attach_t kWakeToken = ~dds_attach_t{0};

  /// Blocks until something attached triggers or `timeout` passes.
  /// @return the tokens that triggered (empty on timeout); valid until the next wait().
  /// @throws Error on a Cyclone failure.
  std::span<const dds_attach_t> wait(std::chrono::nanoseconds timeout);

 private:
  Entity waitset_;
  Entity guard_;
  std::vector<Entity> conditions_;
  std::vector<dds_attach_t> triggered_;  // one slot per attached entity
  std::size_t attached_ = 0;
};

}  // namespace trocar::dds
