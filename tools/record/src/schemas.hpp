#pragma once
// The schema texts the recorder writes: idl/trocar.idl whole (embedded at build time, so an
// installed recorder needs no source tree).

#include <string>

namespace trocar::record {

/// idl/trocar.idl as it was at build time.
const std::string& trocar_idl_text();

}  // namespace trocar::record
