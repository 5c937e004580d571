#include "trocar/view/server.hpp"

// websocketpp over standalone asio (Debian's libwebsocketpp-dev and libasio-dev).
#ifndef ASIO_STANDALONE
#define ASIO_STANDALONE
#endif
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include "trocar/view/client_queue.hpp"
#include "trocar/view/protocol.hpp"

namespace trocar::view {

namespace {

using WsServer = websocketpp::server<websocketpp::config::asio>;
using Hdl = websocketpp::connection_hdl;
using Clock = std::chrono::steady_clock;

/// How often queued frames are handed to the sockets that had no room (their buffers drain
/// meanwhile) and decimations are relaxed.
constexpr std::chrono::milliseconds kPumpPeriod{5};
/// How often each client gets its link report (decimation, skipped frames).
constexpr std::chrono::milliseconds kLinkPeriod{500};

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

std::uint64_t realtime_ns() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}

/// The files of the page: the only paths HTTP serves (no path from a request reaches the disk).
struct StaticFile {
  const char* path;
  const char* file;
  const char* type;
};
constexpr StaticFile kFiles[] = {
    {"/", "index.html", "text/html; charset=utf-8"},
    {"/index.html", "index.html", "text/html; charset=utf-8"},
    {"/view.js", "view.js", "text/javascript; charset=utf-8"},
    {"/uPlot.iife.min.js", "uPlot.iife.min.js", "text/javascript; charset=utf-8"},
    {"/uPlot.min.css", "uPlot.min.css", "text/css; charset=utf-8"},
};

std::string default_web_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "share/trocar-view";
  return (exe.parent_path().parent_path() / "share" / "trocar-view").string();
}

struct Client {
  explicit Client(std::size_t capacity) : queue(capacity) {}
  ClientQueue queue;
  std::map<std::uint32_t, std::uint32_t> subscriptions;  // subscription id → channel id
  std::uint64_t link_seq = 0;
  std::uint64_t stream_sent = 0;
  bool closing = false;
};

}  // namespace

struct ViewServer::Impl {
  explicit Impl(const ViewConfig& c)
      : config(c), web_dir(c.web_dir.empty() ? default_web_dir() : c.web_dir) {
    session = std::to_string(getpid()) + "-" + std::to_string(realtime_ns());
    ws.clear_access_channels(websocketpp::log::alevel::all);
    ws.clear_error_channels(websocketpp::log::elevel::all);
    ws.set_error_channels(websocketpp::log::elevel::rerror | websocketpp::log::elevel::fatal);
    ws.init_asio(&io);
    ws.set_reuse_addr(true);
    ws.set_validate_handler([this](Hdl h) { return validate(h); });
    ws.set_open_handler([this](Hdl h) { on_open(h); });
    ws.set_close_handler([this](Hdl h) { on_close(h); });
    ws.set_fail_handler([this](Hdl h) { on_close(h); });
    ws.set_message_handler([this](Hdl h, WsServer::message_ptr m) { on_message(h, m); });
    ws.set_http_handler([this](Hdl h) { on_http(h); });
    ws.set_tcp_post_init_handler([this](Hdl h) {
      asio::ip::tcp::socket& s = ws.get_con_from_hdl(h)->get_raw_socket();
      // A fixed kernel send buffer (no autotuning to megabytes): a slow client's backlog then
      // waits in the view's queues, where state frames keep their order and telemetry is
      // decimated, instead of in the kernel as stale telemetry ahead of every state frame.
      asio::error_code ec;
      s.set_option(asio::socket_base::send_buffer_size(static_cast<int>(config.socket_send_buffer)),
                   ec);
      s.set_option(asio::ip::tcp::no_delay(true), ec);
    });
    asio::error_code ec;
    const auto address = asio::ip::make_address(config.address, ec);
    if (ec) throw std::runtime_error("address '" + config.address + "': " + ec.message());
    const asio::ip::tcp::endpoint endpoint(address, static_cast<std::uint16_t>(config.port));
    ws.listen(endpoint, ec);
    if (ec) {
      throw std::runtime_error("cannot listen on " + config.address + ":" +
                               std::to_string(config.port) + ": " + ec.message());
    }
    ws.start_accept(ec);
    if (ec) throw std::runtime_error("cannot accept on " + config.address + ": " + ec.message());
    bound_port = ws.get_local_endpoint(ec).port();
  }

  bool validate(Hdl h) {
    auto con = ws.get_con_from_hdl(h);
    for (const std::string& p : con->get_requested_subprotocols()) {
      if (p == kSubprotocol) {
        con->select_subprotocol(kSubprotocol);
        return true;
      }
    }
    con->set_status(websocketpp::http::status_code::bad_request);
    con->set_body(std::string("trocar-view speaks only the subprotocol ") + kSubprotocol + "\n");
    return false;
  }

