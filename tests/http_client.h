// The REST client of the tests: cpp-httplib to a server on loopback, every wait bounded.
#pragma once

#include <httplib.h>

#include <memory>

namespace wxroute::testing_support {

// A client of http://127.0.0.1:<port>: connect within `connect_timeout_s`, each read within
// `read_timeout_s`, each write within `write_timeout_s`.
inline std::unique_ptr<httplib::Client> LoopbackHttpClient(int port, int read_timeout_s = 120,
                                                           int connect_timeout_s = 10,
                                                           int write_timeout_s = 10) {
  auto c = std::make_unique<httplib::Client>("127.0.0.1", port);
  c->set_connection_timeout(connect_timeout_s);
  c->set_read_timeout(read_timeout_s);
  c->set_write_timeout(write_timeout_s);
  return c;
}

}  // namespace wxroute::testing_support
