// trocar-view: a read-only live view of one arm. Subscribes over DDS to its telemetry, state,
// faults, stream and trajectory status and serves them with the Foxglove WebSocket protocol
// (foxglove.websocket.v1, so Foxglove Studio connects as to foxglove_bridge) and its own page,
// on one HTTP port (127.0.0.1 by default).
//
// Exit codes: 0 stopped by SIGINT/SIGTERM; 2 usage or config error; 1 anything else.
#include <pthread.h>
#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>
#include <exception>
#include <thread>

#include "trocar/base/config_error.hpp"
#include "trocar/view/dds_source.hpp"
#include "trocar/view/server.hpp"
#include "trocar/view/view_config.hpp"

int main(int argc, char** argv) {
  using namespace trocar;
  view::ViewConfig config;
  CLI::App app{"trocar-view: the live view of one arm (Foxglove WebSocket protocol and a page)"};
  app.add_option("--arm-id", config.arm_id, "arm to watch (its DDS partition)")
      ->capture_default_str();
  app.add_option("--dds-domain", config.domain_id, "DDS domain id")->capture_default_str();
  app.add_option("--dds-config", config.dds_config,
                 "Cyclone config (path, URI or XML); default: the built-in loopback config");
  app.add_option("--address", config.address,
                 "address to listen on (a loopback one unless --allow-remote)")
      ->capture_default_str();
  app.add_option("--port", config.port, "HTTP and WebSocket port (0: any free one, printed)")
      ->capture_default_str();
  app.add_flag("--allow-remote", config.allow_remote,
               "allow a non-loopback --address (the view has no authentication)");
  app.add_option("--web-dir", config.web_dir,
                 "folder of the page; default: <executable>/../share/trocar-view");
  app.add_option("--stream-queue", config.stream_queue,
                 "telemetry frames queued per client before it is decimated")
      ->capture_default_str();
  app.add_option("--send-buffer", config.send_buffer_bytes,
                 "unsent bytes per client before frames wait in its queue")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    view::validate(config);
  } catch (const base::ConfigError& e) {
    std::fprintf(stderr, "trocar-view: %s\n", e.what());
    return 2;
  }

  // SIGINT/SIGTERM are taken by sigwait below, in no thread asynchronously.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  try {
    view::ViewServer server(config);
    view::DdsSource source(config, [&server](view::ChannelId c, std::uint64_t ts, std::string p) {
      server.publish(c, ts, std::move(p));
    });
    std::printf("trocar-view: arm %s, domain %d, listening on http://%s:%u/\n",
                config.arm_id.c_str(), config.domain_id, config.address.c_str(),
                static_cast<unsigned>(server.port()));
    std::fflush(stdout);
    std::atomic<bool> stop{false};
    std::thread dds_thread([&] { source.run(stop); });
    std::thread io_thread([&] { server.run(); });
    int sig = 0;
    sigwait(&signals, &sig);
    stop.store(true);
    server.stop();
    dds_thread.join();
    io_thread.join();
    const view::ServerTotals t = server.totals();
    std::printf("trocar-view: stopped (clients %llu, refused requests %llu)\n",
                static_cast<unsigned long long>(t.clients),
                static_cast<unsigned long long>(t.refused_requests));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trocar-view: %s\n", e.what());
    return 1;
  }
}
