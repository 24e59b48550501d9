#include "serve/server.hpp"

#include <pthread.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <utility>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <list>
#include <map>
#include <mutex>
#include <random>
#include <thread>
#include <unordered_map>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "console/session.hpp"
#include "render/assets.hpp"
#include "console/stdin.hpp"
#include "serve/message.hpp"
#include "serve/view.hpp"

#ifndef KEYHOLE_WEB_DIR
#define KEYHOLE_WEB_DIR "web"
#endif

namespace keyhole::serve {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;
using console::Json;

namespace {

constexpr std::size_t kMaxMessageBytes = 64 * 1024;   // a WebSocket message, a request body
constexpr std::size_t kMaxFileBytes = 32 * 1024 * 1024;
constexpr std::size_t kQueuedStates = 8;  // a slow page skips states beyond this backlog
constexpr std::size_t kSentFrames = 1024;  // frames whose send time an echo can match
constexpr std::size_t kMaxLatencySamples = 1'000'000;
constexpr int kMaxPending = 16;  // a page's messages read but not yet handled: then it waits
// What one client can make the server hold (docs/console.md, "keyhole serve"). A page's
// outgoing queue: past 8 MiB not yet written (a client that sends but does not read),
// the connection is closed, 1008 "client too slow"; its queue is freed at once. A
// single message larger than the bound (a snapshot's PNG) still goes when the queue
// is empty.
constexpr std::size_t kMaxQueuedBytes = 8 * 1024 * 1024;
// the close frame waits behind what the peer does not read: then the socket closes
constexpr auto kCloseGrace = std::chrono::seconds(2);
// after a client that held this much, freed memory goes back to the system (glibc
// keeps it otherwise)
constexpr std::size_t kTrimAfterBytes = 1024 * 1024;
// Connections, HTTP and WebSocket together: at most 64, and 32 descriptors fewer than
// RLIMIT_NOFILE allows (the process's own files, the renderer's). At the cap a new
// connection takes the place of the oldest one that has not sent a request with the
// token yet, or is closed at once when there is none.
constexpr std::size_t kMaxConnections = 64;
constexpr std::size_t kReservedDescriptors = 32;
// a new connection's first request with the token: within 5 s, or it is closed; then
// 30 s between a keep-alive connection's requests
constexpr auto kFirstRequestTimeout = std::chrono::seconds(5);
constexpr auto kKeepAliveTimeout = std::chrono::seconds(30);
// accept() out of descriptors (EMFILE, ENFILE) or memory: wait, rather than spin on a
// listening socket that stays readable
constexpr auto kAcceptBackoff = std::chrono::milliseconds(100);

// 32 hex digits from the system's random source
std::string make_token() {
  std::random_device rd;
  std::string t;
  const char* hex = "0123456789abcdef";
  for (int i = 0; i < 8; ++i) {
    const unsigned v = rd();
    for (int k = 0; k < 4; ++k) t += hex[(v >> (4 * k)) & 0xF];
  }
  return t;
}

// compares in constant time: the token is a password
bool same_token(std::string_view a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

// the value of `key` in a query string (a=1&b=2), or nothing
std::optional<std::string_view> query_value(std::string_view query, std::string_view key) {
  while (!query.empty()) {
    const std::size_t amp = query.find('&');
    const std::string_view kv = query.substr(0, amp);
    const std::size_t eq = kv.find('=');
    if (eq != std::string_view::npos && kv.substr(0, eq) == key) return kv.substr(eq + 1);
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
  }
  return std::nullopt;
}

std::optional<std::string_view> cookie_value(std::string_view cookies, std::string_view key) {
  while (!cookies.empty()) {
    const std::size_t semi = cookies.find(';');
    std::string_view kv = cookies.substr(0, semi);
    while (!kv.empty() && kv.front() == ' ') kv.remove_prefix(1);
    const std::size_t eq = kv.find('=');
    if (eq != std::string_view::npos && kv.substr(0, eq) == key) return kv.substr(eq + 1);
    if (semi == std::string_view::npos) break;
    cookies.remove_prefix(semi + 1);
  }
  return std::nullopt;
}

// A relative path of plain names: no "..", no hidden or empty parts, no odd bytes.
bool plain_path(std::string_view p) {
  if (p.empty() || p.size() > 256) return false;
  std::size_t start = 0;
  while (start <= p.size()) {
    const std::size_t slash = p.find('/', start);
    const std::string_view part = p.substr(start, slash == std::string_view::npos ? std::string_view::npos : slash - start);
    if (part.empty() || part.front() == '.') return false;
    for (char c : part)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-')) return false;
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  return true;
}

const char* content_type(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  return "application/octet-stream";
}

std::optional<std::string> read_file(const std::filesystem::path& p) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(p, ec)) return std::nullopt;
  const auto size = std::filesystem::file_size(p, ec);
  if (ec || size > kMaxFileBytes) return std::nullopt;
  std::ifstream in(p, std::ios::binary);
  std::string s(size, '\0');
  if (!in.read(s.data(), static_cast<std::streamsize>(size))) return std::nullopt;
  return s;
}

bool loopback(const asio::ip::address& a) { return a.is_loopback(); }

std::string dump(const Json& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

Json vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

class Server;
class HttpSession;

// One accepted connection's place under the cap, given back when its session ends.
class Slot {
 public:
  Slot() = default;
  explicit Slot(std::size_t& count) : count_(&count) { ++*count_; }
  Slot(Slot&& o) noexcept : count_(std::exchange(o.count_, nullptr)) {}
  Slot& operator=(Slot&& o) noexcept {
    if (this != &o) {
      release();
      count_ = std::exchange(o.count_, nullptr);
    }
    return *this;
  }
  Slot(const Slot&) = delete;
  Slot& operator=(const Slot&) = delete;
  ~Slot() { release(); }
  void release() {
    if (count_) --*count_;
    count_ = nullptr;
  }

 private:
  std::size_t* count_ = nullptr;
};

// One WebSocket connection: its reads go to the simulation's inbox, its writes come
// from the simulation (through the io thread) in order.
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& s, Slot&& slot, Server& server, int id)
      : ws_(std::move(s)), closer_(ws_.get_executor()), slot_(std::move(slot)), server_(server), id_(id) {}
  ~WsSession();
  void run(http::request<http::string_body> req);
  void send(std::shared_ptr<const std::string> msg, bool droppable);
  // the simulation handled one of this page's messages
  void handled();
  int id() const { return id_; }

