// The Foxglove WebSocket server on loopback, against a websocketpp client speaking the
// ws-protocol by hand: the handshake, the advertisement, subscriptions, the binary message
// frames, and a slow client's bounded queue.
#include <gtest/gtest.h>

#define ASIO_STANDALONE
#include <websocketpp/client.hpp>
#include <websocketpp/config/asio_no_tls_client.hpp>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

#include "foxglove_server.hpp"

using manyeyes::foxglove::FoxgloveServer;
using manyeyes::foxglove::ServerOptions;

namespace {

using WsClient = websocketpp::client<websocketpp::config::asio_client>;
// How long a condition may take to come on loopback before the test names it as missing: a
// bound, not a pause (every wait returns as soon as its condition holds).
constexpr auto kBound = std::chrono::seconds(30);

struct Binary {
  std::uint8_t opcode;
  std::uint32_t subscription;
  std::uint64_t log_time;
  std::string payload;
};

class TestClient {
 public:
  TestClient() {
    ws_.clear_access_channels(websocketpp::log::alevel::all);
    ws_.clear_error_channels(websocketpp::log::elevel::all);
    ws_.init_asio();
    ws_.set_open_handler([this](websocketpp::connection_hdl h) { note([&] { open_ = true, hdl_ = h; }); });
    ws_.set_fail_handler([this](websocketpp::connection_hdl) { note([&] { failed_ = true; }); });
    ws_.set_close_handler([this](websocketpp::connection_hdl) { note([&] { closed_ = true; }); });
    ws_.set_message_handler([this](websocketpp::connection_hdl, WsClient::message_ptr m) {
      {
        // a slow viewer: reading stops while held
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [&] { return !hold_; });
      }
      if (m->get_opcode() == websocketpp::frame::opcode::text) {
        note([&] { text_.push_back(nlohmann::json::parse(m->get_payload())); });
        return;
      }
      const std::string& p = m->get_payload();
      Binary b{static_cast<std::uint8_t>(p[0]), 0, 0, p.substr(13)};
      for (int i = 0; i < 4; ++i)
        b.subscription |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(p[1 + i])) << (8 * i);
      for (int i = 0; i < 8; ++i)
        b.log_time |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(p[5 + i])) << (8 * i);
      note([&] { binary_.push_back(std::move(b)); });
    });
  }
  ~TestClient() {
    release();
    ws_.stop();
    if (thread_.joinable()) thread_.join();
  }
  void connect(int port, bool with_subprotocol = true) {
    websocketpp::lib::error_code ec;
    auto con = ws_.get_connection("ws://127.0.0.1:" + std::to_string(port), ec);
    ASSERT_FALSE(ec) << ec.message();
    if (with_subprotocol) con->add_subprotocol(FoxgloveServer::kSubprotocol);
    ws_.connect(con);
    thread_ = std::thread([this] { ws_.run(); });
  }
  void send(const nlohmann::json& j) {
    websocketpp::lib::error_code ec;
    ws_.send(hdl_, j.dump(), websocketpp::frame::opcode::text, ec);
    ASSERT_FALSE(ec) << ec.message();
  }
  // Waits for `what` (true under the client's lock); false after kBound.
  bool wait(const std::function<bool()>& what) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, kBound, what);
  }
  void hold() {
    note([&] { hold_ = true; });
  }
  void release() {
    note([&] { hold_ = false; });
  }
  bool open_ = false, failed_ = false, closed_ = false, hold_ = false;
  std::vector<nlohmann::json> text_;
  std::vector<Binary> binary_;
  std::mutex mutex_;

 private:
  template <class F>
  void note(F f) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      f();
    }
    cv_.notify_all();
  }
  WsClient ws_;
  websocketpp::connection_hdl hdl_;
  std::condition_variable cv_;
  std::thread thread_;
};

// A server-side condition, woken by the server's on_subscriptions (no polling).
class Subscriptions {
 public:
  explicit Subscriptions(FoxgloveServer& server) {
    server.on_subscriptions = [this] {
      { std::lock_guard<std::mutex> lock(mutex_); }
      cv_.notify_all();
    };
  }
  // false after kBound
  bool wait(const std::function<bool()>& what) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, kBound, what);
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
};

ServerOptions any_port() {
  ServerOptions o;
  o.address = "127.0.0.1";
  o.port = 0;
  return o;
}

