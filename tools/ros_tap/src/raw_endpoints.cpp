#include "trocar/ros_tap/raw_endpoints.hpp"

#include <dds/ddsi/ddsi_keyhash.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <dds/ddsi/ddsi_sertype.h>
#include <dds/ddsi/ddsi_typelib.h>

#include <cstdio>
#include <cstring>
#include <new>
#include <stdexcept>
#include <thread>

#include "trocar/dds/qos.hpp"

namespace trocar::ros_tap {
namespace {

// The writer's sertype: Cyclone's C "class" (ops tables) around the descriptor whose type name
// and type information it announces. `c` first: Cyclone hands back &c.
struct RawSertype {
  ddsi_sertype c;
  const dds_topic_descriptor_t* descriptor;
};

// One sample's bytes. The storage is padded with zeros to a multiple of 4 because Cyclone reads
// up to the next multiple of 4 of the size (DDSI pads payloads); the size is the sample's own.
struct RawSerdata {
  ddsi_serdata c;
  std::vector<unsigned char> bytes;  // padded
  std::uint32_t size = 0;
};

const RawSertype& raw_type(const ddsi_sertype* t) {
  return *reinterpret_cast<const RawSertype*>(t);
}
RawSerdata& raw_data(ddsi_serdata* d) { return *reinterpret_cast<RawSerdata*>(d); }
const RawSerdata& raw_data(const ddsi_serdata* d) {
  return *reinterpret_cast<const RawSerdata*>(d);
}

RawSerdata* new_serdata(const ddsi_sertype* type, ddsi_serdata_kind kind, std::size_t size) {
  auto* d = new (std::nothrow) RawSerdata;
  if (d == nullptr) return nullptr;
  ddsi_serdata_init(&d->c, type, kind);
  // Keyless: every sample is the one instance, so every serdata hashes alike.
  d->c.hash = type->serdata_basehash;
  d->size = static_cast<std::uint32_t>(size);
  d->bytes.assign((size + 3) & ~std::size_t{3}, 0);
  return d;
}

// ---- serdata ops ------------------------------------------------------------------------------

bool sd_eqkey(const ddsi_serdata*, const ddsi_serdata*) { return true; }  // keyless
std::uint32_t sd_get_size(const ddsi_serdata* d) { return raw_data(d).size; }

// Only the writer's side exists (nothing reads this topic in the tap's process).
ddsi_serdata* sd_from_ser(const ddsi_sertype*, ddsi_serdata_kind, const nn_rdata*, std::size_t) {
  return nullptr;
}

ddsi_serdata* sd_from_ser_iov(const ddsi_sertype* type, ddsi_serdata_kind kind,
                              ddsrt_msg_iovlen_t niov, const ddsrt_iovec_t* iov, std::size_t size) {
  RawSerdata* d = new_serdata(type, kind, size);
  if (d == nullptr) return nullptr;
  std::size_t at = 0;
  for (ddsrt_msg_iovlen_t i = 0; i < niov && at < size; ++i) {
    const std::size_t n = std::min(static_cast<std::size_t>(iov[i].iov_len), size - at);
    std::memcpy(d->bytes.data() + at, iov[i].iov_base, n);
    at += n;
  }
  return &d->c;
}

ddsi_serdata* sd_from_keyhash(const ddsi_sertype*, const ddsi_keyhash*) { return nullptr; }
ddsi_serdata* sd_from_sample(const ddsi_sertype*, ddsi_serdata_kind, const void*) {
  return nullptr;
}

void sd_to_ser(const ddsi_serdata* d, std::size_t off, std::size_t sz, void* buf) {
  std::memcpy(buf, raw_data(d).bytes.data() + off, sz);
}

ddsi_serdata* sd_to_ser_ref(const ddsi_serdata* d, std::size_t off, std::size_t sz,
                            ddsrt_iovec_t* ref) {
  ref->iov_base = const_cast<unsigned char*>(raw_data(d).bytes.data() + off);
  ref->iov_len = static_cast<decltype(ref->iov_len)>(sz);
  return ddsi_serdata_ref(d);
}

void sd_to_ser_unref(ddsi_serdata* d, const ddsrt_iovec_t*) { ddsi_serdata_unref(d); }

// Readers in this process would need the bytes deserialized: not supported (see the header).
bool sd_to_sample(const ddsi_serdata*, void*, void**, void*) { return false; }

// The instance's key-only serdata (keyless: empty), kept by Cyclone's instance map.
ddsi_serdata* sd_to_untyped(const ddsi_serdata* d) {
  RawSerdata* k = new_serdata(d->type, SDK_KEY, 0);
  if (k == nullptr) return nullptr;
  k->c.type = nullptr;
  return &k->c;
}

bool sd_untyped_to_sample(const ddsi_sertype*, const ddsi_serdata*, void*, void**, void*) {
  return true;  // keyless: there is no key to fill in
}

void sd_free(ddsi_serdata* d) { delete &raw_data(d); }

std::size_t sd_print(const ddsi_sertype*, const ddsi_serdata* d, char* buf, std::size_t size) {
  const int n = std::snprintf(buf, size, "(%u raw bytes)", static_cast<unsigned>(raw_data(d).size));
  return n < 0 ? 0 : static_cast<std::size_t>(n);
}

void sd_get_keyhash(const ddsi_serdata*, ddsi_keyhash* buf, bool) {
  std::memset(buf->value, 0, sizeof buf->value);
}

const ddsi_serdata_ops kSerdataOps = {
    .eqkey = sd_eqkey,
    .get_size = sd_get_size,
    .from_ser = sd_from_ser,
    .from_ser_iov = sd_from_ser_iov,
    .from_keyhash = sd_from_keyhash,
    .from_sample = sd_from_sample,
    .to_ser = sd_to_ser,
    .to_ser_ref = sd_to_ser_ref,
    .to_ser_unref = sd_to_ser_unref,
    .to_sample = sd_to_sample,
    .to_untyped = sd_to_untyped,
    .untyped_to_sample = sd_untyped_to_sample,
    .free = sd_free,
    .print = sd_print,
    .get_keyhash = sd_get_keyhash,
#ifdef DDS_HAS_SHM
    .get_sample_size = nullptr,
    .from_iox_buffer = nullptr,
#endif
};

// ---- sertype ops ------------------------------------------------------------------------------

void st_free(ddsi_sertype* t) {
  ddsi_sertype_fini(t);
  delete reinterpret_cast<RawSertype*>(t);
}

// The tap never makes samples of this type: these only have to be harmless.
void st_zero_samples(const ddsi_sertype*, void*, std::size_t) {}
void st_realloc_samples(void** ptrs, const ddsi_sertype*, void*, std::size_t, std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) ptrs[i] = nullptr;
}
void st_free_samples(const ddsi_sertype*, void**, std::size_t, dds_free_op_t) {}

bool st_equal(const ddsi_sertype* a, const ddsi_sertype* b) {
  return raw_type(a).descriptor == raw_type(b).descriptor;
}
std::uint32_t st_hash(const ddsi_sertype* t) {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(raw_type(t).descriptor));
}