 private:
  void read();
  void write();
  // closes with a reason; the socket closes anyway kCloseGrace later
  void close(websocket::close_code code, const char* reason);
  void end();  // tells the server, once
  websocket::stream<beast::tcp_stream> ws_;
  asio::steady_timer closer_;
  Slot slot_;
  Server& server_;
  int id_;
  beast::flat_buffer buffer_;
  std::deque<std::pair<std::shared_ptr<const std::string>, bool>> queue_;
  std::size_t queued_bytes_ = 0, peak_bytes_ = 0;
  bool open_ = false, ended_ = false;
  // a page that sends faster than the simulation handles waits (TCP backpressure)
  int pending_ = 0;
  bool held_ = false;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& s, Slot&& slot, Server& server) : stream_(std::move(s)), slot_(std::move(slot)), server_(server) {}
  ~HttpSession() { settle(); }
  void run();
  // at the cap: this connection, which has not sent a request with the token yet, makes
  // room for a new one
  void evict();

 private:
  void read();
  void on_read(beast::error_code ec);
  void respond(http::response<http::string_body>&& res);
  void settle();  // off the server's list of connections without a request yet
  beast::tcp_stream stream_;
  Slot slot_;
  Server& server_;
  std::optional<std::list<HttpSession*>::iterator> waiting_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<http::response<http::string_body>> res_;
};

// What reaches the simulation thread.
struct Incoming {
  enum Kind { open, close, message, binary, line } kind;
  int caller = 0;
  std::string text;
  Clock::time_point at;
};

class Server {
 public:
  Server(const std::shared_ptr<const sim::WorldModel>& model, const ServeOptions& o, std::ostream& out);
  void start();      // binds; throws std::runtime_error
  void run_until_signal();
  std::string url() const { return origin_ + "/?token=" + token_; }

  // ---- the io thread ----
  void accept();
  http::response<http::string_body> handle(const http::request<http::string_body>& req);
  bool authorized(const http::request<http::string_body>& req) const;
  bool origin_ok(const http::request<http::string_body>& req, const tcp::endpoint& local) const;
  void upgrade(tcp::socket&& s, Slot&& slot, http::request<http::string_body>&& req);
  // the io thread's list of connections that have not sent a request with the token
  std::list<HttpSession*>& waiting() { return waiting_; }
  void opened(const std::shared_ptr<WsSession>& s);
  void closed(int id);
  void push(Incoming m);  // to the simulation (any thread)
  void handled(int caller);  // the simulation is done with one of caller's messages

 private:
  // ---- the simulation thread ----
  void sim_loop();
  void handle(const Incoming& m, std::vector<console::Event>& events);
  void handle_message(int caller, const std::string& text, Clock::time_point at, std::vector<console::Event>& events);
  void route(std::vector<console::Event>& events);
  void send(int caller, const Json& msg, bool droppable = false);
  void send_raw(int caller, std::string msg, bool droppable);
  void broadcast(std::string msg, bool droppable);
  void broadcast(const Json& msg, bool droppable) { broadcast(dump(msg), droppable); }
  Json hello(int caller) const;
  std::string scene_message() const;
  std::string state_message();
  Json latency_json() const;
  void stdin_loop();
  void request_stop() {
    stop_requested_ = true;
    cv_.notify_all();
  }

