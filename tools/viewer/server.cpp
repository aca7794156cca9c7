#include "server.h"

#include <chrono>
#include <deque>
#include <fstream>
#include <sstream>
#include <optional>
#include <stdexcept>

#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace torquelab::viewer {
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

std::string mime_type(const std::filesystem::path& p) {
  const std::string e = p.extension().string();
  if (e == ".html") return "text/html; charset=utf-8";
  if (e == ".js" || e == ".mjs") return "text/javascript; charset=utf-8";
  if (e == ".css") return "text/css; charset=utf-8";
  if (e == ".json") return "application/json";
  if (e == ".png") return "image/png";
  if (e == ".urdf" || e == ".xml") return "application/xml";
  return "application/octet-stream";
}

/// The file a GET target names under one of the roots, or "" (no match, or a path that tries to
/// leave its root: "..", a backslash, a percent-escape or a NUL).
std::filesystem::path resolve(const ServerOptions& opt, std::string target) {
  if (auto q = target.find('?'); q != std::string::npos) target.resize(q);
  if (target.find("..") != std::string::npos || target.find('\\') != std::string::npos ||
      target.find('%') != std::string::npos || target.find('\0') != std::string::npos)
    return {};
  if (target == "/") target = "/index.html";
  const std::pair<std::string, std::filesystem::path>* best = nullptr;
  for (const auto& r : opt.roots)
    if (target.compare(0, r.first.size(), r.first) == 0 && (!best || r.first.size() > best->first.size())) best = &r;
  if (!best) return {};
  std::filesystem::path p = best->second / target.substr(best->first.size());
  std::error_code ec;
  if (!std::filesystem::is_regular_file(p, ec)) return {};
  return p;
}

}  // namespace

// ---- one WebSocket ----
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, Server& server) : ws_(std::move(socket)), server_(server) {}

  void start(http::request<http::string_body> req) {
    websocket::stream_base::timeout t = websocket::stream_base::timeout::suggested(beast::role_type::server);
    t.handshake_timeout = std::chrono::seconds(10);
    ws_.set_option(t);
    ws_.read_message_max(4096);
    // A modest kernel send buffer too: a browser that stops reading stalls our write within a
    // fraction of a second (then its frames are replaced, and it is cut off), instead of after
    // megabytes of autotuned buffer.
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().set_option(net::socket_base::send_buffer_size(64 * 1024), ec);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->open_ = true;
      self->server_.session_opened(self);
      for (auto& g : self->server_.greeting()) self->send(std::make_shared<const std::string>(std::move(g)), false);
      self->read();
    });
  }

  bool open() const { return open_; }
  size_t queued_bytes() const {
    size_t n = (writing_ ? writing_->size() : 0) + (pending_ ? pending_->size() : 0);
    for (const auto& c : control_) n += c->size();
    return n;
  }

  /// `frame`: a display frame (a newer one replaces a waiting one); otherwise a message that must
  /// arrive (the robot, the timeline): queued, at most kMaxControl of them.
  void send(std::shared_ptr<const std::string> msg, bool frame = true) {
    if (!open_) return;
    if (writing_) {
      if (frame) {
        if (pending_) server_.count_dropped();
        pending_ = std::move(msg);
      } else {
        if (control_.size() >= kMaxControl) control_.pop_front();
        control_.push_back(std::move(msg));
      }
      const double busy = std::chrono::duration<double>(Clock::now() - write_started_).count();
      if (busy > server_.options().stuck_write_s) {
        // The browser does not read: close the connection (the pending write ends with an error).
        open_ = false;
        pending_.reset();
        control_.clear();
        server_.count_stuck();
        beast::error_code ec;
        beast::get_lowest_layer(ws_).socket().close(ec);
      }
      return;
    }
    write(std::move(msg));
  }

 private:
  void write(std::shared_ptr<const std::string> msg) {
    writing_ = std::move(msg);
    write_started_ = Clock::now();
    ws_.text(true);
    ws_.async_write(net::buffer(*writing_), [self = shared_from_this()](beast::error_code ec, size_t) {
      self->writing_.reset();
      if (ec) {
        self->open_ = false;
        self->pending_.reset();
        return;
      }
      if (!self->open_) return;
      if (!self->control_.empty()) {
        auto next = std::move(self->control_.front());
        self->control_.pop_front();
        self->write(std::move(next));
      } else if (self->pending_) {
        self->write(std::move(self->pending_));
      }
    });
  }

  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, size_t n) {
      if (ec) {
        self->open_ = false;
        self->pending_.reset();
        return;
      }
      std::string text = beast::buffers_to_string(self->buffer_.data());
      self->buffer_.consume(n);
      self->server_.handle_message(text);
      self->read();
    });
  }

  websocket::stream<beast::tcp_stream> ws_;
  Server& server_;
  beast::flat_buffer buffer_;
  static constexpr size_t kMaxControl = 8;
  std::shared_ptr<const std::string> writing_, pending_;
  std::deque<std::shared_ptr<const std::string>> control_;
  Clock::time_point write_started_;
  bool open_ = false;
};

