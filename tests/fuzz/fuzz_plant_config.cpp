// Fuzz target: the simulated plant's YAML configuration (trocar::plant::parse_plant_config).
//
// Input: the YAML text.
//
// Invariants (abort on violation):
// 1. Only trocar::plant::PlantConfigError leaves the loader (no yaml-cpp exception escapes), and
//    its message starts with the source name.
// 2. An accepted configuration validates again, and the plant can be built from it and stepped
// (twice):
//    every step reports kOk, kSaturated or kNumericalFault (never crashes), and after a kOk or
//    kSaturated step every tracked joint's measured position is finite.

#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "trocar/plant/config.hpp"
#include "trocar/plant/plant.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using trocar::plant::PlantStatus;
  const std::string text(reinterpret_cast<const char*>(data), size);
  trocar::plant::PlantConfig config;
  try {
    config = trocar::plant::parse_plant_config(text, "plant.yaml");
  } catch (const trocar::plant::PlantConfigError& e) {
    const std::string what = e.what();
    TROCAR_FUZZ_CHECK(what.rfind("plant.yaml:", 0) == 0, "message without the source: " + what);
    return 0;
  }
  trocar::plant::validate(config);  // throws → escapes → abort
  trocar::plant::Plant plant(config);
  std::vector<double> torque(static_cast<std::size_t>(plant.tracked_count()), 0.0);
  for (int k = 0; k < 2; ++k) {
    const PlantStatus s = plant.step(torque);
    TROCAR_FUZZ_CHECK(
        s == PlantStatus::kOk || s == PlantStatus::kSaturated || s == PlantStatus::kNumericalFault,
        "unexpected plant status " + std::to_string(static_cast<int>(s)));
    if (s == PlantStatus::kNumericalFault) break;
    for (int i = 0; i < plant.tracked_count(); ++i) {
      TROCAR_FUZZ_CHECK(std::isfinite(plant.measured_position(i)),
                        "non-finite measured position after a successful step");
    }
  }
  return 0;
}