  std::shared_ptr<const sim::WorldModel> model_;
  ServeOptions opt_;
  std::ostream& out_;
  std::string token_, origin_;
  std::filesystem::path web_dir_, three_dir_;
  // io thread only; before ioc_, as the sessions it destroys last give their places back
  std::size_t connections_ = 0, max_connections_ = kMaxConnections;
  std::list<HttpSession*> waiting_;  // oldest first
  asio::io_context ioc_{1};
  tcp::acceptor acceptor_{ioc_};
  asio::steady_timer backoff_{ioc_};
  // io thread only; owned here too, as a page held back (backpressure) has no read
  // pending to keep it alive
  std::unordered_map<int, std::shared_ptr<WsSession>> clients_;
  // accepted, not yet greeted: they join clients_ when the simulation sends hello, so
  // that no state reaches a page before its hello
  std::unordered_map<int, std::shared_ptr<WsSession>> joining_;
  int next_id_ = 1;                                             // io thread only

  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Incoming> inbox_;
  std::atomic<bool> stop_requested_{false}, stopping_{false};

  // the simulation thread's own
  console::Session session_;
  std::map<int, bool> pages_;  // open connections
  int controller_ = -1;        // the connection that controls, -1: none
  bool stdin_terminal_ = false;
  std::uint64_t frame_ = 0, generation_ = 0;
  std::deque<std::pair<std::uint64_t, Clock::time_point>> sent_;
  std::vector<double> latency_ms_;
};

// ---------------------------------------------------------------------------------

WsSession::~WsSession() {
#if defined(__GLIBC__)
  if (peak_bytes_ >= kTrimAfterBytes) {
    queue_.clear();
    ::malloc_trim(0);
  }
#endif
}

void WsSession::run(http::request<http::string_body> req) {
  ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
  ws_.read_message_max(0);  // read() counts the bytes itself
  ws_.set_option(websocket::stream_base::decorator(
      [](websocket::response_type& res) { res.set(http::field::server, "keyhole"); }));
  ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
    if (ec) return;
    self->open_ = true;
    self->server_.opened(self);
    self->read();
  });
}

void WsSession::end() {
  if (ended_) return;
  ended_ = true;
  open_ = false;
  closer_.cancel();
  server_.closed(id_);
}

void WsSession::close(websocket::close_code code, const char* reason) {
  open_ = false;
  closer_.expires_after(kCloseGrace);
  closer_.async_wait([self = shared_from_this()](beast::error_code ec) {
    if (ec) return;
    beast::get_lowest_layer(self->ws_).close();
    self->end();
  });
  ws_.async_close(websocket::close_reason(code, reason), [self = shared_from_this()](beast::error_code) {
    self->closer_.cancel();
    self->end();
  });
}

void WsSession::read() {
  // in pieces, counted here: a message over the limit is refused with a close of our
  // own (1009), which drains the rest before the socket closes, so the page sees why
  // (Beast's own limit tears the socket down with the rest unread: a reset)
  ws_.async_read_some(buffer_, 16 * 1024, [self = shared_from_this()](beast::error_code ec, std::size_t) {
    if (ec) return self->end();
    if (!self->open_) return;  // closing: the close reads the rest
    if (self->buffer_.size() > kMaxMessageBytes) {
      self->buffer_.consume(self->buffer_.size());
      self->buffer_.shrink_to_fit();
      return self->close(websocket::close_code::too_big, "message too big");
    }
    if (!self->ws_.is_message_done()) return self->read();
    Incoming m;
    m.kind = self->ws_.got_text() ? Incoming::message : Incoming::binary;
    m.caller = self->id_;
    m.text = beast::buffers_to_string(self->buffer_.data());
    m.at = Clock::now();
    self->buffer_.consume(self->buffer_.size());
    self->server_.push(std::move(m));
    if (++self->pending_ < kMaxPending) self->read();
    else self->held_ = true;
  });
}

void WsSession::handled() {
  --pending_;
  if (held_ && open_ && pending_ < kMaxPending) {
    held_ = false;
    read();
  }
}

