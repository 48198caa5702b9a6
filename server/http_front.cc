#include "server/http_front.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "absl/strings/str_format.h"
#include "nlohmann/json.hpp"

namespace wxroute::server {
namespace {

constexpr size_t kMaxHeaderBytes = 64 * 1024;
constexpr size_t kReadChunk = 16 * 1024;
constexpr size_t kMaxLingering = 256;

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void SetNonBlocking(int fd, bool on) {
  const int flags = ::fcntl(fd, F_GETFL, 0);
  if (flags >= 0) ::fcntl(fd, F_SETFL, on ? (flags | O_NONBLOCK) : (flags & ~O_NONBLOCK));
}

void AddressOf(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage addr{};
  socklen_t len = sizeof(addr);
  const int rc = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len)
                      : ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  if (rc != 0) return;
  char text[INET6_ADDRSTRLEN] = {};
  if (addr.ss_family == AF_INET) {
    const auto* a = reinterpret_cast<const sockaddr_in*>(&addr);
    ::inet_ntop(AF_INET, &a->sin_addr, text, sizeof(text));
    port = ntohs(a->sin_port);
  } else if (addr.ss_family == AF_INET6) {
    const auto* a = reinterpret_cast<const sockaddr_in6*>(&addr);
    ::inet_ntop(AF_INET6, &a->sin6_addr, text, sizeof(text));
    port = ntohs(a->sin6_port);
  }
  ip = text;
}

// A whole response written without blocking (the socket's buffer takes a small one at once),
// for refusals made by the poller.
void SendCanned(int fd, int status, const char* reason, const char* code,
                const std::string& message) {
  const std::string body = nlohmann::json{{"code", code}, {"message", message}}.dump();
  const std::string response = absl::StrFormat(
      "HTTP/1.1 %d %s\r\nContent-Type: application/json\r\nContent-Length: %d\r\n"
      "Connection: close\r\n%s\r\n%s",
      status, reason, body.size(), status == 503 ? "Retry-After: 1\r\n" : "", body);
  (void)::send(fd, response.data(), response.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
}

// Reads and drops what a refused client still sends; true once it has closed (or failed).
bool DrainToEof(int fd) {
  char sink[4096];
  for (;;) {
    const ssize_t n = ::recv(fd, sink, sizeof(sink), MSG_DONTWAIT);
    if (n > 0) continue;
    return n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
  }
}

// What the parser reads and writes through: the bytes the poller already read first, then the
// socket, with a deadline for the whole request and a bound on each write.
class ConnStream final : public httplib::Stream {
 public:
  ConnStream(int fd, std::string buffered, int64_t read_deadline_ms, int64_t write_timeout_ms)
      : fd_(fd),
        buffer_(std::move(buffered)),
        read_deadline_ms_(read_deadline_ms),
        write_timeout_ms_(write_timeout_ms) {}

  bool is_readable() const override {
    if (pos_ < buffer_.size()) return true;
    return Wait(POLLIN, read_deadline_ms_ - NowMs());
  }
  bool is_writable() const override { return Wait(POLLOUT, write_timeout_ms_); }

  ssize_t read(char* ptr, size_t size) override {
    if (pos_ >= buffer_.size()) {
      buffer_.clear();
      pos_ = 0;
      if (!Wait(POLLIN, read_deadline_ms_ - NowMs())) return -1;
      buffer_.resize(kReadChunk);
      ssize_t n;
      do {
        n = ::recv(fd_, buffer_.data(), buffer_.size(), 0);
      } while (n < 0 && errno == EINTR);
      if (n <= 0) {
        buffer_.clear();
        return n;
      }
      buffer_.resize(size_t(n));
    }
    const size_t n = std::min(size, buffer_.size() - pos_);
    std::memcpy(ptr, buffer_.data() + pos_, n);
    pos_ += n;
    return ssize_t(n);
  }

  ssize_t write(const char* ptr, size_t size) override {
    if (!Wait(POLLOUT, write_timeout_ms_)) return -1;
    ssize_t n;
    do {
      n = ::send(fd_, ptr, size, MSG_NOSIGNAL);
    } while (n < 0 && errno == EINTR);
    return n;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    AddressOf(fd_, true, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    AddressOf(fd_, false, ip, port);
  }
  socket_t socket() const override { return fd_; }

  // The bytes read but not parsed: the start of a pipelined next request.
  std::string Leftover() { return buffer_.substr(std::min(pos_, buffer_.size())); }

 private:
  bool Wait(short events, int64_t timeout_ms) const {
    if (timeout_ms <= 0) return false;
    pollfd p{fd_, events, 0};
    int rc;
    do {
      rc = ::poll(&p, 1, int(std::min<int64_t>(timeout_ms, 1 << 30)));
    } while (rc < 0 && errno == EINTR);
    return rc > 0;
  }

  int fd_;
  std::string buffer_;
  size_t pos_ = 0;
  int64_t read_deadline_ms_;
  int64_t write_timeout_ms_;
};

bool HeadersComplete(const std::string& bytes) {
  return bytes.find("\r\n\r\n") != std::string::npos || bytes.find("\n\n") != std::string::npos;
}

}  // namespace

HttpFront::~HttpFront() { Stop(); }

bool HttpFront::Serve(const HttpFrontOptions& options) {
  const int listen_fd = svr_sock_.load();
  if (listen_fd == INVALID_SOCKET) return false;
  {
    std::lock_guard lock(serve_mu_);
    if (stopping_.load()) return false;  // stopped before it started
    options_ = options;
    if (::pipe2(wake_, O_CLOEXEC | O_NONBLOCK) != 0) {
      spdlog::error("HTTP: cannot create the wake-up pipe: {}", std::strerror(errno));
      return false;
    }
    running_ = true;
  }
  SetNonBlocking(listen_fd, true);
  for (int i = 0; i < std::max(1, options_.threads); ++i) {
    workers_.emplace_back([this] { WorkerLoop(); });
  }
  PollLoop();
  {
    std::lock_guard lock(mu_);
    stopping_.store(true);
  }
  cv_.notify_all();
  for (std::thread& t : workers_) t.join();
  workers_.clear();
  // Connections still waiting for a worker, or handed back at the end.
  for (Conn& c : ready_) Close(c);
  ready_.clear();
  for (Conn& c : returned_) Close(c);
  returned_.clear();
  {
    std::lock_guard lock(serve_mu_);
    ::close(wake_[0]);
    ::close(wake_[1]);
    wake_[0] = wake_[1] = -1;
    running_ = false;
  }
  serve_cv_.notify_all();
  return true;
}

void HttpFront::Stop() {
  {
    std::unique_lock lock(serve_mu_);
    stopping_.store(true);
    if (running_) {
      const char byte = 1;
      (void)!::write(wake_[1], &byte, 1);
      serve_cv_.wait(lock, [this] { return !running_; });
    }
  }
  const int fd = svr_sock_.exchange(INVALID_SOCKET);
  if (fd != INVALID_SOCKET) {
    ::shutdown(fd, SHUT_RDWR);
    ::close(fd);
  }
}

void HttpFront::Wake() {
  const char byte = 1;
  (void)!::write(wake_[1], &byte, 1);  // only called while Serve runs
}

void HttpFront::Close(Conn& conn) {
  if (conn.fd < 0) return;
  ::shutdown(conn.fd, SHUT_RDWR);
  ::close(conn.fd);
  conn.fd = -1;
  open_.fetch_sub(1);
}

void HttpFront::Dispatch(Conn conn) {
  {
    std::lock_guard lock(mu_);
    ready_.push_back(std::move(conn));
  }
  cv_.notify_one();
}

// Deadlines: a connection that has not started a request may wait keep_alive_ms; one whose
// headers are arriving has header_timeout_ms from their first byte. A connection whose headers
// are complete (pipelined, or back with a whole request) goes to a worker.
int64_t HttpFront::ExpireDeadlines(std::vector<Conn>& waiting, std::vector<Lingering>& lingering,
                                   int64_t now) {
  int64_t next = now + 1000;
  for (size_t i = 0; i < waiting.size();) {
    Conn& c = waiting[i];
    if (c.first_byte_ms == 0 && !c.buffered.empty()) c.first_byte_ms = now;
    if (HeadersComplete(c.buffered)) {  // pipelined, or came back with a whole request
      Dispatch(std::move(c));
      waiting[i] = std::move(waiting.back());
      waiting.pop_back();
      continue;
    }
    const int64_t deadline = c.first_byte_ms == 0 ? c.waiting_since_ms + options_.keep_alive_ms
                                                  : c.first_byte_ms + options_.header_timeout_ms;
    if (deadline <= now) {
      if (c.first_byte_ms != 0) {
        SendCanned(c.fd, 408, "Request Timeout", "DEADLINE_EXCEEDED",
                   absl::StrFormat("the request headers did not arrive within %d ms "
                                   "(http_header_timeout_ms)",
                                   options_.header_timeout_ms));
      }
      Close(c);
      waiting[i] = std::move(waiting.back());
      waiting.pop_back();
      continue;
    }
    next = std::min(next, deadline);
    ++i;
  }
  for (size_t i = 0; i < lingering.size();) {
    if (lingering[i].until_ms <= now) {
      ::close(lingering[i].fd);
      lingering[i] = lingering.back();
      lingering.pop_back();
      continue;
    }
    next = std::min(next, lingering[i].until_ms);
    ++i;
  }
  return next;
}

// Bytes (or a close) on the waiting connections, whose pollfd entries are `fds`; indexes shift
// as connections leave, so walk them back to front.
void HttpFront::ReadWaiting(std::vector<Conn>& waiting, const pollfd* fds) {
  for (size_t i = waiting.size(); i-- > 0;) {
    if (fds[i].revents == 0) continue;
    Conn& c = waiting[i];
    bool keep = true;
    char chunk[kReadChunk];
    const ssize_t n = ::recv(c.fd, chunk, sizeof(chunk), MSG_DONTWAIT);
    if (n > 0) {
      if (c.first_byte_ms == 0) c.first_byte_ms = NowMs();
      c.buffered.append(chunk, size_t(n));
      if (HeadersComplete(c.buffered)) {
        Dispatch(std::move(c));
        keep = false;
      } else if (c.buffered.size() > kMaxHeaderBytes) {
        SendCanned(
            c.fd, 431, "Request Header Fields Too Large", "INVALID_ARGUMENT",
            absl::StrFormat("the request line and headers exceed %d bytes", kMaxHeaderBytes));
        Close(c);
        keep = false;
      }
    } else if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
      Close(c);
      keep = false;
    }
    if (!keep) {
      waiting[i] = std::move(waiting.back());
      waiting.pop_back();
    }
  }
}

// Accepts what the listening socket has; beyond max_connections a connection is answered 503
// and lingers (at most kMaxLingering at once; more are closed at once).
void HttpFront::AcceptNew(int listen_fd, std::vector<Conn>& waiting,
                          std::vector<Lingering>& lingering) {
  for (;;) {
    const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno == EINTR || errno == ECONNABORTED) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) {
        spdlog::warn("HTTP: accept failed: {}", std::strerror(errno));
      }
      break;
    }
    if (open_.load() >= options_.max_connections) {
      refused_.fetch_add(1);
      SendCanned(fd, 503, "Service Unavailable", "UNAVAILABLE",
                 absl::StrFormat("the server has %d HTTP connections open, its limit "
                                 "(http_max_connections); retry later",
                                 options_.max_connections));
      ::shutdown(fd, SHUT_WR);
      if (lingering.size() < kMaxLingering) {
        lingering.push_back({fd, NowMs() + 500});
      } else {
        ::close(fd);
      }
      continue;
    }
    open_.fetch_add(1);
    Conn c;
    c.fd = fd;
    c.waiting_since_ms = NowMs();
    waiting.push_back(std::move(c));
  }
}