// ---- one HTTP connection (until it upgrades to a WebSocket) ----
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, Server& server) : stream_(std::move(socket)), server_(server) {}

  void read() {
    parser_.emplace();
    parser_->body_limit(8192);
    parser_->header_limit(16384);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, size_t) {
      if (ec) return;  // closed, timed out or a request too large: drop the connection
      self->handle(self->parser_->release());
    });
  }

 private:
  template <class Body>
  void reply(http::response<Body>&& res) {
    auto sp = std::make_shared<http::response<Body>>(std::move(res));
    sp->set(http::field::server, "torquelab-viewer");
    sp->prepare_payload();
    http::async_write(stream_, *sp, [self = shared_from_this(), sp](beast::error_code ec, size_t) {
      if (ec || sp->need_eof()) {
        beast::error_code e;
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, e);
        return;
      }
      self->read();
    });
  }

  void text(const http::request<http::string_body>& req, http::status st, const std::string& type, std::string body) {
    http::response<http::string_body> res{st, req.version()};
    res.set(http::field::content_type, type);
    res.set(http::field::cache_control, "no-store");
    res.keep_alive(req.keep_alive());
    res.body() = std::move(body);
    reply(std::move(res));
  }

  void handle(http::request<http::string_body> req) {
    const std::string target(req.target());
    if (websocket::is_upgrade(req)) {
      if (target != "/ws") return text(req, http::status::not_found, "text/plain", "WebSocket endpoint is /ws\n");
      if (server_.full())
        return text(req, http::status::service_unavailable, "text/plain",
                    "torquelab-viewer: too many viewers open (at most " +
                        std::to_string(server_.options().max_clients) + ")\n");
      stream_.expires_never();
      std::make_shared<WsSession>(stream_.release_socket(), server_)->start(std::move(req));
      return;
    }
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return text(req, http::status::method_not_allowed, "text/plain", "only GET\n");
    std::string type, body;
    if (server_.get(target, type, body)) return text(req, http::status::ok, type, std::move(body));
    const std::filesystem::path file = resolve(server_.options(), target);
    if (file.empty()) return text(req, http::status::not_found, "text/plain", "not found: " + target + "\n");
    http::file_body::value_type f;
    beast::error_code ec;
    f.open(file.c_str(), beast::file_mode::scan, ec);
    if (ec) return text(req, http::status::not_found, "text/plain", "cannot read: " + target + "\n");
    http::response<http::file_body> res{std::piecewise_construct, std::make_tuple(std::move(f)),
                                        std::make_tuple(http::status::ok, req.version())};
    res.set(http::field::content_type, mime_type(file));
    res.set(http::field::cache_control, "no-cache");
    res.keep_alive(req.keep_alive());
    reply(std::move(res));
  }

  beast::tcp_stream stream_;
  Server& server_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

Server::Server(net::io_context& io, ServerOptions opt, OnGet on_get, OnMessage on_message, OnOpen on_open)
    : io_(io),
      opt_(std::move(opt)),
      on_get_(std::move(on_get)),
      on_message_(std::move(on_message)),
      on_open_(std::move(on_open)),
      acceptor_(io) {
  beast::error_code ec;
  const auto addr = net::ip::make_address(opt_.bind, ec);
  if (ec)
    throw std::runtime_error("--bind '" + opt_.bind + "': not an IP address (expected e.g. 127.0.0.1 or 0.0.0.0)");
  const tcp::endpoint ep(addr, opt_.port);
  acceptor_.open(ep.protocol(), ec);
  if (!ec) acceptor_.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) acceptor_.bind(ep, ec);
  if (!ec) acceptor_.listen(net::socket_base::max_listen_connections, ec);
  if (ec)
    throw std::runtime_error("cannot listen on " + opt_.bind + ":" + std::to_string(opt_.port) + ": " + ec.message() +
                             " (another viewer on that port? try --port)");
  accept();
}

Server::~Server() = default;

unsigned short Server::port() const { return acceptor_.local_endpoint().port(); }

void Server::accept() {
  acceptor_.async_accept(net::make_strand(io_), [this](beast::error_code ec, tcp::socket socket) {
    if (!ec) {
      beast::error_code e;
      socket.set_option(tcp::no_delay(true), e);
      std::make_shared<HttpSession>(std::move(socket), *this)->read();
    }
    if (acceptor_.is_open()) accept();
  });
}

void Server::session_opened(const std::shared_ptr<WsSession>& s) { sessions_.push_back(s); }

bool Server::full() const {
  int n = 0;
  for (const auto& w : sessions_)
    if (auto s = w.lock(); s && s->open()) ++n;
  return n >= opt_.max_clients;
}

void Server::broadcast(std::string text, bool frame) {
  auto msg = std::make_shared<const std::string>(std::move(text));
  std::erase_if(sessions_, [](const std::weak_ptr<WsSession>& w) {
    auto s = w.lock();
    return !s || !s->open();
  });
  for (const auto& w : sessions_)
    if (auto s = w.lock()) {
      s->send(msg, frame);
      ++sent_;
    }
}

ServerStats Server::stats() const {
  ServerStats st;
  for (const auto& w : sessions_)
    if (auto s = w.lock(); s && s->open()) {
      ++st.clients;
      st.queued_bytes += s->queued_bytes();
    }
  st.frames_sent = sent_;
  st.frames_dropped = dropped_;
  st.clients_closed_stuck = stuck_closed_;
  return st;
}

}  // namespace torquelab::viewer