void WsSession::send(std::shared_ptr<const std::string> msg, bool droppable) {
  if (!open_) return;
  if (droppable) {
    std::size_t queued = 0;
    for (const auto& q : queue_) queued += q.second ? 1 : 0;
    if (queued >= kQueuedStates) return;
  }
  if (!queue_.empty() && queued_bytes_ + msg->size() > kMaxQueuedBytes) {
    // what waits behind the write in flight goes now; that one's buffer is Beast's
    // until its handler runs
    queue_.erase(queue_.begin() + 1, queue_.end());
    queued_bytes_ = queue_.front().first->size();
    return close(websocket::close_code::policy_error, "client too slow");
  }
  queued_bytes_ += msg->size();
  peak_bytes_ = std::max(peak_bytes_, queued_bytes_);
  queue_.emplace_back(std::move(msg), droppable);
  if (queue_.size() == 1) write();
}

void WsSession::write() {
  ws_.text(true);
  ws_.async_write(asio::buffer(*queue_.front().first), [self = shared_from_this()](beast::error_code ec, std::size_t) {
    if (ec) {
      self->queue_.clear();
      self->queued_bytes_ = 0;
      return;
    }
    self->queued_bytes_ -= self->queue_.front().first->size();
    self->queue_.pop_front();
    if (!self->open_) {
      self->queue_.clear();
      self->queued_bytes_ = 0;
    }
    if (!self->queue_.empty()) self->write();
  });
}

void HttpSession::run() {
  waiting_ = server_.waiting().insert(server_.waiting().end(), this);
  read();
}

void HttpSession::settle() {
  if (!waiting_) return;
  server_.waiting().erase(*waiting_);
  waiting_.reset();
}

void HttpSession::evict() {
  settle();
  slot_.release();
  beast::error_code ignored;
  stream_.socket().close(ignored);  // the read in flight ends (operation_aborted), and the session
}

void HttpSession::read() {
  parser_.emplace();
  parser_->body_limit(kMaxMessageBytes);
  parser_->header_limit(16 * 1024);
  stream_.expires_after(waiting_ ? kFirstRequestTimeout : kKeepAliveTimeout);
  http::async_read(stream_, buffer_, *parser_,
                   [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
}

void HttpSession::on_read(beast::error_code ec) {
  if (ec) {
    if (ec == http::error::body_limit || ec == http::error::header_limit) {
      http::response<http::string_body> res{http::status::payload_too_large, 11};
      res.set(http::field::content_type, "text/plain");
      res.body() = "too large\n";
      res.keep_alive(false);
      res.prepare_payload();
      return respond(std::move(res));
    }
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    return;
  }
  http::request<http::string_body> req = parser_->release();
  const bool authorized = server_.authorized(req);
  if (authorized) settle();
  const std::string_view target(req.target().data(), req.target().size());
  const std::string_view path = target.substr(0, target.find('?'));
  if (websocket::is_upgrade(req) && path == "/ws") {
    beast::error_code lec;
    const tcp::endpoint local = stream_.socket().local_endpoint(lec);
    if (authorized && !lec && server_.origin_ok(req, local)) {
      stream_.expires_never();
      return server_.upgrade(stream_.release_socket(), std::move(slot_), std::move(req));
    }
    http::response<http::string_body> res{http::status::forbidden, req.version()};
    res.set(http::field::content_type, "text/plain");
    res.body() = authorized ? "origin refused\n" : "token required\n";
    res.keep_alive(false);
    res.prepare_payload();
    return respond(std::move(res));
  }
  auto res = server_.handle(req);
  // without the token a connection gets one answer: it holds no place for long
  if (!authorized) res.keep_alive(false);
  respond(std::move(res));
}

void HttpSession::respond(http::response<http::string_body>&& r) {
  res_ = std::make_shared<http::response<http::string_body>>(std::move(r));
  http::async_write(stream_, *res_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
    if (ec || !self->res_->keep_alive()) {
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      return;
    }
    self->res_.reset();
    self->read();
  });
}

// ---------------------------------------------------------------------------------

Server::Server(const std::shared_ptr<const sim::WorldModel>& model, const ServeOptions& o, std::ostream& out)
    : model_(model), opt_(o), out_(out), token_(make_token()),
      web_dir_(o.web_dir.empty() ? render::data_dir("web", KEYHOLE_WEB_DIR) : o.web_dir), three_dir_(o.three_dir),
      session_(model, o.trial, !o.running, console::Aim{o.reach, true}) {
  session_.set_speed(o.speed);
}

void Server::start() {
  beast::error_code ec;
  const auto addr = asio::ip::make_address(opt_.host, ec);
  if (ec) throw ServeArgumentError("--host: not an IP address: '" + opt_.host + "' (127.0.0.1 is the default)");
  const tcp::endpoint ep(addr, static_cast<unsigned short>(opt_.port));
  acceptor_.open(ep.protocol(), ec);
  if (!ec) acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) acceptor_.bind(ep, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) throw std::runtime_error("cannot listen on " + opt_.host + ":" + std::to_string(opt_.port) + ": " + ec.message());
  const unsigned short port = acceptor_.local_endpoint().port();
  rlimit files{};
  if (::getrlimit(RLIMIT_NOFILE, &files) == 0 && files.rlim_cur != RLIM_INFINITY)
    max_connections_ = std::min<std::size_t>(
        kMaxConnections, files.rlim_cur > kReservedDescriptors * 2 ? files.rlim_cur - kReservedDescriptors : files.rlim_cur / 2);
  const std::string host = addr.is_v6() ? "[" + addr.to_string() + "]" : addr.to_string();
  origin_ = "http://" + host + ":" + std::to_string(port);
  if (!loopback(addr))
    std::cerr << "keyhole serve: warning: listening on " << opt_.host
              << ", not loopback: anyone who can reach this address and has the URL can drive the trial\n";
  if (addr.is_unspecified())
    std::cerr << "keyhole serve: open the page at one of this machine's addresses: http://ADDRESS:" << port
              << "/?token= and the token of the URL\n";
  accept();
}

