#pragma once
// A Foxglove WebSocket server (the ws-protocol's `foxglove.websocket.v1` subprotocol, on
// websocketpp): it advertises channels, takes subscriptions and sends each subscriber the
// messages published on a channel. It knows nothing of DDS: the bridge (bridge.hpp) feeds it.
//
// A slow client never slows the publisher. publish() only appends to each subscriber's own
// queue, bounded in bytes; a message that does not fit is dropped for that client and counted
// (on_drop is told, the bridge alarms). One I/O thread hands queued messages to the socket
// while the socket's own send buffer stays under kSocketHighWater.
#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace manyeyes::foxglove {

struct ChannelSpec {
  std::string topic, encoding, schema_name, schema, schema_encoding;
};

struct ServerOptions {
  std::string address = "0.0.0.0";
  int port = 8765;  // 0: any free port (port() tells which)
  std::string name = "manyeyes";
  std::size_t client_queue_bytes = 8u << 20;  // per client: beyond it a message is dropped for that client
};

class FoxgloveServer {
 public:
  using ChannelId = std::uint32_t;
  static constexpr std::size_t kSocketHighWater = 1u << 20;  // bytes the socket may hold unsent
  static constexpr const char* kSubprotocol = "foxglove.websocket.v1";

  explicit FoxgloveServer(ServerOptions options);
  ~FoxgloveServer();
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  // Channels are added before start(); ids count from 1.
  ChannelId add_channel(ChannelSpec spec);
  // Listens; throws std::runtime_error naming the address and port when it cannot.
  void start();
  void stop();  // closes every connection and joins the I/O thread
  int port() const { return bound_port_; }

  // Whether any client subscribes to the channel (a cheap check: publishers skip the encoding
  // of channels nobody watches).
  bool subscribed(ChannelId channel) const;
  // Thread-safe. `log_time_ns`: the message's time (the sample's source stamp).
  void publish(ChannelId channel, std::uint64_t log_time_ns, const std::string& payload);
  // Kept and sent to each new subscriber first (a camera's calibration, which comes rarely).
  void publish_latched(ChannelId channel, std::uint64_t log_time_ns, const std::string& payload);

  // Told after a client's subscribe or unsubscribe has been applied (on the I/O thread), so a
  // waiter on subscribed() is woken rather than polling.
  std::function<void()> on_subscriptions;
  // Drops for a client: (client address, channel topic, that client's drops so far).
  std::function<void(const std::string&, const std::string&, long)> on_drop;

  // clients (now and total), and per client and channel the messages sent (handed to its
  // socket), dropped (its queue was full) and unsent (still queued when it went)
  nlohmann::json report() const;
  long clients_connected() const;

 private:
  struct Client;
  struct Impl;
  void pump(const std::error_code& e);  // the I/O thread, every kPumpPeriod
  void enqueue(Client& client, std::uint32_t subscription, std::uint64_t log_time_ns, const std::string& payload,
               const std::string& topic);
  std::unique_ptr<Impl> impl_;
  ServerOptions options_;
  std::vector<ChannelSpec> channels_;
  int bound_port_ = 0;
};

}  // namespace manyeyes::foxglove
