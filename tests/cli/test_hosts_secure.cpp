// The locked-down cell on five hosts (demo --hosts 5 --secure). Its own label
// (upstream_flaky): with Fast DDS 2.9.1 the cell's 14 secured participants sometimes never
// finish a handshake under the camera traffic (2 of 6 runs here; docs/testing.md), so
// `tools/manyeyes test` runs it apart and reports it without failing the suite.
#include "hosts_fixture.hpp"

using namespace manyeyes_test;

// The locked-down cell: `security init` makes the CA, identities, governance and permissions;
// the five hosts run secured (authentication, access control, the Alters and joint state
// signed) and catch. A second init into the same directory never overwrites the CA.
TEST_F(Hosts, TheSecuredCellOfFiveHostsCatches) {
  const auto dir = tmp("hosts_security");
  fs::remove_all(dir);
  auto r = run_cli("security init " + dir + " --json " + dir + ".json", "security_init");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto made = load_json(dir + ".json");
  EXPECT_EQ(made["identities"]["commander"]["publish"], nlohmann::json({"manyeyes/robot/alter", "manyeyes/alarms"}));
  EXPECT_TRUE(made["identities"]["recorder"]["publish"].empty());
  EXPECT_NE(read(dir + "/governance.xml").find("<data_protection_kind>SIGN</data_protection_kind>"), std::string::npos);
  r = run_cli("security init " + dir, "security_init_again");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("never overwrites a CA"), std::string::npos) << r.err;
  const auto j = demo("secure", 177, "--hosts 5 --secure " + dir, &r);
  ASSERT_FALSE(j.empty());
  print_hops("secured five hosts", j);
  EXPECT_TRUE(j["secure"].get<bool>());
  EXPECT_EQ(j["hosts"], 5);
  EXPECT_TRUE(j["caught"].get<bool>()) << r.out;
}