void Server::accept() {
  acceptor_.async_accept(asio::make_strand(ioc_), [this](beast::error_code ec, tcp::socket s) {
    if (!acceptor_.is_open()) return;
    if (ec == asio::error::no_descriptors || ec == asio::error::no_memory || ec == asio::error::no_buffer_space ||
        ec == boost::system::errc::too_many_files_open_in_system) {
      // the connection stays in the backlog; the oldest without a request makes room
      if (!waiting_.empty()) waiting_.front()->evict();
      backoff_.expires_after(kAcceptBackoff);
      backoff_.async_wait([this](beast::error_code e) {
        if (!e && acceptor_.is_open()) accept();
      });
      return;
    }
    if (!ec) {
      if (connections_ >= max_connections_ && !waiting_.empty()) waiting_.front()->evict();
      if (connections_ < max_connections_) {
        // small messages both ways: Nagle's algorithm would hold each for the peer's
        // delayed ACK (40 ms)
        beast::error_code ignored;
        s.set_option(tcp::no_delay(true), ignored);
        std::make_shared<HttpSession>(std::move(s), Slot(connections_), *this)->run();
      }
      // else every place is a page or a request in progress: closed at once (s goes here)
    }
    accept();
  });
}

// The WebSocket handshake's Origin must be the page's own: the URL printed
// (http://HOST:PORT), or, for a page opened at another of this server's addresses
// (--host 0.0.0.0, reached from another machine), http:// and the request's Host,
// when that Host is the IP address and port this very connection reached, so an
// address the server listens on. Only addresses: a name in Host could be any site's
// that resolves here (DNS rebinding).
bool Server::origin_ok(const http::request<http::string_body>& req, const tcp::endpoint& local) const {
  const auto o = req[http::field::origin];
  const std::string_view origin(o.data(), o.size());
  if (origin == origin_) return true;
  const auto h = req[http::field::host];
  const std::string_view host(h.data(), h.size());
  constexpr std::string_view scheme = "http://";
  if (host.empty() || origin.substr(0, scheme.size()) != scheme || origin.substr(scheme.size()) != host) return false;
  asio::ip::address a = local.address();
  if (a.is_v6() && a.to_v6().is_v4_mapped()) a = asio::ip::make_address_v4(asio::ip::v4_mapped, a.to_v6());
  const std::string ip = a.is_v6() ? "[" + a.to_string() + "]" : a.to_string();
  return host == ip + ":" + std::to_string(local.port());
}

bool Server::authorized(const http::request<http::string_body>& req) const {
  const std::string_view target(req.target().data(), req.target().size());
  const std::size_t q = target.find('?');
  if (q != std::string_view::npos)
    if (auto t = query_value(target.substr(q + 1), "token"); t && same_token(*t, token_)) return true;
  const auto c = req[http::field::cookie];
  if (auto t = cookie_value(std::string_view(c.data(), c.size()), "keyhole_token"); t && same_token(*t, token_))
    return true;
  return false;
}

