#include "foxglove_server.hpp"

#define ASIO_STANDALONE
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace manyeyes::foxglove {

using WsServer = websocketpp::server<websocketpp::config::asio>;
using Hdl = websocketpp::connection_hdl;

namespace {
constexpr std::uint8_t kMessageData = 0x01;                  // ws-protocol binary opcode: Message Data
constexpr auto kPumpPeriod = std::chrono::milliseconds(10);  // the socket drains without telling us
constexpr std::size_t kMaxClientReports = 64;                // of clients gone, in report()

void put_le(std::string& out, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
}  // namespace

struct FoxgloveServer::Client {
  Hdl hdl;
  std::string address;
  std::map<std::uint32_t, ChannelId> subscriptions;  // subscription id -> channel
  struct Pending {
    ChannelId channel;
    std::shared_ptr<const std::string> frame;
  };
  std::deque<Pending> queue;
  std::size_t queued_bytes = 0;
  // sent: handed to the socket; dropped: did not fit the queue; unsent: still queued when the
  // client went (it closed, or the server stopped with the socket already gone)
  std::map<ChannelId, long> sent, dropped, unsent;
};

struct FoxgloveServer::Impl {
  asio::io_context io;
  WsServer ws;
  std::unique_ptr<asio::steady_timer> pump_timer;
  std::thread thread;
  mutable std::mutex mutex;
  std::map<Hdl, std::shared_ptr<Client>, std::owner_less<Hdl>> clients;
  std::map<ChannelId, std::pair<std::uint64_t, std::string>> latched;
  std::vector<std::atomic<int>> subscribers;  // per channel id - 1
  long clients_total = 0;
  std::vector<nlohmann::json> closed_clients;  // the reports of clients gone
  bool running = false;
  long handler_failures = 0;
  std::string last_failure;
  explicit Impl(std::size_t channels) : subscribers(channels) {}
};

FoxgloveServer::FoxgloveServer(ServerOptions options) : options_(std::move(options)) {}

FoxgloveServer::~FoxgloveServer() { stop(); }

FoxgloveServer::ChannelId FoxgloveServer::add_channel(ChannelSpec spec) {
  if (impl_) throw std::logic_error("FoxgloveServer: channels are added before start()");
  channels_.push_back(std::move(spec));
  return static_cast<ChannelId>(channels_.size());
}

namespace {
template <typename Client>
nlohmann::json client_report(const Client& c, const std::vector<ChannelSpec>& channels, bool connected) {
  nlohmann::json per = nlohmann::json::object();
  auto add = [&](const std::map<std::uint32_t, long>& m, const char* key) {
    for (const auto& [id, n] : m) per[channels[id - 1].topic][key] = n;
  };
  add(c.sent, "sent");
  add(c.dropped, "dropped");
  add(c.unsent, "unsent");
  for (auto& [topic, v] : per.items())
    for (const char* key : {"sent", "dropped", "unsent"})
      if (!v.contains(key)) v[key] = 0;
  return {{"address", c.address}, {"connected", connected}, {"queued", c.queue.size()}, {"channels", per}};
}

// What is still queued for a client that can no longer be sent to: counted, never lost silently.
template <typename Client>
void count_unsent(Client& c) {
  for (const auto& p : c.queue) ++c.unsent[p.channel];
  c.queue.clear();
  c.queued_bytes = 0;
}

// Hands queued messages to the socket while it holds under `room` unsent bytes (at least one
// into an empty socket, however large); each is counted sent as it is handed over.
template <typename Client, typename Connection>
void send_queued(std::mutex& mutex, Client& c, Connection& con, std::size_t room) {
  std::vector<std::shared_ptr<const std::string>> out;
  {
    std::lock_guard<std::mutex> lock(mutex);
    while (!c.queue.empty() && (room > 0 || (out.empty() && con.get_buffered_amount() == 0))) {
      typename Client::Pending p = std::move(c.queue.front());
      c.queue.pop_front();
      c.queued_bytes -= p.frame->size();
      room = room > p.frame->size() ? room - p.frame->size() : 0;
      ++c.sent[p.channel];
      out.push_back(std::move(p.frame));
    }
  }
  for (auto& f : out) con.send(f->data(), f->size(), websocketpp::frame::opcode::binary);
}
}  // namespace

void FoxgloveServer::start() {
  if (impl_) return;
  impl_ = std::make_unique<Impl>(channels_.size());
  Impl& im = *impl_;
  im.ws.clear_access_channels(websocketpp::log::alevel::all);
  im.ws.clear_error_channels(websocketpp::log::elevel::all);
  im.ws.init_asio(&im.io);
  im.ws.set_reuse_addr(true);

  im.ws.set_validate_handler([this](Hdl hdl) {
    auto con = impl_->ws.get_con_from_hdl(hdl);
    const auto& asked = con->get_requested_subprotocols();
    if (std::find(asked.begin(), asked.end(), kSubprotocol) == asked.end()) {
      con->set_status(websocketpp::http::status_code::bad_request);
      con->set_body(std::string("this is a Foxglove WebSocket server: ask for the subprotocol ") + kSubprotocol);
      return false;
    }
    con->select_subprotocol(kSubprotocol);
    return true;
  });

  im.ws.set_open_handler([this](Hdl hdl) {
    auto con = impl_->ws.get_con_from_hdl(hdl);
    auto client = std::make_shared<Client>();
    client->hdl = hdl;
    client->address = con->get_remote_endpoint();
    {
      std::lock_guard<std::mutex> lock(impl_->mutex);
      impl_->clients[hdl] = client;
      ++impl_->clients_total;
    }
    const nlohmann::json info{{"op", "serverInfo"},
                              {"name", options_.name},
                              {"capabilities", nlohmann::json::array()},
                              {"supportedEncodings", nlohmann::json::array()},
                              {"metadata", nlohmann::json::object()},
                              {"sessionId", std::to_string(impl_->clients_total)}};
    nlohmann::json channels = nlohmann::json::array();
    for (std::size_t i = 0; i < channels_.size(); ++i) {
      const auto& c = channels_[i];
      channels.push_back({{"id", i + 1},
                          {"topic", c.topic},
                          {"encoding", c.encoding},
                          {"schemaName", c.schema_name},
                          {"schema", c.schema},
                          {"schemaEncoding", c.schema_encoding}});
    }
    websocketpp::lib::error_code ec;
    impl_->ws.send(hdl, info.dump(), websocketpp::frame::opcode::text, ec);
    impl_->ws.send(hdl, nlohmann::json{{"op", "advertise"}, {"channels", channels}}.dump(),
                   websocketpp::frame::opcode::text, ec);
  });

  auto gone = [this](Hdl hdl) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    auto it = impl_->clients.find(hdl);
    if (it == impl_->clients.end()) return;
    for (const auto& [sub, ch] : it->second->subscriptions) --impl_->subscribers[ch - 1];
    count_unsent(*it->second);
    if (impl_->closed_clients.size() < kMaxClientReports)
      impl_->closed_clients.push_back(client_report(*it->second, channels_, false));
    impl_->clients.erase(it);
  };
  im.ws.set_close_handler(gone);
  im.ws.set_fail_handler(gone);

  im.ws.set_message_handler([this](Hdl hdl, WsServer::message_ptr msg) {
    auto status = [&](int level, const std::string& text) {
      websocketpp::lib::error_code ec;
      impl_->ws.send(hdl, nlohmann::json{{"op", "status"}, {"level", level}, {"message", text}}.dump(),
                     websocketpp::frame::opcode::text, ec);
    };
    if (msg->get_opcode() != websocketpp::frame::opcode::text) {
      status(2, "binary client messages are not supported (no client publish capability)");
      return;
    }
    const nlohmann::json j = nlohmann::json::parse(msg->get_payload(), nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("op") || !j["op"].is_string()) {
      status(2, "a client message must be a JSON object with an \"op\"");
      return;
    }
    const std::string op = j["op"];
    std::vector<std::uint32_t> latched_out;  // new subscriptions to a latched channel
    std::string error;
    {
      std::lock_guard<std::mutex> lock(impl_->mutex);
      auto it = impl_->clients.find(hdl);
      if (it == impl_->clients.end()) return;
      Client& c = *it->second;
      if (op == "subscribe" && j.contains("subscriptions") && j["subscriptions"].is_array()) {
        for (const auto& s : j["subscriptions"]) {
          if (!s.contains("id") || !s["id"].is_number_unsigned() || !s.contains("channelId") ||
              !s["channelId"].is_number_unsigned()) {
            error = "subscribe: each subscription needs unsigned \"id\" and \"channelId\"";
            continue;
          }
          const auto sub = s["id"].get<std::uint32_t>();
          const auto ch = s["channelId"].get<ChannelId>();
          if (ch < 1 || ch > channels_.size()) {
            error = "subscribe: channel " + std::to_string(ch) + " is not advertised (1-" +
                    std::to_string(channels_.size()) + ")";
            continue;
          }
          if (c.subscriptions.count(sub)) {
            error = "subscribe: subscription id " + std::to_string(sub) + " is already in use";
            continue;
          }
          c.subscriptions[sub] = ch;
          ++impl_->subscribers[ch - 1];
          if (impl_->latched.count(ch)) latched_out.push_back(sub);
        }
      } else if (op == "unsubscribe" && j.contains("subscriptionIds") && j["subscriptionIds"].is_array()) {
        for (const auto& s : j["subscriptionIds"]) {
          if (!s.is_number_unsigned()) continue;
          auto sub = c.subscriptions.find(s.get<std::uint32_t>());
          if (sub == c.subscriptions.end()) continue;
          --impl_->subscribers[sub->second - 1];
          c.subscriptions.erase(sub);
        }
      } else {
        error = "op \"" + op + "\" is not supported by this server (capabilities: none)";
      }
      for (const std::uint32_t sub : latched_out) {
        const ChannelId ch = c.subscriptions[sub];
        const auto& [t, payload] = impl_->latched[ch];
        enqueue(c, sub, t, payload, channels_[ch - 1].topic);
      }
    }
    if ((op == "subscribe" || op == "unsubscribe") && on_subscriptions) on_subscriptions();
    if (!error.empty()) status(1, error);
  });

  websocketpp::lib::error_code ec;
  asio::ip::tcp::endpoint endpoint(asio::ip::make_address(options_.address, ec),
                                   static_cast<unsigned short>(options_.port));
  if (ec) throw std::runtime_error("bridge: address " + options_.address + " is not an IPv4 or IPv6 address");
  im.ws.listen(endpoint, ec);
  if (ec)
    throw std::runtime_error("bridge: cannot listen on " + options_.address + ":" + std::to_string(options_.port) +
                             ": " + ec.message());
  im.ws.start_accept(ec);
  if (ec) throw std::runtime_error("bridge: cannot accept connections: " + ec.message());
  bound_port_ = im.ws.get_local_endpoint(ec).port();

  // The periodic pump: queued messages go to sockets that drained since the last look.
  im.pump_timer = std::make_unique<asio::steady_timer>(im.io);
  im.running = true;
  im.pump_timer->expires_after(kPumpPeriod);
  im.pump_timer->async_wait([this](const std::error_code& e) { pump(e); });
  im.thread = std::thread([this] {
    // no exception leaves the I/O thread: a handler that threw is counted and the loop goes on
    for (;;) {
      try {
        impl_->io.run();
        return;
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(impl_->mutex);
        ++impl_->handler_failures;
        impl_->last_failure = e.what();
      }
    }
  });
}

void FoxgloveServer::pump(const std::error_code& e) {
  if (e) return;  // cancelled: the server stops
  std::vector<std::shared_ptr<Client>> busy;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    if (!impl_->running) return;
    for (auto& [h, c] : impl_->clients)
      if (!c->queue.empty()) busy.push_back(c);
  }
  // re-armed first: a send that throws must not stop the pump
  impl_->pump_timer->expires_after(kPumpPeriod);
  impl_->pump_timer->async_wait([this](const std::error_code& ec) { pump(ec); });
  for (auto& c : busy) {
    websocketpp::lib::error_code ec;
    auto con = impl_->ws.get_con_from_hdl(c->hdl, ec);
    if (ec || con->get_state() != websocketpp::session::state::open) continue;
    // the socket's unsent bytes are read and grown on this thread only
    std::size_t room =
        con->get_buffered_amount() < kSocketHighWater ? kSocketHighWater - con->get_buffered_amount() : 0;
    send_queued(impl_->mutex, *c, *con, room);
  }
}

