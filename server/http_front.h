// The connection layer of the REST side: cpp-httplib parses and routes requests, this class owns
// the sockets.
//
// cpp-httplib 0.11 (Debian 12) gives every connection a pool thread from accept to close: a
// thread waits up to the keep-alive timeout for a request that may never come and reads headers
// at whatever pace the client sends them, so a few idle or slow clients take every thread and
// the server stops answering (measured: 8 idle connections delayed /healthz by 4.5 s, 200 stopped
// it for over 40 s). Here one poller thread holds the idle connections and collects request
// headers without a thread per connection; a connection goes to a worker only once its headers
// are complete, and comes back to the poller after its response (keep-alive). Bounds:
//   - max_connections open at once; one more is answered 503 with a JSON error and closed;
//   - keep_alive_ms for a connection to start a request (then it is closed, as HTTP allows);
//   - header_timeout_ms for the headers to arrive once started (then 408 and close);
//   - read_timeout_ms for the body once the headers are in, and per write of the response.
#pragma once

#include <httplib.h>
#include <poll.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace wxroute::server {

struct HttpFrontOptions {
  int threads = 32;                   // workers running requests
  int max_connections = 512;          // open connections, idle ones included
  int64_t keep_alive_ms = 5000;       // how long a connection may wait before sending a request
  int64_t header_timeout_ms = 10000;  // to receive the headers, from their first byte
  int64_t read_timeout_ms = 30000;    // to receive the body; also each write of the response
  int max_requests_per_connection = 100;
};

class HttpFront : public httplib::Server {
 public:
  HttpFront() = default;
  ~HttpFront() override;

  // Serves the socket bound by bind_to_port / bind_to_any_port until Stop. Blocks; run it on a
  // thread of its own. Returns false if nothing is bound.
  bool Serve(const HttpFrontOptions& options);

  // Stops accepting, closes the idle connections, lets the workers finish the requests they are
  // running (bounded by the read timeout and the handlers) and returns once Serve has ended.
  void Stop();

  // Connections open now, and refused (503) since the start.
  int open_connections() const { return open_.load(); }
  int64_t refused_connections() const { return refused_.load(); }

 private:
  struct Conn {
    int fd = -1;
    std::string buffered;          // bytes read from the socket and not yet given to the parser
    int64_t waiting_since_ms = 0;  // when it came to the poller (accepted, or after a response)
    int64_t first_byte_ms = 0;     // when the current request's first byte came; 0 before
    int requests = 0;
  };
  // A refused connection: answered and shut for writing, then read and dropped until
  // `until_ms` before the close (closing with unread data makes the kernel reset the
  // connection, and the client could lose the answer).
  struct Lingering {
    int fd;
    int64_t until_ms;
  };
  // The poller thread, in its phases: expire the connections past their deadlines (returns the
  // next deadline), read what arrived on the waiting ones, accept the new ones.
  void PollLoop();
  int64_t ExpireDeadlines(std::vector<Conn>& waiting, std::vector<Lingering>& lingering,
                          int64_t now);
  void ReadWaiting(std::vector<Conn>& waiting, const pollfd* fds);
  void AcceptNew(int listen_fd, std::vector<Conn>& waiting, std::vector<Lingering>& lingering);
  void WorkerLoop();
  void Dispatch(Conn conn);
  void Close(Conn& conn);
  void Wake();

  HttpFrontOptions options_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> open_{0};
  std::atomic<int64_t> refused_{0};
  int wake_[2] = {-1, -1};
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Conn> ready_;      // guarded by mu_: complete headers, waiting for a worker
  std::vector<Conn> returned_;  // guarded by mu_: back from a worker, for the poller
  std::vector<std::thread> workers_;
  std::mutex serve_mu_;
  std::condition_variable serve_cv_;
  bool running_ = false;  // guarded by serve_mu_: Serve is between its start and its end
};

}  // namespace wxroute::server
