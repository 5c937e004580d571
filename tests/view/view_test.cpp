// trocar-view's parts without a network: the per-client queues (state never dropped, telemetry
// decimated and counted), the protocol's frames and its reading of client messages (read-only),
// and the config's checks.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "trocar/base/config_error.hpp"
#include "trocar/view/client_queue.hpp"
#include "trocar/view/protocol.hpp"
#include "trocar/view/view_config.hpp"

namespace trocar::view {
namespace {

Frame frame(std::uint32_t sub, std::uint64_t n) {
  return Frame{sub, n, std::make_shared<const std::string>(std::to_string(n))};
}

TEST(ClientQueueTest, StateFramesAreNeverDroppedHoweverManyWaitAndGoFirst) {
  ClientQueue q(4);
  for (std::uint64_t i = 0; i < 10000; ++i) q.push_state(frame(1, i));
  for (std::uint64_t i = 0; i < 100; ++i) (void)q.offer_stream(frame(2, i), 0);
  EXPECT_EQ(q.state_backlog(), 10000U);
  for (std::uint64_t i = 0; i < 10000; ++i) {
    const auto f = q.pop();
    ASSERT_TRUE(f);
    ASSERT_EQ(f->subscription, 1U);
    ASSERT_EQ(f->timestamp_ns, i) << "state frames out of order or lost";
  }
  const auto next = q.pop();
  ASSERT_TRUE(next);
  EXPECT_EQ(next->subscription, 2U);
}

TEST(ClientQueueTest, AClientThatKeepsUpGetsEveryHighRateFrameUndecimated) {
  ClientQueue q(4);
  for (std::uint64_t i = 0; i < 1000; ++i) {
    ASSERT_TRUE(q.offer_stream(frame(2, i), 0));
    const auto f = q.pop();
    ASSERT_TRUE(f);
    ASSERT_EQ(f->timestamp_ns, i);
  }
  EXPECT_EQ(q.decimation(), 1U);
  EXPECT_EQ(q.stream_counters().decimated, 0U);
  EXPECT_EQ(q.stream_counters().dropped, 0U);
}

TEST(ClientQueueTest, ASlowClientIsDecimatedAndEverySkippedFrameIsCounted) {
  ClientQueue q(8);
  // Nothing taken: the lane fills, the oldest go and the decimation doubles each time.
  for (std::uint64_t i = 0; i < 1000; ++i) (void)q.offer_stream(frame(2, i), 0);
  const StreamCounters& c = q.stream_counters();
  EXPECT_GT(q.decimation(), 1U);
  EXPECT_EQ(c.offered, 1000U);
  EXPECT_EQ(c.queued + c.decimated, c.offered) << "a frame neither queued nor counted skipped";
  EXPECT_EQ(c.queued - c.dropped, q.stream_backlog()) << "a queued frame neither held nor counted";
  EXPECT_EQ(q.stream_backlog(), 8U);
  EXPECT_GT(c.decimated, 0U);
  EXPECT_GT(c.dropped, 0U);
  // The newest frame is always the last queued: a slow client still sees current data.
  std::uint64_t last = 0;
  while (const auto f = q.pop()) last = f->timestamp_ns;
  EXPECT_GE(last, 1000U - q.decimation());
}

TEST(ClientQueueTest, DecimationRelaxesOnceTheClientKeepsUpAgain) {
  ClientQueue q(4);
  for (std::uint64_t i = 0; i < 100; ++i) (void)q.offer_stream(frame(2, i), 0);
  const std::uint32_t slow = q.decimation();
  ASSERT_GT(slow, 1U);
  while (q.pop()) {
  }
  q.adapt(ClientQueue::kRelaxAfterNs / 2);
  EXPECT_EQ(q.decimation(), slow) << "relaxed before kRelaxAfterNs without drops";
  q.adapt(ClientQueue::kRelaxAfterNs);
  EXPECT_EQ(q.decimation(), slow / 2);
}

TEST(ClientQueueTest, DecimationStopsAtItsBound) {
  ClientQueue q(1);
  for (std::uint64_t i = 0; i < 100000; ++i) (void)q.offer_stream(frame(2, i), 0);
  EXPECT_EQ(q.decimation(), kMaxDecimation);
}

TEST(ProtocolTest, MessageFrameIsOpcodeSubscriptionTimestampLittleEndianThenPayload) {
  const std::string f = message_frame(0x01020304U, 0x0A0B0C0D0E0F1011ULL, "{}");
  ASSERT_EQ(f.size(), 1U + 4U + 8U + 2U);
  const auto b = [&](std::size_t i) { return static_cast<unsigned char>(f[i]); };
  EXPECT_EQ(b(0), 0x01);
  EXPECT_EQ(b(1), 0x04);
  EXPECT_EQ(b(4), 0x01);
  EXPECT_EQ(b(5), 0x11);
  EXPECT_EQ(b(12), 0x0A);
  EXPECT_EQ(f.substr(13), "{}");
}

TEST(ProtocolTest, ServerInfoOffersNoCapabilityAndEveryChannelIsJsonWithAJsonSchema) {
  const auto info = nlohmann::json::parse(server_info_json("arm7", "s"));
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_TRUE(info["capabilities"].empty()) << info.dump();
  EXPECT_EQ(info["metadata"]["arm_id"], "arm7");
  const auto adv = nlohmann::json::parse(advertise_json());
  ASSERT_EQ(adv["channels"].size(), channel_count());
  for (const auto& c : adv["channels"]) {
    EXPECT_EQ(c["encoding"], "json");
    EXPECT_EQ(c["schemaEncoding"], "jsonschema");
    EXPECT_FALSE(
        nlohmann::json::parse(c["schema"].get<std::string>(), nullptr, false).is_discarded())
        << c["topic"];
  }
}

TEST(ProtocolTest, SubscribeAndUnsubscribeAreReadWithTheirIds) {
  const ClientRequest s = parse_client_text(
      R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":1},{"id":7,"channelId":2}]})");
  ASSERT_EQ(s.kind, ClientRequest::Kind::kSubscribe);
  ASSERT_EQ(s.subscriptions.size(), 2U);
  EXPECT_EQ(s.subscriptions[1], std::make_pair(7U, 2U));
  const ClientRequest u = parse_client_text(R"({"op":"unsubscribe","subscriptionIds":[7]})");
  ASSERT_EQ(u.kind, ClientRequest::Kind::kUnsubscribe);
  EXPECT_EQ(u.subscription_ids, std::vector<std::uint32_t>{7});
}

TEST(ProtocolTest, EveryWayOfCommandingIsRefusedNamingWhy) {
  for (
      const char* text :
      {R"({"op":"advertise","channels":[{"id":1,"topic":"/cmd","encoding":"json","schemaName":"x"}]})",
       R"({"op":"setParameters","parameters":[{"name":"mode","value":1}]})",
       R"({"op":"getParameters","parameterNames":["mode"]})",
       R"({"op":"subscribeConnectionGraph"})",
       R"({"op":"fetchAsset","uri":"file:///etc/passwd","requestId":1})"}) {
    const ClientRequest r = parse_client_text(text);
    EXPECT_EQ(r.kind, ClientRequest::Kind::kRefused) << text;
    EXPECT_NE(r.reason.find("refused"), std::string::npos) << r.reason;
  }
  EXPECT_NE(refusal_of_binary(std::string("\x01\x00\x00\x00\x01{}", 7)).find("read-only"),
            std::string::npos);
  EXPECT_NE(refusal_of_binary(std::string("\x02\x00", 2)).find("service call refused"),
            std::string::npos);
}

TEST(ProtocolTest, MalformedClientMessagesAreInvalidNotRefusedAndNeverThrow) {
  for (const char* text :
       {"", "[]", "{", R"({"op":1})", R"({"op":"subscribe"})",
        R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})",
        R"({"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":1}]})",
        R"({"op":"unsubscribe","subscriptionIds":["a"]})"}) {
    const ClientRequest r = parse_client_text(text);
    EXPECT_EQ(r.kind, ClientRequest::Kind::kInvalid) << text;
    EXPECT_FALSE(r.reason.empty()) << text;
  }
}

std::string refusal(const ViewConfig& c) {
  try {
    validate(c);
  } catch (const base::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ViewConfigTest, DefaultsAreValidAndListenOnLoopback) {
  const ViewConfig c;
  EXPECT_EQ(refusal(c), "");
  EXPECT_EQ(c.address, "127.0.0.1");
  EXPECT_TRUE(is_loopback_address("::1"));
  EXPECT_TRUE(is_loopback_address("127.1.2.3"));
  EXPECT_FALSE(is_loopback_address("0.0.0.0"));
}

TEST(ViewConfigTest, BadFieldsAreRefusedNamingFieldAndValue) {
  ViewConfig c;
  c.address = "0.0.0.0";
  EXPECT_NE(refusal(c).find("address: '0.0.0.0': not a loopback address"), std::string::npos)
      << refusal(c);
  c.allow_remote = true;
  EXPECT_EQ(refusal(c), "");
  c.address = "localhost";
  EXPECT_NE(refusal(c).find("address: 'localhost': not an IPv4 or IPv6"), std::string::npos);
  c = ViewConfig{};
  c.port = 70000;
  EXPECT_NE(refusal(c).find("port: 70000"), std::string::npos);
  c = ViewConfig{};
  c.arm_id = "*";
  EXPECT_NE(refusal(c).find("arm_id: '*'"), std::string::npos);
  c = ViewConfig{};
  c.domain_id = 233;
  EXPECT_NE(refusal(c).find("domain_id: 233"), std::string::npos);
  c = ViewConfig{};
  c.stream_queue = 0;
  EXPECT_NE(refusal(c).find("stream_queue: 0"), std::string::npos);
}

}  // namespace
}  // namespace trocar::view
