// SocketCanPort's open errors name the interface and the errno text and say what to do.
// Runs everywhere: without kernel CAN the socket call fails (EAFNOSUPPORT), with it the
// made-up interface is missing (ENODEV).
#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "hal/can/port/socketcan_port.h"

namespace torquelab::can {
namespace {

TEST(SocketCanPort, OpeningAnAbsentInterfaceThrowsWithAdvice) {
  const std::string interface = "tlabnocan7";
  try {
    SocketCanPort port(interface);
    FAIL() << "opened a CAN interface that should not exist";
  } catch (const CanPortError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.port(), interface);
    EXPECT_TRUE(e.error_number() == EAFNOSUPPORT || e.error_number() == EPROTONOSUPPORT || e.error_number() == ENODEV)
        << what;
    EXPECT_NE(what.find("'" + interface + "'"), std::string::npos) << what;
    EXPECT_NE(what.find(std::strerror(e.error_number())), std::string::npos) << what;
    if (e.error_number() == EAFNOSUPPORT) {
      EXPECT_NE(what.find("torquelab-can-hub --bus " + interface), std::string::npos) << what;
    }
    if (e.error_number() == ENODEV) {
      EXPECT_NE(what.find("vcan"), std::string::npos) << what;
    }
  }
}

TEST(SocketCanPort, InterfaceNamesLongerThanIfnamsizAreRejectedByValue) {
  try {
    SocketCanPort port("an-interface-name-too-long");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'an-interface-name-too-long'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace torquelab::can
