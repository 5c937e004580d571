#include "trocar/dds/entity.hpp"

namespace trocar::dds {

Error::Error(const std::string& what, dds_return_t code) : std::runtime_error(what), code_(code) {}

const char* retcode_text(dds_return_t code) noexcept { return dds_strretcode(code); }

dds_return_t check(dds_return_t code, const char* call, const std::string& subject) {
  if (code < 0) {
    std::string what = call;
    if (!subject.empty()) what += ": " + subject;
    what += ": ";
    what += retcode_text(code);
    throw Error(what, code);
  }
  return code;
}

Entity::Entity(dds_entity_t handle, const char* call, const std::string& subject)
    : handle_(check(handle, call, subject)) {}

void Entity::reset() noexcept {
  if (handle_ > 0) {
    // Fails harmlessly (DDS_RETCODE_ALREADY_DELETED / BAD_PARAMETER) when a parent was deleted
    // first, which deleted this entity with it.
    (void)dds_delete(handle_);
  }
  handle_ = 0;
}

}  // namespace trocar::dds
