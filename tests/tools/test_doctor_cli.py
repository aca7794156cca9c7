#!/usr/bin/env python3
"""`torquelab doctor` as a user runs it, for what this machine lets a test check: an absent CAN
interface is a clear fail naming it and what to do; a kernel without SocketCAN is said so; bad
input is refused before any check; the exit code follows the fails.

  test_doctor_cli.py TORQUELAB_EXE SOURCE_DIR PORT
"""
import errno
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import unittest

EXE, SRC, PORT = sys.argv[1], sys.argv[2], int(sys.argv[3])
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"


def run(*args):
    r = subprocess.run([EXE, "doctor", *args], capture_output=True, text=True, timeout=120)
    return r.returncode, r.stdout + r.stderr


def socketcan_errno():
    """This test's own probe of kernel CAN: 0 if a CAN_RAW socket opens, else the errno."""
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
        return 0
    except OSError as e:
        return e.errno


class Doctor(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="torquelab_doctor_test_")
        # The shipped can.yaml with bus names no PC has: every bus is absent, here and anywhere.
        with open(os.path.join(SRC, "robots/iiwa14/can.yaml")) as f:
            text = f.read()
        cls.buses = ["tlabx0", "tlabx1", "tlabx2", "tlabx3"]
        for i, b in enumerate(cls.buses):
            text = re.sub(rf"\bcan{i}\b", b, text)
        cls.can = os.path.join(cls.dir, "can.yaml")
        with open(cls.can, "w") as f:
            f.write(text)
        cls.rc, cls.out = run("--can", cls.can, "--seconds", "0", "--lcm-url", URL)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir)

    def line(self, check):
        """The verdict line of `check` and its advice line."""
        lines = self.out.splitlines()
        for i, l in enumerate(lines):
            if re.match(rf"\s+(ok|warn|fail)\s+{re.escape(check)}:", l):
                advice = lines[i + 1] if i + 1 < len(lines) and "what to do:" in lines[i + 1] else ""
                return l, advice
        self.fail(f"no line for '{check}' in:\n{self.out}")

    def test_an_absent_interface_is_a_clear_fail(self):
        for b in self.buses:
            verdict, advice = self.line(f"CAN bus {b}")
            self.assertRegex(verdict, rf"^\s+fail\s+CAN bus {b}: no network interface {b} \(/sys/class/net/{b} is absent\)")
            self.assertIn(f"ip link set {b} type can bitrate 1000000", advice)
            self.assertIn("modprobe", advice)

    def test_exit_code_is_one_on_a_fail(self):
        self.assertEqual(self.rc, 1, self.out)
        self.assertRegex(self.out, r"\d+ ok, \d+ warn, [1-9]\d* fail: not ready")

    def test_kernel_can_is_reported_as_this_test_finds_it(self):
        e = socketcan_errno()
        verdict, advice = self.line("SocketCAN")
        if e == errno.EAFNOSUPPORT:  # this machine: no kernel CAN
            self.assertRegex(verdict, r"^\s+fail\s+SocketCAN: this kernel has no SocketCAN")
            self.assertIn("EAFNOSUPPORT", verdict)
            self.assertIn("--emulate", advice)
        elif e == 0:
            self.assertRegex(verdict, r"^\s+ok\s+SocketCAN")
        else:
            self.assertRegex(verdict, r"^\s+fail\s+SocketCAN")

    def test_every_check_prints_a_verdict(self):
        for check in ["real-time scheduling", "memory locking", "kernel", "CPU frequency governor", "isolated cores",
                      "LCM URL and TTL", "LCM multicast route", "LCM loop-back"]:
            self.line(check)
        verdict, _ = self.line("LCM URL and TTL")
        self.assertIn("ttl=0, host only", verdict)
        self.assertIn("not measured: --seconds 0", self.out)

    def test_kernel_verdict_follows_sys_kernel_realtime(self):
        verdict, _ = self.line("kernel")
        try:
            with open("/sys/kernel/realtime") as f:
                rt = f.read().strip() == "1"
        except OSError:
            rt = "PREEMPT_RT" in os.uname().version
        self.assertRegex(verdict, r"^\s+ok\s+kernel: PREEMPT_RT" if rt else r"^\s+warn\s+kernel: not PREEMPT_RT")

    def test_a_short_lateness_measurement(self):
        rc, out = run("--seconds", "1", "--lcm-url", URL)
        m = re.search(r"(ok|warn|fail)\s+1 kHz wake-up lateness: 1 s, (\d+) wake-ups.*p50 (\d+) us, p99 (\d+) us, "
                      r"max (\d+) us \(cycle 1000 us\)", out)
        self.assertIsNotNone(m, out)
        self.assertEqual(int(m.group(2)), 1000)
        p50, p99, mx = int(m.group(3)), int(m.group(4)), int(m.group(5))
        self.assertLessEqual(p50, p99)
        self.assertLessEqual(p99, mx)
        # The thresholds of doctor_rules.h: max > 1 cycle fails, max > 1/2 or p99 > 1/10 warns. The
        # printout is rounded to 1 us: within half a us of a threshold either side is right.
        def verdict(mx, p99):
            return "fail" if mx > 1000 else "warn" if mx > 500 or p99 > 100 else "ok"
        allowed = {verdict(a, b) for a in (mx - 0.5, mx + 0.5) for b in (p99 - 0.5, p99 + 0.5)}
        self.assertIn(m.group(1), allowed, out)

    # ---- bad input: refused before any check runs ----
    def test_missing_can_file(self):
        rc, out = run("--can", os.path.join(self.dir, "nope.yaml"), "--seconds", "0")
        self.assertEqual(rc, 2)
        self.assertIn("nope.yaml': no such file (expected a robot's can.yaml", out)
        self.assertNotIn("real-time scheduling", out)

    def test_malformed_can_file(self):
        p = os.path.join(self.dir, "bad.yaml")
        with open(p, "w") as f:
            f.write("cycle_hz: fast\nbuses: []\n")
        rc, out = run("--can", p, "--seconds", "0")
        self.assertEqual(rc, 2, out)
        self.assertIn("bad.yaml", out)
        self.assertNotIn("real-time scheduling", out)

    def test_bad_seconds(self):
        rc, out = run("--seconds", "-1")
        self.assertEqual(rc, 2)
        self.assertIn("--seconds: -1 (expected 0..3600)", out)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