http::response<http::string_body> Server::handle(const http::request<http::string_body>& req) {
  const auto reply = [&](http::status st, std::string body, const char* type) {
    http::response<http::string_body> res{st, req.version()};
    res.set(http::field::server, "keyhole");
    res.set(http::field::content_type, type);
    res.set(http::field::cache_control, "no-store");
    // the token travels in the URL: never in a Referer; the page is never framed
    res.set("Referrer-Policy", "no-referrer");
    res.set("X-Frame-Options", "DENY");
    res.set("X-Content-Type-Options", "nosniff");
    res.keep_alive(req.keep_alive());
    res.body() = std::move(body);
    res.prepare_payload();
    if (req.method() == http::verb::head) res.body().clear();
    return res;
  };
  if (req.method() != http::verb::get && req.method() != http::verb::head)
    return reply(http::status::method_not_allowed, "GET only\n", "text/plain");
  if (!authorized(req)) return reply(http::status::forbidden, "token required: open the URL keyhole serve printed\n", "text/plain");
  const std::string_view target(req.target().data(), req.target().size());
  const std::string_view path = target.substr(0, target.find('?'));
  std::optional<std::string> body;
  std::string file;
  if (path == "/" || path == "/index.html") {
    file = "index.html";
    body = read_file(web_dir_ / file);
  } else if (path.rfind("/static/", 0) == 0 && plain_path(path.substr(8))) {
    file = std::string(path.substr(8));
    body = read_file(web_dir_ / file);
  } else if (path.rfind("/three/", 0) == 0 && plain_path(path.substr(7))) {
    file = std::string(path.substr(7));
    body = read_file(three_dir_ / file);
  }
  if (!body) return reply(http::status::not_found, "not found\n", "text/plain");
  auto res = reply(http::status::ok, std::move(*body), content_type(file));
  // the page's own requests (relative URLs, the WebSocket) carry the token as a cookie
  if (file == "index.html")
    res.set(http::field::set_cookie, "keyhole_token=" + token_ + "; Path=/; HttpOnly; SameSite=Strict");
  return res;
}

void Server::upgrade(tcp::socket&& s, Slot&& slot, http::request<http::string_body>&& req) {
  std::make_shared<WsSession>(std::move(s), std::move(slot), *this, next_id_++)->run(std::move(req));
}

void Server::opened(const std::shared_ptr<WsSession>& s) {
  joining_[s->id()] = s;
  push({Incoming::open, s->id(), {}, Clock::now()});
}

void Server::closed(int id) {
  clients_.erase(id);
  joining_.erase(id);
  push({Incoming::close, id, {}, Clock::now()});
}

void Server::handled(int caller) {
  asio::post(ioc_, [this, caller] {
    auto it = clients_.find(caller);
    if (it == clients_.end()) return;
    it->second->handled();
  });
}

void Server::push(Incoming m) {
  {
    std::lock_guard<std::mutex> lk(mu_);
    inbox_.push_back(std::move(m));
  }
  cv_.notify_all();
}

// ---------------------------------------------------------------------------------

Json Server::hello(int caller) const {
  Json j;
  j["type"] = "hello";
  j["scene"] = model_->scene.name;
  j["trial"] = session_.trial_name();
  j["trials"] = session_.trial_names();
  j["controllers"] = {"wrist", "tip", "adaptive"};
  j["estimators"] = kEstimatorNames;
  j["controller"] = to_string(session_.config().controller.type);
  j["estimator"] = to_string(session_.config().controller.estimator.type);
  j["control"] = caller == controller_;
  j["rate_hz"] = opt_.rate_hz;
  j["dt"] = model_->scene.dt;
  j["aim"] = session_.aim_json();
  return j;
}

std::string Server::scene_message() const {
  // the page's static drawing data (meshes, the network's topology, the camera)
  try {
    return serve::scene_json(session_.trial());
  } catch (const std::exception& e) {
    Json j;
    j["type"] = "scene";
    j["error"] = e.what();
    return dump(j);
  }
}

std::string Server::state_message() {
  const sim::Trial& t = session_.trial();
  Json j;
  j["type"] = "state";
  j["frame"] = ++frame_;
  j["t"] = t.time();
  j["mode"] = to_string(t.mode());
  j["paused"] = session_.paused();
  j["speed"] = session_.speed();
  if (t.done()) j["stopped"] = t.result_so_far().stop_reason;
  else j["stopped"] = nullptr;
  j["converged"] = session_.converged();
  j["W"] = vec(t.wrist());
  j["T"] = vec(t.tip());
  if (session_.has_target()) {
    j["T_d"] = vec(t.tip_target());
    j["e"] = (t.tip_target() - t.tip()).norm();
  } else {
    j["T_d"] = nullptr;
    j["e"] = nullptr;
  }
  j["F"] = vec(t.orifice_force());
  Json jh = Json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) jh.push_back(t.J_hat()(r, c));
  j["J_hat"] = jh;
  Json q = Json::array();
  for (int i = 0; i < 6; ++i) q.push_back(t.joints()[i]);
  j["q"] = q;
  // the page's drawing data for this instant, after the state's own fields
  std::string out = dump(j);
  out.back() = ',';
  serve::append_view(t, out);
  out += '}';
  return out;
}

Json Server::latency_json() const {
  Json j;
  j["echoes"] = latency_ms_.size();
  if (latency_ms_.empty()) {
    j["median_ms"] = nullptr;
    j["p95_ms"] = nullptr;
    return j;
  }
  std::vector<double> v = latency_ms_;
  std::sort(v.begin(), v.end());
  const auto at = [&](double p) { return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))]; };
  j["median_ms"] = at(0.5);
  j["p95_ms"] = at(0.95);
  j["max_ms"] = v.back();
  return j;
}

