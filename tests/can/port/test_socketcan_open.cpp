// SocketCanPort's open errors name the interface and the errno text and say what to do.
// Runs everywhere: without kernel CAN the socket call fails (EAFNOSUPPORT), with it the
// made-up interface is missing (ENODEV).
#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <string>

#include <net/if.h>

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
    // Without kernel CAN the arm cannot be on this PC: the advice is the emulated arm (before, the
    // bare hub, which alone moves nothing).
    if (e.error_number() == EAFNOSUPPORT) {
      EXPECT_NE(what.find("torquelab up --backend can --emulate"), std::string::npos) << what;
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

// A down interface is caught at open (issue 25 item 11): the kernel lets bind() succeed on a
// down interface and hands ENETDOWN to the first write (net/can/raw.c raw_sendmsg checks
// IFF_UP), so the port reads SIOCGIFFLAGS after bind and refuses, saying "can0 is down"; an
// interface up without carrier (IFF_RUNNING clear: bus-off, unplugged) likewise. The ioctl
// itself needs kernel CAN (tests/can/port/socketcan_runtime.cpp under scripts/test-socketcan);
// here the decision on the flags.
TEST(SocketCanPort, DownOrNotRunningInterfaceIsNamedWithTheFix) {
  const std::string down = interface_down_problem("can0", 0);
  EXPECT_NE(down.find("can0 is down"), std::string::npos) << down;
  EXPECT_NE(down.find("ip link set can0 up"), std::string::npos) << down;
  const std::string dead = interface_down_problem("can1", IFF_UP);
  EXPECT_NE(dead.find("can1 is up but not running"), std::string::npos) << dead;
  EXPECT_NE(dead.find("bus-off"), std::string::npos) << dead;
  EXPECT_EQ(interface_down_problem("can0", IFF_UP | IFF_RUNNING), "");
}

}  // namespace
}  // namespace torquelab::can
