#include "hal/can/port/hub_protocol.h"

#include <cstddef>
#include <cstring>
#include <stdexcept>

namespace torquelab::can::hub_protocol {
namespace {
constexpr char kPrefix[] = "torquelab-";
}

void check_bus_name(const std::string& bus) {
  bool ok = !bus.empty() && bus.size() <= kMaxBusName;
  for (char c : bus)
    ok = ok && ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
                c == '.');
  if (!ok)
    throw std::invalid_argument("CAN hub bus name '" + bus + "': expected 1 to " + std::to_string(kMaxBusName) +
                                " characters of [A-Za-z0-9_.-]");
}

Address address_of(const std::string& bus) {
  check_bus_name(bus);
  Address a;
  a.addr.sun_family = AF_UNIX;
  const std::string name = std::string(kPrefix) + bus;
  // sun_path[0] = '\0' marks the abstract namespace; the name is not NUL-terminated.
  std::memcpy(a.addr.sun_path + 1, name.data(), name.size());
  a.length = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + 1 + name.size());
  return a;
}

std::string printable_address(const std::string& bus) {
  std::string text = "@";
  text += kPrefix;
  text += bus;
  return text;
}

}  // namespace torquelab::can::hub_protocol