void FoxgloveServer::enqueue(Client& c, std::uint32_t subscription, std::uint64_t log_time_ns,
                             const std::string& payload, const std::string& topic) {
  const ChannelId ch = c.subscriptions[subscription];
  const std::size_t size = 1 + 4 + 8 + payload.size();
  if (c.queued_bytes + size > options_.client_queue_bytes) {
    const long n = ++c.dropped[ch];
    if (on_drop) on_drop(c.address, topic, n);
    return;
  }
  auto frame = std::make_shared<std::string>();
  frame->reserve(size);
  frame->push_back(static_cast<char>(kMessageData));
  put_le(*frame, subscription, 4);
  put_le(*frame, log_time_ns, 8);
  frame->append(payload);
  c.queued_bytes += size;
  c.queue.push_back({ch, std::move(frame)});
}

bool FoxgloveServer::subscribed(ChannelId channel) const {
  return impl_ && channel >= 1 && channel <= channels_.size() && impl_->subscribers[channel - 1].load() > 0;
}

void FoxgloveServer::publish(ChannelId channel, std::uint64_t log_time_ns, const std::string& payload) {
  if (!subscribed(channel)) return;
  std::lock_guard<std::mutex> lock(impl_->mutex);
  for (auto& [h, c] : impl_->clients)
    for (const auto& [sub, ch] : c->subscriptions)
      if (ch == channel) enqueue(*c, sub, log_time_ns, payload, channels_[channel - 1].topic);
}

