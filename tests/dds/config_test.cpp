// The project's Cyclone config keeps DDS on loopback, and participants use it explicitly.

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#include "dds_test_support.hpp"
#include "trocar/dds/loopback_config.hpp"

namespace trocar::dds {
namespace {

using namespace testing;

// Run by hand (not through ctest), the binary points Cyclone at the loopback config itself, before
// any participant exists, so implicitly created domains stay on loopback too.
const bool kUriDefaulted = [] {
  if (std::getenv("CYCLONEDDS_URI") == nullptr) {
    setenv("CYCLONEDDS_URI", ("file://" + loopback_config()).c_str(), 0);
  }
  return true;
}();

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(LoopbackConfigTest, BindsToLoopbackOnlyWithoutMulticastAndPeerLocalhost) {
  const std::string xml = read_file(loopback_config());
  ASSERT_FALSE(xml.empty()) << "cannot read " << loopback_config();
  // Exactly one interface, and it is lo.
  const std::regex iface(R"(<NetworkInterface\b[^>]*>)");
  const auto n =
      std::distance(std::sregex_iterator(xml.begin(), xml.end(), iface), std::sregex_iterator());
  EXPECT_EQ(n, 1);
  EXPECT_TRUE(std::regex_search(xml, std::regex(R"(<NetworkInterface\s+name="lo"\s*/>)")));
  EXPECT_TRUE(
      std::regex_search(xml, std::regex(R"(<AllowMulticast>\s*false\s*</AllowMulticast>)")));
  // Every peer is 127.0.0.1.
  const std::regex peer(R"re(<Peer\s+address="([^"]*)")re");
  int peers = 0;
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), peer); it != std::sregex_iterator();
       ++it) {
    EXPECT_EQ((*it)[1].str(), "127.0.0.1");
    ++peers;
  }
  EXPECT_EQ(peers, 1);
  EXPECT_EQ(xml.find("NetworkInterfaceAddress"), std::string::npos);
}

TEST(LoopbackConfigTest, BuiltInCopyIsTheShippedFileAndLoopbackOnly) {
  std::string file = read_file(loopback_config());
  file.erase(0, file.find("?>") + 2);
  const std::string& built_in = loopback_config_xml();
  ASSERT_EQ(built_in.front(), '<');  // inline XML for Cyclone, not a path
  EXPECT_NE(file.find(built_in), std::string::npos) << "the built-in copy differs from the file";
  EXPECT_TRUE(is_loopback_only(built_in));
  EXPECT_TRUE(is_loopback_only(file));
}

TEST(LoopbackConfigTest, IsLoopbackOnlyRefusesOtherInterfacesMulticastAndForeignPeers) {
  const std::string& x = loopback_config_xml();
  EXPECT_FALSE(is_loopback_only(std::regex_replace(x, std::regex("name=\"lo\""), "name=\"eth0\"")));
  EXPECT_FALSE(is_loopback_only(
      std::regex_replace(x, std::regex("<AllowMulticast>false"), "<AllowMulticast>true")));
  EXPECT_FALSE(is_loopback_only(
      std::regex_replace(x, std::regex("<Peer address=\"127.0.0.1\"/>"),
                         "<Peer address=\"127.0.0.1\"/><Peer address=\"10.0.0.7\"/>")));
  // A commented-out element does not count.
  EXPECT_FALSE(is_loopback_only(
      std::regex_replace(x, std::regex("(<NetworkInterface name=\"lo\"/>)"), "<!-- $1 -->")));
}

TEST(LoopbackConfigTest, ParticipantJoinsWithTheBuiltInInlineConfig) {
  // Another domain id than the file-configured one of this process (one config per domain).
  const auto domain = static_cast<dds_domainid_t>(test_domain_id() + 100);
  Participant p(ParticipantOptions{domain, loopback_config_xml()});
  EXPECT_GT(p.get(), 0);
}

TEST(LoopbackConfigTest, CycloneUriPointsAtTheLoopbackConfig) {
  ASSERT_TRUE(kUriDefaulted);
  const char* uri = std::getenv("CYCLONEDDS_URI");
  ASSERT_NE(uri, nullptr);
  EXPECT_EQ(std::string(uri), "file://" + loopback_config())
      << "CYCLONEDDS_URI points elsewhere: DDS traffic could leave loopback";
}

TEST(ParticipantTest, SharesTheDomainAmongParticipantsWithTheSameConfig) {
  Participant a(test_participant_options());
  Participant b(test_participant_options());
  EXPECT_NE(a.get(), b.get());
  EXPECT_EQ(a.domain_id(), b.domain_id());
}

TEST(ParticipantTest, RefusesAnotherConfigForADomainInUse) {
  Participant a(test_participant_options());
  ParticipantOptions other = test_participant_options();
  other.config =
      "<CycloneDDS><Domain><General><AllowMulticast>false</AllowMulticast></General></Domain></"
      "CycloneDDS>";
  try {
    Participant b(other);
    FAIL() << "a second config for the same domain id was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("already in use in this process"), std::string::npos)
        << e.what();
  }
}

TEST(ParticipantTest, RefusesAMissingConfigFileWithItsName) {
  ParticipantOptions options{static_cast<dds_domainid_t>(test_domain_id() + 100),
                             "/nonexistent/cyclone.xml"};
  try {
    Participant p(options);
    FAIL() << "a missing config file was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cyclone.xml"), std::string::npos)
        << e.what();
  }
}

TEST(ParticipantTest, ConfigUriAcceptsPathsUrisAndInlineXml) {
  EXPECT_EQ(config_uri("/a/b.xml"), "file:///a/b.xml");
  EXPECT_EQ(config_uri("file:///a/b.xml"), "file:///a/b.xml");
  EXPECT_EQ(config_uri("<CycloneDDS/>"), "<CycloneDDS/>");
  EXPECT_EQ(config_uri(""), "");
}

}  // namespace
}  // namespace trocar::dds
