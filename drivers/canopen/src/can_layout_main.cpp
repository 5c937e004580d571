// trocar-can-layout: the CAN bus budget of a trocard config's `hal.canopen` section, one line
// per bus at the config's period (`period_s`), then whether the layout is accepted.
//
// Usage: trocar-can-layout CONFIG.yaml
// Exit codes: 0 accepted; 1 refused (the reason names the key and the value); 2 unreadable.
// Only `period_s` and `hal.canopen` are read (strictly); trocard checks the rest of the file.
#include <cstdio>
#include <exception>
#include <string>

#include "trocar/canopen/bus_layout.hpp"
#include "trocar/canopen/config_reader.hpp"

int main(int argc, char** argv) {
  using namespace trocar;
  if (argc != 2) {
    std::fprintf(stderr, "usage: trocar-can-layout CONFIG.yaml\n");
    return 2;
  }
  canopen::CanopenBusConfig c;
  try {
    c = canopen::read_layout_file(argv[1]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[1], e.what());
    return 2;
  }
  std::string refused;
  try {
    if (c.buses.empty()) {
      canopen::validate(c);
    } else {
      canopen::validate_layout(c);
    }
  } catch (const std::exception& e) {
    refused = e.what();
  }
  try {
    std::fputs(canopen::format_layout_loads(c).c_str(), stdout);
  } catch (const std::exception& e) {
    std::printf("no budget: %s\n", e.what());
  }
  if (!refused.empty()) {
    std::printf("refused: %s\n", refused.c_str());
    return 1;
  }
  std::printf("accepted\n");
  return 0;
}