void Server::send(int caller, const Json& msg, bool droppable) {
  if (caller == 0) {
    // the console on stdin: its own protocol (JSON lines on a pipe, text on a terminal)
    out_ << (stdin_terminal_ ? console::text_line(msg) : dump(msg)) << "\n" << std::flush;
    return;
  }
  send_raw(caller, dump(msg), droppable);
}

void Server::send_raw(int caller, std::string msg, bool droppable) {
  auto s = std::make_shared<const std::string>(std::move(msg));
  asio::post(ioc_, [this, caller, s, droppable] {
    auto it = clients_.find(caller);
    if (it == clients_.end()) return;
    it->second->send(s, droppable);
  });
}

void Server::broadcast(std::string msg, bool droppable) {
  auto s = std::make_shared<const std::string>(std::move(msg));
  asio::post(ioc_, [this, s, droppable] {
    for (auto& [id, ws] : clients_) ws->send(s, droppable);
  });
}

void Server::route(std::vector<console::Event>& events) {
  for (auto& e : events) {
    Json& m = e.msg;
    // the server's figures join the session's
    if (m.value("command", "") == "stats" && m.contains("stats")) m["stats"]["latency"] = latency_json();
    if (e.caller == 0) {
      send(0, m);
      continue;
    }
    Json r;
    r["type"] = e.partial ? "progress" : "reply";
    r["id"] = e.id;
    for (auto& [k, v] : m.items()) r[k] = v;
    send(e.caller, r);
  }
  events.clear();
}

void Server::handle(const Incoming& m, std::vector<console::Event>& events) {
  switch (m.kind) {
    case Incoming::open: {
      pages_[m.caller] = true;
      if (controller_ < 0) controller_ = m.caller;
      // in the io thread's order: it joins, then its hello, then the broadcasts
      asio::post(ioc_, [this, id = m.caller] {
        auto it = joining_.find(id);
        if (it == joining_.end()) return;  // closed meanwhile
        clients_[id] = std::move(it->second);
        joining_.erase(it);
      });
      send(m.caller, hello(m.caller));
      send_raw(m.caller, scene_message(), false);
      break;
    }
    case Incoming::close: {
      pages_.erase(m.caller);
      session_.forget(m.caller);
      if (controller_ == m.caller) {
        controller_ = -1;
        Json j;
        j["type"] = "control";
        j["free"] = true;
        broadcast(j, false);
      }
      break;
    }
    case Incoming::line:
      session_.submit(0, stdin_terminal_ ? console::Order::interrupting : console::Order::ordered,
                      console::Right::control, nullptr, m.text, events);
      break;
    case Incoming::binary: {
      Json e;
      e["ok"] = false;
      e["error"] = "binary message: send JSON text";
      events.push_back({m.caller, nullptr, e});
      break;
    }
    case Incoming::message: handle_message(m.caller, m.text, m.at, events); break;
  }
  if (m.kind == Incoming::message || m.kind == Incoming::binary) handled(m.caller);
}

void Server::handle_message(int caller, const std::string& text, Clock::time_point at,
                            std::vector<console::Event>& events) {
  const PageMessage m = parse_page_message(text);
  switch (m.kind) {
    case PageMessage::Kind::error: {
      Json e;
      e["ok"] = false;
      if (!m.command.empty()) e["command"] = m.command;
      e["error"] = m.error;
      events.push_back({caller, m.id, e});
      return;
    }
    case PageMessage::Kind::echo:
      for (const auto& [n, t] : sent_)
        if (n == m.frame) {
          if (latency_ms_.size() < kMaxLatencySamples)
            latency_ms_.push_back(std::chrono::duration<double, std::milli>(at - t).count());
          return;
        }
      return;  // too old or never sent: nothing to match
    case PageMessage::Kind::command: break;
  }
  if (m.line.error.empty() && m.line.cmd.kind == console::Command::Kind::control) {
    if (controller_ < 0) controller_ = caller;
    Json r;
    r["ok"] = controller_ == caller;
    r["command"] = "control";
    r["control"] = controller_ == caller;
    if (controller_ != caller) r["error"] = "another page controls the trial";
    events.push_back({caller, m.id, r});
    return;
  }
  session_.submit(caller, console::Order::interrupting,
                  caller == controller_ ? console::Right::control : console::Right::watch, m.id, m.line, events);
}

