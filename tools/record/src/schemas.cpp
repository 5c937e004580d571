#include "schemas.hpp"

#include "trocar_idl_text.inc"

namespace trocar::record {

const std::string& trocar_idl_text() {
  static const std::string text(kTrocarIdlText);
  return text;
}

}  // namespace trocar::record