// Connects `c`, waits for the advertisement, subscribes `id` to `channel` and waits until the
// server has applied it (use under ASSERT_NO_FATAL_FAILURE).
void subscribe_one(TestClient& c, FoxgloveServer& server, Subscriptions& subs, std::uint32_t id,
                   FoxgloveServer::ChannelId channel) {
  c.connect(server.port());
  ASSERT_TRUE(c.wait([&] { return c.text_.size() >= 2; })) << "no serverInfo and advertise came";
  c.send({{"op", "subscribe"}, {"subscriptions", {{{"id", id}, {"channelId", channel}}}}});
  ASSERT_TRUE(subs.wait([&] { return server.subscribed(channel); })) << "the subscription never reached the server";
}

}  // namespace

TEST(FoxgloveServer, AdvertisesItsChannelsAndSendsASubscriberWhatItAskedFor) {
  FoxgloveServer server(any_port());
  const auto a = server.add_channel({"/a", "json", "foxglove.Log", "{}", "jsonschema"});
  const auto b =
      server.add_channel({"manyeyes/robot/joint_state", "cdr", "JointState", "struct JointState {};", "omgidl"});
  Subscriptions subs(server);
  server.start();
  ASSERT_GT(server.port(), 0);
  TestClient c;
  c.connect(server.port());
  ASSERT_TRUE(c.wait([&] { return c.text_.size() >= 2; })) << "no serverInfo and advertise came";
  EXPECT_EQ(c.text_[0]["op"], "serverInfo");
  ASSERT_EQ(c.text_[1]["op"], "advertise");
  const auto& ch = c.text_[1]["channels"];
  ASSERT_EQ(ch.size(), 2u);
  EXPECT_EQ(ch[1]["id"], b);
  EXPECT_EQ(ch[1]["topic"], "manyeyes/robot/joint_state");
  EXPECT_EQ(ch[1]["encoding"], "cdr");
  EXPECT_EQ(ch[1]["schemaEncoding"], "omgidl");
  EXPECT_EQ(ch[1]["schema"], "struct JointState {};");

  c.send({{"op", "subscribe"}, {"subscriptions", {{{"id", 7}, {"channelId", b}}}}});
  ASSERT_TRUE(subs.wait([&] { return server.subscribed(b); })) << "the subscription never reached the server";
  EXPECT_FALSE(server.subscribed(a));
  for (int k = 0; k < 5; ++k) server.publish(b, 1000 + k, "payload " + std::to_string(k));
  server.publish(a, 1, "nobody asked for this");
  ASSERT_TRUE(c.wait([&] { return c.binary_.size() >= 5; })) << "the 5 messages did not all come";
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(c.binary_[k].opcode, 0x01);
    EXPECT_EQ(c.binary_[k].subscription, 7u);
    EXPECT_EQ(c.binary_[k].log_time, 1000u + k);
    EXPECT_EQ(c.binary_[k].payload, "payload " + std::to_string(k));
  }
  // what the server says it sent is what came
  const auto r = server.report();
  ASSERT_EQ(r["clients"].size(), 1u);
  EXPECT_EQ(r["clients"][0]["channels"]["manyeyes/robot/joint_state"]["sent"], 5);
  EXPECT_EQ(r["clients"][0]["channels"]["manyeyes/robot/joint_state"]["dropped"], 0);

  c.send({{"op", "unsubscribe"}, {"subscriptionIds", {7}}});
  ASSERT_TRUE(subs.wait([&] { return !server.subscribed(b); })) << "the unsubscription never reached the server";
  server.stop();
  EXPECT_TRUE(c.wait([&] { return c.closed_; })) << "the server's stop did not close the connection";
}

TEST(FoxgloveServer, RefusesAClientThatDoesNotSpeakTheProtocol) {
  FoxgloveServer server(any_port());
  server.add_channel({"/a", "json", "foxglove.Log", "{}", "jsonschema"});
  server.start();
  TestClient c;
  c.connect(server.port(), false);
  ASSERT_TRUE(c.wait([&] { return c.failed_ || c.open_; })) << "the handshake never ended";
  EXPECT_TRUE(c.failed_);
  EXPECT_EQ(server.clients_connected(), 0);
}

TEST(FoxgloveServer, AnswersWhatItCannotDoWithAStatus) {
  FoxgloveServer server(any_port());
  server.add_channel({"/a", "json", "foxglove.Log", "{}", "jsonschema"});
  server.start();
  TestClient c;
  c.connect(server.port());
  ASSERT_TRUE(c.wait([&] { return c.text_.size() >= 2; }));
  c.send({{"op", "subscribe"}, {"subscriptions", {{{"id", 1}, {"channelId", 99}}}}});
  ASSERT_TRUE(c.wait([&] { return c.text_.size() >= 3; })) << "no status for a channel never advertised";
  EXPECT_EQ(c.text_[2]["op"], "status");
  EXPECT_NE(c.text_[2]["message"].get<std::string>().find("not advertised"), std::string::npos) << c.text_[2];
  c.send({{"op", "advertise"}, {"channels", nlohmann::json::array()}});
  ASSERT_TRUE(c.wait([&] { return c.text_.size() >= 4; })) << "no status for an op the server lacks";
  EXPECT_NE(c.text_[3]["message"].get<std::string>().find("not supported"), std::string::npos) << c.text_[3];
}