void FoxgloveServer::publish_latched(ChannelId channel, std::uint64_t log_time_ns, const std::string& payload) {
  if (!impl_) return;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->latched[channel] = {log_time_ns, payload};
  }
  publish(channel, log_time_ns, payload);
}

long FoxgloveServer::clients_connected() const {
  if (!impl_) return 0;
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return static_cast<long>(impl_->clients.size());
}

nlohmann::json FoxgloveServer::report() const {
  nlohmann::json j{{"port", bound_port_},   {"clients_connected", 0},
                   {"clients_total", 0},    {"client_queue_bytes", options_.client_queue_bytes},
                   {"handler_failures", 0}, {"clients", nlohmann::json::array()}};
  if (!impl_) return j;
  std::lock_guard<std::mutex> lock(impl_->mutex);
  j["clients_connected"] = impl_->clients.size();
  j["clients_total"] = impl_->clients_total;
  j["handler_failures"] = impl_->handler_failures;
  if (!impl_->last_failure.empty()) j["last_handler_failure"] = impl_->last_failure;
  for (const auto& c : impl_->closed_clients) j["clients"].push_back(c);
  for (const auto& [h, c] : impl_->clients) j["clients"].push_back(client_report(*c, channels_, true));
  return j;
}

void FoxgloveServer::stop() {
  if (!impl_ || !impl_->thread.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->running = false;
  }
  asio::post(impl_->io, [this] {
    websocketpp::lib::error_code ec;
    impl_->ws.stop_listening(ec);
    impl_->pump_timer->cancel();
    std::vector<std::shared_ptr<Client>> open;
    {
      std::lock_guard<std::mutex> lock(impl_->mutex);
      for (auto& [h, c] : impl_->clients) open.push_back(c);
    }
    for (auto& c : open) {
      // What is queued goes out before the close frame (websocketpp keeps the order): the queue
      // is bounded in bytes, so the last flush is too. A socket already gone counts it unsent.
      auto con = impl_->ws.get_con_from_hdl(c->hdl, ec);
      if (!ec && con->get_state() == websocketpp::session::state::open)
        send_queued(impl_->mutex, *c, *con, std::numeric_limits<std::size_t>::max());
      {
        std::lock_guard<std::mutex> lock(impl_->mutex);
        count_unsent(*c);
      }
      impl_->ws.close(c->hdl, websocketpp::close::status::going_away, "the cell stopped", ec);
    }
  });
  // io.run() returns once the acceptor and every connection are closed (websocketpp ends a
  // close handshake that a client does not answer after its own timeout)
  impl_->thread.join();
}

}  // namespace manyeyes::foxglove