ddsi_sertype_cdr_data_t type_information(const ddsi_sertype* t) {
  const auto& ti = raw_type(t).descriptor->type_information;
  return {ti.sz, ti.data};
}

// The type information and mapping of the descriptor, as Cyclone's own sertype gives them.
ddsi_typeinfo_t* st_type_info(const ddsi_sertype* t) {
  const ddsi_sertype_cdr_data_t ser = type_information(t);
  return ser.sz == 0 ? nullptr : ddsi_typeinfo_deser(&ser);
}
ddsi_typemap_t* st_type_map(const ddsi_sertype* t) {
  const auto& tm = raw_type(t).descriptor->type_mapping;
  const ddsi_sertype_cdr_data_t ser{tm.sz, tm.data};
  return ser.sz == 0 ? nullptr : ddsi_typemap_deser(&ser);
}
ddsi_typeid_t* st_type_id(const ddsi_sertype* t, ddsi_typeid_kind_t kind) {
  ddsi_typeinfo_t* info = st_type_info(t);
  if (info == nullptr) return nullptr;
  ddsi_typeid_t* id = ddsi_typeinfo_typeid(info, kind);
  ddsi_typeinfo_fini(info);
  dds_free(info);
  return id;
}

const ddsi_sertype_ops kSertypeOps = {
    .version = ddsi_sertype_v0,
    .arg = nullptr,
    .free = st_free,
    .zero_samples = st_zero_samples,
    .realloc_samples = st_realloc_samples,
    .free_samples = st_free_samples,
    .equal = st_equal,
    .hash = st_hash,
    .type_id = st_type_id,
    .type_map = st_type_map,
    .type_info = st_type_info,
    .derive_sertype = nullptr,
    .get_serialized_size = nullptr,
    .serialize_into = nullptr,
};

struct QosDeleter {
  void operator()(dds_qos_t* q) const noexcept { dds_delete_qos(q); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

// ROS 2's default profile as rmw_cyclonedds sets it, plain CDR (XCDR1) only: the bytes carry
// encapsulation CDR_LE/CDR_BE, and a peer that asks for XCDR1 only (as ROS 2 does) matches.
QosPtr make_qos(const EndpointQos& q) {
  if (q.depth < 1) {
    throw std::invalid_argument("depth: " + std::to_string(q.depth) +
                                " (a keep-last depth is >= 1)");
  }
  QosPtr qos(dds_create_qos());
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, q.depth);
  dds_qset_durability(qos.get(),
                      q.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  if (!q.partition.empty()) dds_qset_partition1(qos.get(), q.partition.c_str());
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos.get(), 1, &xcdr1);
  return qos;
}

std::uint32_t publication_matched(dds_entity_t writer) {
  dds_publication_matched_status_t s{};
  dds::check(dds_get_publication_matched_status(writer, &s), "dds_get_publication_matched_status");
  return s.current_count;
}

}  // namespace