  void on_open(Hdl h) {
    clients.emplace(h, Client(config.stream_queue));
    totals_clients.fetch_add(1);
    send_text(h, server_info_json(config.arm_id, session));
    send_text(h, advertise_json());
  }

  void on_close(Hdl h) {
    const auto it = clients.find(h);
    if (it == clients.end()) return;
    totals_decimated.fetch_add(it->second.queue.stream_counters().decimated);
    totals_dropped.fetch_add(it->second.queue.stream_counters().dropped);
    clients.erase(it);
  }

  void send_text(Hdl h, const std::string& text) {
    websocketpp::lib::error_code ec;
    ws.send(h, text, websocketpp::frame::opcode::text, ec);
  }

  void refuse(Hdl h, const std::string& reason) {
    totals_refused.fetch_add(1);
    send_text(h, status_json(StatusLevel::kError, reason));
  }

  void on_message(Hdl h, const WsServer::message_ptr& m) {
    const auto it = clients.find(h);
    if (it == clients.end()) return;
    Client& c = it->second;
    const std::string& payload = m->get_payload();
    if (m->get_opcode() == websocketpp::frame::opcode::binary) {
      refuse(h, refusal_of_binary(payload));
      return;
    }
    const ClientRequest r = parse_client_text(payload);
    switch (r.kind) {
      case ClientRequest::Kind::kSubscribe:
        for (const auto& [sub, channel] : r.subscriptions) {
          if (find_channel(channel) == nullptr) {
            send_text(h, status_json(StatusLevel::kError,
                                     "subscribe: no channel " + std::to_string(channel)));
            continue;
          }
          if (c.subscriptions.count(sub) != 0) {
            send_text(h, status_json(StatusLevel::kError, "subscribe: subscription id " +
                                                              std::to_string(sub) + " in use"));
            continue;
          }
          c.subscriptions.emplace(sub, channel);
          // A late joiner gets the current state at once (as DDS transient-local would).
          const auto last = latest.find(channel);
          if (last != latest.end()) {
            c.queue.push_state(Frame{sub, last->second.first, last->second.second});
          }
          if (channel == static_cast<std::uint32_t>(ChannelId::kLink)) queue_link(c);
        }
        pump(h, c);
        break;
      case ClientRequest::Kind::kUnsubscribe:
        for (std::uint32_t sub : r.subscription_ids) c.subscriptions.erase(sub);
        break;
      case ClientRequest::Kind::kRefused:
        refuse(h, r.reason);
        break;
      case ClientRequest::Kind::kInvalid:
        send_text(h, status_json(StatusLevel::kError, "invalid message: " + r.reason));
        break;
    }
  }

  void on_http(Hdl h) {
    auto con = ws.get_con_from_hdl(h);
    con->append_header("Cache-Control", "no-store");
    if (con->get_request().get_method() != "GET") {
      con->set_status(websocketpp::http::status_code::method_not_allowed);
      con->set_body("trocar-view serves GET only (it is read-only)\n");
      return;
    }
    std::string resource = con->get_resource();
    if (const auto q = resource.find('?'); q != std::string::npos) resource.resize(q);
    for (const StaticFile& f : kFiles) {
      if (resource != f.path) continue;
      std::ifstream in(std::filesystem::path(web_dir) / f.file, std::ios::binary);
      if (!in) {
        con->set_status(websocketpp::http::status_code::internal_server_error);
        con->set_body(std::string("trocar-view: cannot read ") + web_dir + "/" + f.file + "\n");
        return;
      }
      std::ostringstream body;
      body << in.rdbuf();
      con->append_header("Content-Type", f.type);
      con->set_status(websocketpp::http::status_code::ok);
      con->set_body(body.str());
      return;
    }
    con->set_status(websocketpp::http::status_code::not_found);
    con->set_body("not found\n");
  }

  void queue_link(Client& c) {
    bool subscribed = false;
    std::uint32_t sub = 0;
    for (const auto& [s, ch] : c.subscriptions) {
      if (ch == static_cast<std::uint32_t>(ChannelId::kLink)) {
        subscribed = true;
        sub = s;
      }
    }
    if (!subscribed) return;
    const StreamCounters& k = c.queue.stream_counters();
    std::ostringstream j;
    j << "{\"seq\":" << ++c.link_seq << ",\"decimation\":" << c.queue.decimation()
      << ",\"offered\":" << k.offered << ",\"sent\":" << c.stream_sent
      << ",\"decimated\":" << k.decimated << ",\"dropped\":" << k.dropped
      << ",\"stream_backlog\":" << c.queue.stream_backlog()
      << ",\"state_backlog\":" << c.queue.state_backlog()
      << ",\"state_sent\":" << c.queue.state_sent() << "}";
    c.queue.push_state(Frame{sub, realtime_ns(), std::make_shared<const std::string>(j.str())});
  }

