// A DDS client process that only has a CommandReply reader of one arm (the QoS every client uses),
// says "ready" once the daemon's reply writer is matched, and then waits to be killed. The
// delivery test stops it with SIGSTOP: a reader that is matched but acknowledges nothing.
//
// Usage: reply_reader_client DOMAIN ARM CYCLONE_CONFIG

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "trocar/dds/convert.hpp"
#include "trocar/dds/endpoint.hpp"
#include "trocar/dds/qos.hpp"

int main(int argc, char** argv) {
  using namespace std::chrono_literals;
  using namespace trocar;
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s DOMAIN ARM CYCLONE_CONFIG\n", argv[0]);
    return 2;
  }
  const auto domain = static_cast<dds_domainid_t>(std::strtoul(argv[1], nullptr, 10));
  dds::Participant participant(dds::ParticipantOptions{domain, argv[3]});
  dds::Topic<dds::CommandReplySample> topic(participant);
  dds::Reader<dds::CommandReplySample> reader(participant, topic, dds::reply_qos(argv[2]));
  const auto end = std::chrono::steady_clock::now() + 20s;
  while (reader.subscription_matched().current_count == 0) {
    if (std::chrono::steady_clock::now() > end) {
      std::printf("no reply writer matched in 20 s\n");
      return 1;
    }
    std::this_thread::sleep_for(2ms);
  }
  std::printf("ready\n");
  std::fflush(stdout);
  for (;;) std::this_thread::sleep_for(1s);
}