// ---- RawReader --------------------------------------------------------------------------------

RawReader::RawReader(const dds::Participant& participant, const std::string& topic,
                     const RosType& type, const EndpointQos& qos) {
  const QosPtr q = make_qos(qos);
  topic_ = dds::Entity(
      dds_create_topic(participant.get(), type.descriptor, topic.c_str(), nullptr, nullptr),
      "dds_create_topic", topic);
  reader_ = dds::Entity(dds_create_reader(participant.get(), topic_.get(), q.get(), nullptr),
                        "dds_create_reader", topic);
  dds::check(dds_set_status_mask(reader_.get(), DDS_DATA_AVAILABLE_STATUS), "dds_set_status_mask",
             topic);
  waitset_ = dds::Entity(dds_create_waitset(participant.get()), "dds_create_waitset", topic);
  dds::check(dds_waitset_attach(waitset_.get(), reader_.get(), reader_.get()), "dds_waitset_attach",
             topic);
}

RawReader::~RawReader() = default;

std::vector<RawSample> RawReader::take(std::chrono::nanoseconds timeout) {
  std::vector<RawSample> out;
  (void)dds_waitset_wait(waitset_.get(), nullptr, 0, dds::to_duration(timeout));
  constexpr std::uint32_t kBatch = 64;
  for (;;) {
    ddsi_serdata* data[kBatch] = {};
    dds_sample_info_t info[kBatch];
    const dds_return_t n = dds_takecdr(reader_.get(), data, kBatch, info, DDS_ANY_STATE);
    dds::check(n, "dds_takecdr");
    for (dds_return_t i = 0; i < n; ++i) {
      if (info[i].valid_data) {
        RawSample s;
        s.stamp_ns = info[i].source_timestamp;
        s.bytes.resize(ddsi_serdata_size(data[i]));
        ddsi_serdata_to_ser(data[i], 0, s.bytes.size(), s.bytes.data());
        out.push_back(std::move(s));
      }
      ddsi_serdata_unref(data[i]);
    }
    if (n < static_cast<dds_return_t>(kBatch)) break;
  }
  return out;
}

std::uint32_t RawReader::matched() const {
  dds_subscription_matched_status_t s{};
  dds::check(dds_get_subscription_matched_status(reader_.get(), &s),
             "dds_get_subscription_matched_status");
  return s.current_count;
}

// ---- RawWriter --------------------------------------------------------------------------------

RawWriter::RawWriter(const dds::Participant& participant, const std::string& topic,
                     const RosType& type, const EndpointQos& qos) {
  const QosPtr q = make_qos(qos);
  auto* st = new RawSertype{};
  st->descriptor = type.descriptor;
  ddsi_sertype_init(&st->c, type.descriptor->m_typename, &kSertypeOps, &kSerdataOps,
                    type.descriptor->m_nkeys == 0);
  sertype_ = &st->c;
  // On success Cyclone owns the sertype (it may swap in an equal one it already has); on failure
  // it is still ours.
  const dds_entity_t t = dds_create_topic_sertype(participant.get(), topic.c_str(), &sertype_,
                                                  nullptr, nullptr, nullptr);
  if (t < 0) {
    st_free(sertype_);
    sertype_ = nullptr;
  }
  topic_ = dds::Entity(t, "dds_create_topic_sertype", topic);
  writer_ = dds::Entity(dds_create_writer(participant.get(), topic_.get(), q.get(), nullptr),
                        "dds_create_writer", topic);
}

RawWriter::~RawWriter() = default;

std::uint32_t RawWriter::matched() const { return publication_matched(writer_.get()); }

bool RawWriter::wait_matched(std::uint32_t readers, std::chrono::nanoseconds timeout) const {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (matched() < readers) {
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

void RawWriter::write(std::span<const std::uint8_t> bytes) {
  if (bytes.empty()) throw std::invalid_argument("an empty sample cannot be written");
  ddsrt_iovec_t iov{};
  iov.iov_base = const_cast<std::uint8_t*>(bytes.data());
  iov.iov_len = static_cast<decltype(iov.iov_len)>(bytes.size());
  ddsi_serdata* d = ddsi_serdata_from_ser_iov(sertype_, SDK_DATA, 1, &iov, bytes.size());
  if (d == nullptr) throw dds::Error("ddsi_serdata_from_ser_iov: out of memory", DDS_RETCODE_ERROR);
  // dds_writecdr takes the reference.
  dds::check(dds_writecdr(writer_.get(), d), "dds_writecdr");
}

bool RawWriter::wait_acknowledged(std::chrono::nanoseconds timeout) const {
  return dds_wait_for_acks(writer_.get(), dds::to_duration(timeout)) == DDS_RETCODE_OK;
}

}  // namespace trocar::ros_tap
