#!/usr/bin/env python3
"""A controller written outside torquelab's tree, the way docs/sdk.md
says: install torquelab into a temporary prefix, `torquelab new-controller` in a clean folder,
build the project against the installed package (its own test included), then, with the
installed stack up (`torquelab up`, plugins and robot found from the prefix), `torquelab load`,
`switch`, a goal, a rebuild with a change and `torquelab reload` — the new version takes over
with no fallback.

  test_out_of_tree.py BUILD_DIR PORT
"""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

BUILD, PORT = os.path.abspath(sys.argv[1]), int(sys.argv[2])
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"
NAME = "lab_ct"


def step(text):
    print(f"--- {text}", flush=True)


class OutOfTree(unittest.TestCase):
    def run_ok(self, *cmd, timeout=600):
        r = subprocess.run(list(cmd), cwd=self.dir, capture_output=True, text=True, timeout=timeout)
        self.assertEqual(r.returncode, 0, f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
        return r.stdout

    def tl(self, *args, timeout=30):
        return self.run_ok(self.exe, *args, "--lcm-url", URL, timeout=timeout)

    def status(self):
        return json.loads(self.tl("status", "--json"))

    def wait_active(self, name, seconds=5):
        """The status once `name` is active (a switch or reload blends for 200 ms first)."""
        deadline = time.time() + seconds
        while True:
            s = self.status()
            if s["active"] == name or time.time() > deadline:
                return s
            time.sleep(0.1)

    def plugin(self, listing, name):
        for p in listing:  # `torquelab list --json`: one object per plugin
            if p["name"] == name:
                return p
        self.fail(f"no plugin {name} in {[p['name'] for p in listing]}")

    def setUp(self):
        # A clean folder: no robots/, no source tree, nothing of the build around it.
        self.dir = tempfile.mkdtemp(prefix="torquelab_oot_")
        self.prefix = os.path.join(self.dir, "prefix")
        self.exe = os.path.join(self.prefix, "bin", "torquelab")
        self.stack = None

    def tearDown(self):
        if self.stack and self.stack.poll() is None:
            self.stack.send_signal(signal.SIGINT)
            try:
                self.stack.wait(10)
            except subprocess.TimeoutExpired:
                self.stack.kill()
        if self.stack:
            with open(os.path.join(self.dir, "up.log")) as f:
                print("torquelab up's output:\n" + f.read()[-3000:])
        shutil.rmtree(self.dir, ignore_errors=True)

    def test_write_build_load_switch_rebuild_reload(self):
        step(f"cmake --install {BUILD} --prefix {self.prefix}")
        self.run_ok("cmake", "--install", BUILD, "--prefix", self.prefix)
        for f in ["bin/torquelab-hal", "bin/torquelab-supervisor", "lib/torquelab/plugins/libjoint_pd.so",
                  "lib/cmake/torquelab/torquelabConfig.cmake", "include/torquelab/controllers/controller.h",
                  "share/torquelab/robots/iiwa14/robot.yaml"]:
            self.assertTrue(os.path.exists(os.path.join(self.prefix, f)), f"not installed: {f}")
        # The package states the controller ABI its headers define (it said nothing before: an
        # empty TORQUELAB_CONTROLLER_ABI).
        with open(os.path.join(self.prefix, "include/torquelab/controllers/controller.h")) as f:
            header_abi = re.search(r"kControllerAbiVersion = (\d+)", f.read()).group(1)
        with open(os.path.join(self.prefix, "lib/cmake/torquelab/torquelabConfig.cmake")) as f:
            config = f.read()
        self.assertRegex(config, r"set\(TORQUELAB_CONTROLLER_ABI %s\)" % header_abi)
        for f in ["share/bash-completion/completions/torquelab", "share/bash-completion/completions/torquelab-hal"]:
            self.assertTrue(os.path.exists(os.path.join(self.prefix, f)), f"not installed: {f}")

        step(f"torquelab new-controller {NAME} proj")
        out = self.run_ok(self.exe, "new-controller", NAME, "proj")
        proj = os.path.join(self.dir, "proj")
        for f in ["CMakeLists.txt", f"src/{NAME}.cpp", f"test/test_{NAME}.cpp"]:
            self.assertTrue(os.path.exists(os.path.join(proj, f)), f"new-controller did not write {f}:\n{out}")
        # A second time into the same folder is refused, naming it.
        r = subprocess.run([self.exe, "new-controller", NAME, "proj"], cwd=self.dir, capture_output=True, text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn("not empty", r.stderr)

        step("cmake configure, build (with the build-time check-plugin) and ctest, against the prefix")
        b = os.path.join(proj, "build")
        self.run_ok("cmake", "-S", proj, "-B", b, f"-DCMAKE_PREFIX_PATH={self.prefix}")
        built = self.run_ok("cmake", "--build", b, "-j2")
        self.assertIn(f"controller '{NAME}' version 0.1.0", built, "the build did not run torquelab check-plugin")
        tested = self.run_ok("ctest", "--test-dir", b, "--output-on-failure")
        self.assertIn("100% tests passed, 0 tests failed out of 1", tested, "the project's test did not run")
        lib = os.path.join(b, f"lib{NAME}.so")

        step("torquelab up --backend sim (installed programs, default robot and plugins from the prefix)")
        log = open(os.path.join(self.dir, "up.log"), "w")
        self.stack = subprocess.Popen([self.exe, "up", "--backend", "sim", "--lcm-url", URL, "--watchdog-ms", "60"],
                                      cwd=self.dir, stdout=log, stderr=subprocess.STDOUT)
        deadline = time.time() + 30
        while True:
            r = subprocess.run([self.exe, "status", "--json", "--lcm-url", URL, "--timeout", "1"], cwd=self.dir,
                               capture_output=True, text=True)
            if r.returncode == 0:
                break
            self.assertIsNone(self.stack.poll(), "torquelab up exited")
            self.assertLess(time.time(), deadline, "no supervisor status 30 s after torquelab up")
            time.sleep(0.5)
        listing = json.loads(self.tl("list", "--json"))
        for shipped in ["joint_pd", "computed_torque", "hybrid_force_position", "nullspace"]:
            p = self.plugin(listing, shipped)
            self.assertTrue(p["path"].startswith(os.path.join(self.prefix, "lib/torquelab/plugins")), p["path"])

        step(f"enable, torquelab load {lib}, switch {NAME}, a joint goal")
        self.tl("enable")
        self.tl("load", lib)
        self.assertEqual(self.plugin(json.loads(self.tl("list", "--json")), NAME)["version"], "0.1.0")
        self.tl("switch", NAME)
        s = self.wait_active(NAME)
        self.assertEqual(s["active"], NAME, f"not active after the switch: {s['fallback_reason']}")
        with open(os.path.join(self.prefix, "share/torquelab/robots/iiwa14/robot.yaml")) as f:
            home = json.loads(next(l for l in f if l.startswith("home:")).split(":", 1)[1])
        goal = list(home)
        goal[0] += 0.2
        self.tl("goal", "joint", ",".join(str(v) for v in goal), "--duration", "2")
        time.sleep(2.5)

        step("edit the source (version 0.2.0), rebuild, torquelab reload")
        src = os.path.join(proj, "src", f"{NAME}.cpp")
        with open(src) as f:
            text = f.read()
        self.assertIn('"0.1.0"', text)
        with open(src, "w") as f:
            f.write(text.replace('"0.1.0"', '"0.2.0"'))
        # Rebuilt beside the running stack as docs/sdk.md advises: niced, one job, so the compiler does
        # not take the cores the HAL and the supervisor run on (at full priority, on this 2-core host,
        # a -j2 build starved the HAL past the supervisor's 100 ms stale limit and the arm went to hold).
        rebuilt = self.run_ok("nice", "-n", "19", "cmake", "--build", b, "-j1")
        self.assertIn(f"controller '{NAME}' version 0.2.0", rebuilt)
        self.tl("reload", NAME)
        p = self.plugin(json.loads(self.tl("list", "--json")), NAME)
        self.assertEqual(p["version"], "0.2.0", "the reload did not load the rebuilt library")
        s = self.wait_active(NAME)
        self.assertEqual(s["active"], NAME, f"not active after the reload: {s['fallback_reason']}")
        self.assertEqual(s["fallbacks"], 0, f"fell back: {s['fallback_reason']}")
        print(f"after the reload: active {s['active']}, max torque step {s['max_torque_step']:.3g} N·m, "
              f"fallbacks {s['fallbacks']}", flush=True)
        self.tl("disable")


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
