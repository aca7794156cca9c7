// The viewer's HTTP + WebSocket server (Boost.Beast on one Asio thread): serves the page, the
// robot description and the locally installed three.js / urdf-loader files, and pushes one JSON
// frame per display tick to every open WebSocket.
//
// Back-pressure: each WebSocket holds at most one frame being written and one waiting; a newer
// frame replaces the waiting one (latest wins, counted as dropped); the few messages that must
// arrive (the robot, the replay's timeline) queue, at most 8. A client that stops reading
// therefore costs two frames of memory, and one whose write has not finished for
// `stuck_write_s` is disconnected. Messages from a browser are capped at 4 KiB; at most
// `max_clients` WebSockets are open at once (more are answered 503).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>

namespace torquelab::viewer {

class WsSession;

struct ServerOptions {
  std::string bind = "127.0.0.1";
  unsigned short port = 8080;
  int max_clients = 16;
  double stuck_write_s = 5.0;
  /// URL prefix → folder served under it (e.g. "/vendor/three/" → node_modules/three). "/" is the
  /// page's own folder.
  std::vector<std::pair<std::string, std::filesystem::path>> roots;
};

struct ServerStats {
  int clients = 0;
  int64_t frames_sent = 0, frames_dropped = 0, clients_closed_stuck = 0;
  size_t queued_bytes = 0;  // frames held by all sessions (being written or waiting)
};

class Server {
 public:
  /// Called with a browser's text message (a replay command); the reply goes out with the next frame.
  using OnMessage = std::function<void(const std::string&)>;
  /// Answers a dynamic GET (/robot.json, /robot.urdf, /frame.json): content type and body, or
  /// false for 404.
  using OnGet = std::function<bool(const std::string& target, std::string& type, std::string& body)>;
  /// Greeting sent to every new WebSocket before any frame (the robot and, in replay, the timeline).
  using OnOpen = std::function<std::vector<std::string>()>;

  /// Binds and listens; throws std::runtime_error naming the address when that fails.
  Server(boost::asio::io_context& io, ServerOptions opt, OnGet on_get, OnMessage on_message, OnOpen on_open);
  ~Server();

  /// Sends `text` to every open WebSocket: a display frame (`frame`, latest wins per session) or a
  /// message that must arrive (queued, a few at most).
  void broadcast(std::string text, bool frame = true);
  ServerStats stats() const;
  unsigned short port() const;  // the bound port (for --port 0)

  // For the sessions.
  void session_opened(const std::shared_ptr<WsSession>& s);
  void handle_message(const std::string& text) { on_message_(text); }
  std::vector<std::string> greeting() { return on_open_(); }
  bool full() const;
  const ServerOptions& options() const { return opt_; }
  bool get(const std::string& target, std::string& type, std::string& body) { return on_get_(target, type, body); }
  void count_stuck() { ++stuck_closed_; }
  void count_dropped() { ++dropped_; }

 private:
  void accept();
  boost::asio::io_context& io_;
  ServerOptions opt_;
  OnGet on_get_;
  OnMessage on_message_;
  OnOpen on_open_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::vector<std::weak_ptr<WsSession>> sessions_;
  int64_t sent_ = 0, dropped_ = 0, stuck_closed_ = 0;
};

}  // namespace torquelab::viewer