TEST(FoxgloveServer, ALatchedMessageGoesToEachNewSubscriberFirst) {
  FoxgloveServer server(any_port());
  const auto cal =
      server.add_channel({"/camera_0/calibration", "json", "foxglove.CameraCalibration", "{}", "jsonschema"});
  server.start();
  server.publish_latched(cal, 42, "the calibration");
  TestClient c;
  c.connect(server.port());
  ASSERT_TRUE(c.wait([&] { return c.text_.size() >= 2; }));
  c.send({{"op", "subscribe"}, {"subscriptions", {{{"id", 3}, {"channelId", cal}}}}});
  ASSERT_TRUE(c.wait([&] { return !c.binary_.empty(); })) << "the latched calibration never came";
  EXPECT_EQ(c.binary_[0].payload, "the calibration");
  EXPECT_EQ(c.binary_[0].log_time, 42u);
}

// A viewer that stops reading: the publisher goes on without waiting, what its queue cannot
// hold is dropped for it and counted, and everything the server says it sent arrives.
TEST(FoxgloveServer, ASlowClientLosesMessagesCountedAndNeverHoldsThePublisher) {
  ServerOptions o = any_port();
  o.client_queue_bytes = 1u << 20;
  FoxgloveServer server(o);
  const auto ch = server.add_channel({"/camera_0/image", "json", "foxglove.CompressedImage", "{}", "jsonschema"});
  long told = 0;
  server.on_drop = [&](const std::string&, const std::string& topic, long n) {
    EXPECT_EQ(topic, "/camera_0/image");
    told = n;
  };
  Subscriptions subs(server);
  server.start();
  TestClient c;
  ASSERT_NO_FATAL_FAILURE(subscribe_one(c, server, subs, 1, ch));
  c.hold();
  const std::string image(64 * 1024, 'x');
  long published = 0;
  auto dropped = [&] {
    const auto channels = server.report()["clients"][0]["channels"];
    return channels.contains("/camera_0/image") ? channels["/camera_0/image"]["dropped"].get<long>() : 0L;
  };
  // publish until the first drop (the socket's and the kernel's buffers fill first); the
  // bound only stops a server that never drops
  while (published < 20000 && (published % 64 != 0 || dropped() == 0)) server.publish(ch, ++published, image);
  ASSERT_GT(dropped(), 0) << "the queue never filled in " << published << " messages of 64 KiB";
  c.release();
  const long lost = dropped();
  EXPECT_EQ(told, lost);
  // every message not dropped arrives once the client reads again, and is counted sent
  ASSERT_TRUE(c.wait([&] { return static_cast<long>(c.binary_.size()) + lost >= published; }))
      << "the client got " << c.binary_.size() << " of the " << published - lost << " messages not dropped";
  const auto r = server.report()["clients"][0]["channels"]["/camera_0/image"];
  EXPECT_EQ(r["sent"].get<long>(), static_cast<long>(c.binary_.size()));
  EXPECT_EQ(r["sent"].get<long>() + r["dropped"].get<long>(), published);
  EXPECT_EQ(r["unsent"], 0);
}

// The server stops with messages still queued for a client: they go out before the close, and
// what the report says was sent is what came.
TEST(FoxgloveServer, StoppingSendsWhatIsQueuedBeforeTheClose) {
  FoxgloveServer server(any_port());
  const auto ch = server.add_channel({"manyeyes/alarms", "cdr", "Alarm", "struct Alarm {};", "omgidl"});
  Subscriptions subs(server);
  server.start();
  TestClient c;
  ASSERT_NO_FATAL_FAILURE(subscribe_one(c, server, subs, 3, ch));
  // published and stopped at once: within the pump's period, so they are still queued
  constexpr long kMessages = 50;
  for (long k = 0; k < kMessages; ++k) server.publish(ch, k, "alarm " + std::to_string(k));
  server.stop();
  ASSERT_TRUE(c.wait([&] { return c.closed_; })) << "the server's close never came";
  EXPECT_EQ(static_cast<long>(c.binary_.size()), kMessages);
  const auto r = server.report()["clients"][0]["channels"]["manyeyes/alarms"];
  EXPECT_EQ(r["sent"].get<long>(), kMessages);
  EXPECT_EQ(r["unsent"], 0);
  EXPECT_EQ(r["dropped"], 0);
}