void HttpFront::PollLoop() {
  const int listen_fd = svr_sock_.load();
  std::vector<Conn> waiting;
  std::vector<Lingering> lingering;
  std::vector<pollfd> fds;
  while (!stopping_.load()) {
    {
      std::lock_guard lock(mu_);
      for (Conn& c : returned_) waiting.push_back(std::move(c));
      returned_.clear();
    }
    const int64_t now = NowMs();
    const int64_t next = ExpireDeadlines(waiting, lingering, now);
    fds.clear();
    fds.push_back({wake_[0], POLLIN, 0});
    fds.push_back({listen_fd, POLLIN, 0});
    for (const Conn& c : waiting) fds.push_back({c.fd, POLLIN, 0});
    for (const Lingering& l : lingering) fds.push_back({l.fd, POLLIN, 0});
    const int rc = ::poll(fds.data(), fds.size(), int(std::max<int64_t>(1, next - now)));
    if (rc < 0 && errno != EINTR) {
      spdlog::error("HTTP: poll failed: {}", std::strerror(errno));
      break;
    }
    if (rc <= 0) continue;
    if (fds[0].revents != 0) {
      char sink[256];
      while (::read(wake_[0], sink, sizeof(sink)) > 0) {
      }
    }
    const size_t lingering_base = 2 + waiting.size();
    ReadWaiting(waiting, fds.data() + 2);
    for (size_t i = lingering.size(); i-- > 0;) {
      if (fds[lingering_base + i].revents == 0 || !DrainToEof(lingering[i].fd)) continue;
      ::close(lingering[i].fd);
      lingering[i] = lingering.back();
      lingering.pop_back();
    }
    if (fds[1].revents != 0) AcceptNew(listen_fd, waiting, lingering);
  }
  for (Conn& c : waiting) Close(c);
  for (const Lingering& l : lingering) ::close(l.fd);
}

void HttpFront::WorkerLoop() {
  for (;;) {
    Conn conn;
    {
      std::unique_lock lock(mu_);
      cv_.wait(lock, [this] { return stopping_.load() || !ready_.empty(); });
      if (ready_.empty()) return;  // stopping, nothing left
      conn = std::move(ready_.front());
      ready_.pop_front();
    }
    ++conn.requests;
    const bool last = conn.requests >= options_.max_requests_per_connection || stopping_.load();
    ConnStream stream(conn.fd, std::move(conn.buffered), NowMs() + options_.read_timeout_ms,
                      options_.read_timeout_ms);
    bool closed = false;
    bool ok = false;
    try {
      ok = process_request(stream, last, closed, nullptr);
    } catch (const std::exception& e) {
      spdlog::error("HTTP: {}", e.what());
    }
    if (!ok || closed || last || stopping_.load()) {
      Close(conn);
      continue;
    }
    conn.buffered = stream.Leftover();
    conn.waiting_since_ms = NowMs();
    conn.first_byte_ms = 0;
    {
      std::lock_guard lock(mu_);
      returned_.push_back(std::move(conn));
    }
    Wake();
  }
}

}  // namespace wxroute::server