void Server::stdin_loop() {
  console::LineReader reader(opt_.stdin_fd);
  std::vector<std::string> lines;
  while (!stopping_) {
    lines.clear();
    const bool open = reader.poll(200, lines);
    for (auto& l : lines) push({Incoming::line, 0, std::move(l), Clock::now()});
    if (!open) return;  // the end of stdin ends the console, not the server
  }
}

void Server::sim_loop() {
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / opt_.rate_hz));
  auto last = Clock::now();
  auto next_frame = last;
  std::vector<console::Event> events;
  std::vector<Incoming> in;
  while (!stopping_) {
    {
      std::unique_lock<std::mutex> lk(mu_);
      // the clock in 2 ms slices while it runs; else until the next frame
      const auto wake = session_.idle() ? next_frame : std::min(next_frame, Clock::now() + std::chrono::milliseconds(2));
      cv_.wait_until(lk, wake, [&] { return !inbox_.empty() || stopping_; });
      in.swap(inbox_);
    }
    for (const auto& m : in) handle(m, events);
    in.clear();
    const auto now = Clock::now();
    session_.advance(std::chrono::duration<double>(now - last).count(), events);
    last = now;
    route(events);
    if (session_.quit()) {
      request_stop();
      break;
    }
    if (session_.generation() != generation_) {
      generation_ = session_.generation();
      broadcast(scene_message(), false);
    }
    if (Clock::now() >= next_frame) {
      if (!pages_.empty()) {
        std::string s = state_message();
        sent_.emplace_back(frame_, Clock::now());
        if (sent_.size() > kSentFrames) sent_.pop_front();
        broadcast(std::move(s), true);
      }
      // late wake-ups are made up on the next frames, so the mean rate holds; a long
      // stall (over 0.1 s) is not replayed as a burst
      next_frame += period;
      if (Clock::now() - next_frame > std::chrono::milliseconds(100)) next_frame = Clock::now() + period;
    }
  }
  // the snapshots' GL context belongs to this thread
  session_.end_renderer();
}

void Server::run_until_signal() {
  // the signals wait in this thread alone: every thread started below inherits the mask
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  ::signal(SIGPIPE, SIG_IGN);
  stdin_terminal_ = opt_.stdin_fd >= 0 && ::isatty(opt_.stdin_fd);
  out_ << "keyhole serve: " << url() << "\n" << std::flush;
  std::thread io([this] { ioc_.run(); });
  std::thread sim([this] { sim_loop(); });
  std::thread in;
  if (opt_.stdin_fd >= 0) in = std::thread([this] { stdin_loop(); });
  const timespec tick{0, 100'000'000};
  while (!stop_requested_) {
    const int sig = sigtimedwait(&set, nullptr, &tick);
    if (sig == SIGINT || sig == SIGTERM) break;
  }
  stopping_ = true;
  cv_.notify_all();
  sim.join();
  ioc_.stop();
  io.join();
  if (in.joinable()) in.join();
  const Json lat = latency_json();
  const Json st = session_.stats_json();
  char line[256];
  std::snprintf(line, sizeof line,
                "keyhole serve: stopped at t = %.3f s; real-time factor %.3f, compute %.3f s per simulated s; ",
                st["t"].get<double>(), st["real_time_factor"].get<double>(), st["compute_per_sim_s"].get<double>());
  out_ << line;
  if (lat["median_ms"].is_null()) {
    out_ << "no latency echoes\n";
  } else {
    std::snprintf(line, sizeof line, "state-to-screen latency median %.2f ms, p95 %.2f ms (%zu echoes)\n",
                  lat["median_ms"].get<double>(), lat["p95_ms"].get<double>(), latency_ms_.size());
    out_ << line;
  }
  out_ << std::flush;
  if (!opt_.latency_log.empty()) {
    Json log;
    log["latency"] = lat;
    log["stats"] = st;
    log["rate_hz"] = opt_.rate_hz;
    log["samples_ms"] = latency_ms_;
    std::ofstream f(opt_.latency_log);
    f << log.dump(2) << "\n";
  }
}

}  // namespace

int serve(const std::shared_ptr<const sim::WorldModel>& model, const ServeOptions& o, std::ostream& out) {
  if (!(o.rate_hz >= 30 && o.rate_hz <= 60)) throw ServeArgumentError("--rate: expected 30 to 60 (Hz)");
  if (!(o.speed >= console::kMinSpeed && o.speed <= console::kMaxSpeed))
    throw ServeArgumentError("--speed: expected a real-time factor in [0.01, 100]");
  if (o.port < 0 || o.port > 65535) throw ServeArgumentError("--port: expected 0 to 65535");
  if (!(o.reach > 0.0 && o.reach <= 0.2)) throw ServeArgumentError("--reach: expected a distance in (0, 0.2] m");
  Server server(model, o, out);
  server.start();
  server.run_until_signal();
  return 0;
}

}  // namespace keyhole::serve