  /// Hands frames to the socket while its unsent bytes stay below the budget.
  void pump(Hdl h, Client& c) {
    if (c.closing) return;
    auto con = ws.get_con_from_hdl(h);
    if (con->get_state() != websocketpp::session::state::open) return;
    if (c.queue.state_backlog() > config.max_state_backlog) {
      c.closing = true;
      websocketpp::lib::error_code ec;
      con->close(websocketpp::close::status::policy_violation,
                 "client took no state message for too long", ec);
      return;
    }
    while (con->get_buffered_amount() < config.send_buffer_bytes) {
      const bool state = c.queue.state_backlog() > 0;
      std::optional<Frame> f = c.queue.pop();
      if (!f) break;
      if (!state) ++c.stream_sent;
      (void)con->send(message_frame(f->subscription, f->timestamp_ns, *f->payload),
                      websocketpp::frame::opcode::binary);
    }
  }

  void deliver(ChannelId channel, std::uint64_t ts, const std::shared_ptr<const std::string>& p) {
    const auto id = static_cast<std::uint32_t>(channel);
    const ChannelInfo* info = find_channel(id);
    if (info == nullptr) return;
    if (!info->high_rate && channel != ChannelId::kTrajectoryStatus) latest[id] = {ts, p};
    const std::int64_t now = now_ns();
    for (auto& [h, c] : clients) {
      bool any = false;
      for (const auto& [sub, ch] : c.subscriptions) {
        if (ch != id) continue;
        any = true;
        if (info->high_rate) {
          (void)c.queue.offer_stream(Frame{sub, ts, p}, now);
        } else {
          c.queue.push_state(Frame{sub, ts, p});
        }
      }
      if (any) pump(h, c);
    }
  }

  void arm_pump_timer() {
    pump_timer.expires_after(kPumpPeriod);
    pump_timer.async_wait([this](const asio::error_code& ec) {
      if (ec) return;
      const std::int64_t now = now_ns();
      const bool link_due =
          now - last_link_ns >=
          std::chrono::duration_cast<std::chrono::nanoseconds>(kLinkPeriod).count();
      if (link_due) last_link_ns = now;
      for (auto& [h, c] : clients) {
        c.queue.adapt(now);
        if (link_due) queue_link(c);
        pump(h, c);
      }
      arm_pump_timer();
    });
  }

  ViewConfig config;
  std::string web_dir;
  std::string session;
  asio::io_context io;
  WsServer ws;
  asio::steady_timer pump_timer{io};
  std::int64_t last_link_ns = 0;
  std::uint16_t bound_port = 0;
  std::map<Hdl, Client, std::owner_less<Hdl>> clients;
  // The last message of each state channel, for late subscribers.
  std::map<std::uint32_t, std::pair<std::uint64_t, std::shared_ptr<const std::string>>> latest;
  std::atomic<std::uint64_t> totals_clients{0}, totals_refused{0}, totals_decimated{0},
      totals_dropped{0};
};

ViewServer::ViewServer(const ViewConfig& config) : impl_(std::make_unique<Impl>(config)) {}
ViewServer::~ViewServer() = default;

std::uint16_t ViewServer::port() const noexcept { return impl_->bound_port; }

void ViewServer::run() {
  impl_->arm_pump_timer();
  impl_->io.run();
}

void ViewServer::stop() {
  asio::post(impl_->io, [this] {
    websocketpp::lib::error_code ec;
    impl_->ws.stop_listening(ec);
    for (auto& [h, c] : impl_->clients) {
      impl_->ws.close(h, websocketpp::close::status::going_away, "trocar-view stopping", ec);
    }
    impl_->pump_timer.cancel();
    impl_->io.stop();
  });
}

void ViewServer::publish(ChannelId channel, std::uint64_t timestamp_ns, std::string payload) {
  auto p = std::make_shared<const std::string>(std::move(payload));
  asio::post(impl_->io,
             [this, channel, timestamp_ns, p] { impl_->deliver(channel, timestamp_ns, p); });
}

ServerTotals ViewServer::totals() const {
  return ServerTotals{impl_->totals_clients.load(), impl_->totals_refused.load(),
                      impl_->totals_decimated.load(), impl_->totals_dropped.load()};
}

}  // namespace trocar::view
