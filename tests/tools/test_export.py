#!/usr/bin/env python3
"""`torquelab export` read back in Python (h5py, pandas) against the recording decoded here.

Makes its own recording: a short `torquelab experiment` in lockstep on the simulated iiwa14
(enable, joint PD to the demo's start pose, a computed-torque switch and a
pose goal: the demo tour's first two steps, then disable). Then exports it as CSV and
HDF5 and checks every table against this file's own decoder of the lcm-logger format and of the
torquelab LCM types (written from LCM's documented wire format and lcmtypes/*.lcm, sharing no
code with the exporter). Then the bad inputs: no file, not a log, a truncated log, a message of
another type version, an unknown format.

  test_export.py TORQUELAB_EXE SOURCE_DIR PORT
"""
import importlib.util
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest

import h5py
import numpy as np
import pandas as pd

EXE, SRC, PORT = sys.argv[1], sys.argv[2], int(sys.argv[3])
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"


# ---- the lcm-logger format: int32 sync 0xEDA1DA01, int64 event number, int64 timestamp,
# int32 channel length, int32 data length, channel, data (big-endian) ----
def read_log(path):
    events = []
    with open(path, "rb") as f:
        data = f.read()
    i = 0
    while i + 28 <= len(data):
        sync, num, ts, clen, dlen = struct.unpack(">IqqII", data[i:i + 28])
        assert sync == 0xEDA1DA01, f"byte {i}: no sync word"
        if i + 28 + clen + dlen > len(data):
            break  # truncated last event
        ch = data[i + 28:i + 28 + clen].decode()
        events.append((num, ts, ch, data[i + 28 + clen:i + 28 + clen + dlen]))
        i += 28 + clen + dlen
    return events


class Wire:
    """LCM's encoding: an 8-byte fingerprint, then the fields in order, big-endian; a string is
    an int32 length counting its terminating NUL, the bytes, the NUL; a boolean is one byte."""

    def __init__(self, b):
        self.b, self.i = b, 8

    def _get(self, fmt):
        v = struct.unpack_from(">" + fmt, self.b, self.i)
        self.i += struct.calcsize(">" + fmt)
        return v

    def i8(self): return self._get("b")[0]
    def i32(self): return self._get("i")[0]
    def i64(self): return self._get("q")[0]
    def f64(self): return self._get("d")[0]
    def f64s(self, n): return list(self._get(f"{n}d")) if n else []
    def i8s(self, n): return list(self._get(f"{n}b")) if n else []
    def i32s(self, n): return list(self._get(f"{n}i")) if n else []

    def string(self):
        n = self.i32()
        s = self.b[self.i:self.i + n - 1].decode()
        self.i += n
        return s


def joint_state(b):  # lcmtypes/joint_state_t.lcm
    w = Wire(b)
    m = {"utime": w.i64(), "seq": w.i64()}
    n = w.i32()
    m.update(n=n, position=w.f64s(n), velocity=w.f64s(n), torque_measured=w.f64s(n), torque_applied=w.f64s(n),
             hal_state=w.i8())
    return m


def wrench(b):  # lcmtypes/wrench_t.lcm
    w = Wire(b)
    return {"utime": w.i64(), "seq": w.i64(), "frame": w.string(), "force": w.f64s(3), "torque": w.f64s(3),
            "status": w.i8()}


def joint_command(b):  # lcmtypes/joint_command_t.lcm
    w = Wire(b)
    m = {"utime": w.i64(), "state_seq": w.i64(), "lease": w.i64()}
    n = w.i32()
    m["torque"] = w.f64s(n)
    return m


def setpoint(b):  # lcmtypes/setpoint_t.lcm
    w = Wire(b)
    m = {"utime": w.i64(), "request_id": w.i64(), "kind": w.i8(), "duration": w.f64()}
    n = w.i32()
    m["values"] = w.f64s(n)
    m["force_mask"] = w.i8()
    return m


def supervisor_status_head(b):  # lcmtypes/supervisor_status_t.lcm, the fields before the plugin list
    w = Wire(b)
    return {"instance": w.i64(), "host": w.string(), "pid": w.i32(), "utime": w.i64(), "robot": w.string(),
            "commanding": w.i8(), "lease": w.i64(), "active": w.string(), "blending_to": w.string(),
            "blend_progress": w.f64(), "fallback_reason": w.string()}


def hal_status_head(b):  # lcmtypes/hal_status_t.lcm, up to the drive arrays
    w = Wire(b)
    m = {"instance": w.i64(), "host": w.string(), "pid": w.i32(), "utime": w.i64(), "backend": w.string(),
         "velocity_source": w.string(), "robot": w.string(), "state": w.i8(), "state_reason": w.string(), "lease": w.i64(),
         "lease_holder": w.string()}
    n = w.i32()
    m["drive_state"] = w.i8s(n)
    m["drive_fault"] = w.i32s(n)
    m["ft_status"] = w.i8()
    m["cycles"] = w.i64()
    return m


def run(*args):
    r = subprocess.run([EXE, *args], capture_output=True, text=True, timeout=300)
    return r.returncode, r.stdout + r.stderr


def frame(group):
    """An HDF5 table group as a DataFrame, columns in table order (strings decoded)."""
    cols = {}
    for c in group.attrs["columns"]:
        d = group[c]
        cols[c] = d.asstr()[()] if h5py.check_string_dtype(d.dtype) else d[()]
    return pd.DataFrame(cols)


EXPERIMENT = """name: exp
robot: {src}/robots/iiwa14/robot.yaml
backend: sim
hal: {{mode: lockstep}}
steps:
  - enable
  - switch: {{to: joint_pd, blend_ms: 50}}
  - goal: {{joint: [0, 0.7853981633974483, 0, -1.5707963267948966, 0, 0.7853981633974483, 0], duration: 1.5}}
  - wait: 1.6
  - switch: {{to: computed_torque, blend_ms: 50}}
  - goal: {{pose: [0.55, 0.15, 0.30], quat: [0, 0, 1, 0], duration: 1.0}}
  - wait: 1.1
  - disable
"""


class Export(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="torquelab_export_test_")
        exp = os.path.join(cls.dir, "exp.yaml")
        with open(exp, "w") as f:
            f.write(EXPERIMENT.format(src=SRC))
        cls.experiment_file = exp
        rc, out = run("experiment", exp, "--no-rt", "--runs", os.path.join(cls.dir, "runs"), "--plots",
                      os.path.join(cls.dir, "plots"), "--lcm-url", URL)
        assert rc == 0, out
        logs = [f for f in os.listdir(os.path.join(cls.dir, "runs")) if f.endswith(".lcmlog")]
        assert len(logs) == 1, logs
        cls.log = os.path.join(cls.dir, "runs", logs[0])
        cls.stem = logs[0][:-len(".lcmlog")]
        cls.events = read_log(cls.log)
        cls.out = os.path.join(cls.dir, "out")
        for fmt in ("csv", "hdf5"):
            rc, out = run("export", cls.log, "--format", fmt, "--out", cls.out)
            assert rc == 0, out
        cls.h5 = h5py.File(os.path.join(cls.out, cls.stem + ".h5"), "r")
        cls.csv_dir = os.path.join(cls.out, cls.stem)

    @classmethod
    def tearDownClass(cls):
        cls.h5.close()
        shutil.rmtree(cls.dir)

    def on(self, suffix, decode):
        return [(ts, decode(d)) for _, ts, ch, d in self.events if ch == "ARM" + suffix]

    def tables(self, channel):
        """The same table from both formats."""
        # round_trip: pandas' default float parser may be 1 ulp off; the file holds 17 digits.
        csv = pd.read_csv(os.path.join(self.csv_dir, channel + ".csv"), keep_default_na=False,
                          na_values={"t": [""], "request_time": [""]}, float_precision="round_trip")
        return [("hdf5", frame(self.h5[channel])), ("csv", csv)]

    def test_joint_state_columns_and_values(self):
        states = self.on("_JOINT_STATE", joint_state)
        # The recording spans the experiment's 2.7 s of waits (HAL time); lcm-logger may miss some
        # states on a loaded host (UDP), which the comparisons below do not mind.
        self.assertGreater(states[-1][1]["utime"] - states[0][1]["utime"], 2.7e6)
        self.assertGreater(len(states), 1000)
        n = states[0][1]["n"]
        self.assertEqual(n, 7)
        expected_cols = (["t", "log_time", "utime", "seq"] + [f"q{i}" for i in range(1, 8)] +
                         [f"qd{i}" for i in range(1, 8)] + [f"tau_measured{i}" for i in range(1, 8)] +
                         [f"tau_applied{i}" for i in range(1, 8)] + ["hal_state", "hal_state_name"])
        u0 = states[0][1]["utime"]
        t_log0 = self.events[0][1]
        for fmt, df in self.tables("ARM_JOINT_STATE"):
            with self.subTest(fmt=fmt):
                self.assertEqual(list(df.columns), expected_cols)
                self.assertEqual(df.shape, (len(states), len(expected_cols)))
                q = np.array([m["position"] for _, m in states])
                qd = np.array([m["velocity"] for _, m in states])
                tau = np.array([m["torque_applied"] for _, m in states])
                # Exact: HDF5 keeps the doubles, the CSV writes 17 significant digits.
                np.testing.assert_array_equal(df[[f"q{i}" for i in range(1, 8)]].to_numpy(), q)
                np.testing.assert_array_equal(df[[f"qd{i}" for i in range(1, 8)]].to_numpy(), qd)
                np.testing.assert_array_equal(df[[f"tau_applied{i}" for i in range(1, 8)]].to_numpy(), tau)
                np.testing.assert_array_equal(df["seq"].to_numpy(), [m["seq"] for _, m in states])
                np.testing.assert_allclose(df["t"].to_numpy(), [(m["utime"] - u0) * 1e-6 for _, m in states],
                                           rtol=0, atol=1e-12)
                np.testing.assert_allclose(df["log_time"].to_numpy(), [(ts - t_log0) * 1e-6 for ts, _ in states],
                                           rtol=0, atol=1e-12)
                names = {0: "disabled", 1: "enabled", 2: "hold", 3: "fault", 4: "estop"}
                self.assertEqual(list(df["hal_state_name"]), [names[m["hal_state"]] for _, m in states])
                self.assertIn("enabled", set(df["hal_state_name"]))

    def test_units(self):
        g = self.h5["ARM_JOINT_STATE"]
        for col, unit in [("t", "s"), ("q1", "rad"), ("qd7", "rad/s"), ("tau_applied3", "N·m"), ("utime", "µs")]:
            self.assertEqual(g[col].attrs["unit"], unit, col)
        ft = self.h5["ARM_FT"]
        self.assertEqual(ft["fz"].attrs["unit"], "N")
        self.assertEqual(ft["tx"].attrs["unit"], "N·m")
        self.assertEqual(self.h5["ARM_HAL_STATUS"]["period_p99"].attrs["unit"], "s")
        with open(os.path.join(self.csv_dir, "metadata.json")) as f:
            md = json.load(f)
        units = {c["name"]: c["unit"] for c in md["channels"]["ARM_JOINT_STATE"]["columns"]}
        self.assertEqual(units["q1"], "rad")
        self.assertEqual(units["tau_measured1"], "N·m")

    def test_units_follow_the_lcm_files(self):
        """Every exported column that stands for a .lcm field carries that field's unit (µs fields
        converted to s), as tools/lcm_channels_doc.py reads it from lcmtypes/*.lcm."""
        spec = importlib.util.spec_from_file_location("lcm_doc", os.path.join(SRC, "tools", "lcm_channels_doc.py"))
        doc = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(doc)
        _, _, types = doc.render(os.path.join(SRC, "lcmtypes"))
        renamed = {"q": "position", "qd": "velocity", "tau_measured": "torque_measured",
                   "tau_applied": "torque_applied", "tau_cmd": "torque", "value": "values", "fx": "force",
                   "fy": "force", "fz": "force", "tx": "torque", "ty": "torque", "tz": "torque",
                   "request_time": "request_utime"}
        checked = 0
        for channel, g in self.h5.items():
            if channel == "smoothness":
                continue  # computed from the commands, not a channel (test_smoothness_table_…)
            type_name = g.attrs["type"].split(".")[1]
            fields = {f["name"]: f for f in types[type_name][3]}
            for col in g.attrs["columns"]:
                if col in ("t", "log_time") or col.endswith("_name"):
                    continue  # derived, not a field
                if col in fields or col + "_us" in fields or col in renamed:
                    base = renamed.get(col, col)
                else:  # one column per array element: q1 → position
                    stem = col.rstrip("0123456789")
                    base = renamed.get(stem, stem)
                unit = g[col].attrs["unit"]
                if base in fields:
                    expected = doc.unit_of(type_name, fields[base])
                    if base.endswith("utime") and col != "utime":
                        expected = "s"  # request_time: a HAL time, converted
                elif base + "_us" in fields:
                    expected = "s"
                else:
                    self.fail(f"{channel}.{col}: no field {base} in {type_name}")
                if expected.startswith("1 "):
                    expected = "1"  # "1 (0..1)": a ratio
                if (type_name, base) in doc.UNIT_ELSEWHERE and expected not in doc.UNITS:
                    expected = {"values": "by kind"}.get(base, "")  # stated elsewhere: the export says so or nothing
                self.assertEqual(unit, expected, f"{channel}.{col} ({type_name}.{base})")
                checked += 1
        self.assertGreater(checked, 150)

    def test_ft(self):
        ft = self.on("_FT", wrench)
        u0 = self.on("_JOINT_STATE", joint_state)[0][1]["utime"]
        for fmt, df in self.tables("ARM_FT"):
            with self.subTest(fmt=fmt):
                self.assertEqual(list(df.columns)[4:10], ["fx", "fy", "fz", "tx", "ty", "tz"])
                self.assertEqual(len(df), len(ft))
                np.testing.assert_array_equal(df[["fx", "fy", "fz"]].to_numpy(), [m["force"] for _, m in ft])
                np.testing.assert_array_equal(df[["tx", "ty", "tz"]].to_numpy(), [m["torque"] for _, m in ft])
                np.testing.assert_allclose(df["t"].to_numpy(), [(m["utime"] - u0) * 1e-6 for _, m in ft], atol=1e-12)
        self.assertEqual(self.h5.attrs["ft_frame"], ft[0][1]["frame"])

    def test_commands_carry_the_time_of_the_state_they_answer(self):
        states = {m["seq"]: m["utime"] for _, m in self.on("_JOINT_STATE", joint_state)}
        u0 = min(states.values())
        cmds = self.on("_JOINT_COMMAND", joint_command)
        self.assertGreater(len(cmds), 100)
        for fmt, df in self.tables("ARM_JOINT_COMMAND"):
            with self.subTest(fmt=fmt):
                self.assertEqual(len(df), len(cmds))
                np.testing.assert_array_equal(df[[f"tau_cmd{i}" for i in range(1, 8)]].to_numpy(),
                                              [m["torque"] for _, m in cmds])
                expected_t = [(states[m["state_seq"]] - u0) * 1e-6 if m["state_seq"] in states else math.nan
                              for _, m in cmds]
                np.testing.assert_allclose(df["t"].to_numpy(), expected_t, atol=1e-12)

    def test_smoothness_table_against_the_commands(self):
        """The `smoothness` table's per-phase figures, recomputed here from the decoded commands
        inside each row's [t, t_end]: steps between commands answering consecutive states, p99 by
        nearest rank, and the torque's RMS above 100 Hz by numpy's FFT (Welch: 256-command runs,
        hop 128, least-squares line removed, periodic Hann, one-sided power above 100 Hz)."""
        u0, now, cmds = None, None, []  # (t, state_seq, torque), t = HAL time of the answered state
        states = {}
        for _, _, ch, d in self.events:
            if ch == "ARM_JOINT_STATE":
                m = joint_state(d)
                u0 = m["utime"] if u0 is None else u0
                now = (m["utime"] - u0) * 1e-6
                states[m["seq"]] = now
            elif ch == "ARM_JOINT_COMMAND" and now is not None:
                m = joint_command(d)
                cmds.append((states.get(m["state_seq"], now), m["state_seq"], np.array(m["torque"])))

        def figures(t0, t1):
            inside = [k for k, c in enumerate(cmds) if t0 - 1e-9 <= c[0] <= t1 + 1e-9]
            steps = [np.max(np.abs(cmds[k][2] - cmds[k - 1][2])) for k in inside
                     if k > 0 and cmds[k][1] == cmds[k - 1][1] + 1]
            p99 = sorted(steps)[math.ceil(0.99 * len(steps)) - 1] if steps else 0.0
            runs, run = [], []
            for k in inside:
                if run and cmds[k][1] != cmds[run[-1]][1] + 1:
                    runs.append(run)
                    run = []
                run.append(k)
            runs.append(run)
            n, power, segs = 256, 0.0, 0
            w = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)
            for run in runs:
                for s0 in range(0, len(run) - n + 1, n // 2):
                    seg = run[s0:s0 + n]
                    x = np.array([cmds[k][2] for k in seg])  # n × joints
                    fs = (n - 1) / (cmds[seg[-1]][0] - cmds[seg[0]][0])
                    idx = np.arange(n)
                    slope, offset = np.polyfit(idx, x, 1)  # per joint
                    resid = x - (slope[None, :] * idx[:, None] + offset[None, :])
                    X = np.fft.rfft(resid * w[:, None], axis=0)
                    f = np.fft.rfftfreq(n, 1 / fs)
                    weight = np.where(np.arange(len(f)) == n // 2, 1.0, 2.0) * (f > 100.0)
                    power = power + (weight[:, None] * np.abs(X) ** 2).sum(axis=0) / (n * n * np.mean(w * w))
                    segs += 1
            hf = math.sqrt(np.max(power) / segs) if segs else math.nan
            return len(steps), p99, hf

        for fmt, df in self.tables("smoothness"):
            with self.subTest(fmt=fmt):
                self.assertLessEqual({"joint_pd", "computed_torque"}, set(df["controller"]))
                checked = 0
                for _, row in df.iterrows():
                    if row["cycles"] < 300 or row["impact_cycles"] > 0:
                        continue
                    cycles, p99, hf = figures(float(row["t"]), float(row["t_end"]))
                    self.assertLessEqual(abs(cycles - int(row["cycles"])), 2, row["controller"])
                    self.assertAlmostEqual(float(row["p99_dtau"]), p99, delta=0.05 * p99 + 1e-12, msg=row["controller"])
                    self.assertAlmostEqual(float(row["hf_rms"]), hf, delta=0.02 * hf + 1e-9, msg=row["controller"])
                    checked += 1
                self.assertGreaterEqual(checked, 2)
        with open(os.path.join(self.csv_dir, "metadata.json")) as f:
            self.assertEqual(json.load(f)["smoothness"]["prefix"], "ARM")

    def test_setpoints_and_active_controller(self):
        sps = self.on("_SETPOINT", setpoint)
        self.assertEqual(len(sps), 2, "the experiment's two goals")
        df = frame(self.h5["ARM_SETPOINT"])
        self.assertEqual(list(df["kind_name"]), ["joint", "pose"])
        self.assertEqual(df["num_values"].tolist(), [len(m["values"]) for _, m in sps])
        width = max(len(m["values"]) for _, m in sps)
        for r, (_, m) in enumerate(sps):
            got = df.loc[r, [f"value{i}" for i in range(1, width + 1)]].to_numpy(dtype=float)
            exp = m["values"] + [math.nan] * (width - len(m["values"]))
            np.testing.assert_array_equal(got, exp)
        self.assertEqual(df.loc[0, "value2"], 0.7853981633974483)  # the experiment file's joint goal
        self.assertEqual(df.loc[1, "value1"], 0.55)  # and its pose goal

        sup = self.on("_SUPERVISOR_STATUS", supervisor_status_head)
        for fmt, df in self.tables("ARM_SUPERVISOR_STATUS"):
            with self.subTest(fmt=fmt):
                self.assertEqual(len(df), len(sup))
                self.assertEqual(list(df["active"]), [m["active"] for _, m in sup])
                self.assertEqual(list(df["commanding"]), [m["commanding"] for _, m in sup])
                self.assertLessEqual({"hold", "joint_pd", "computed_torque"}, set(df["active"]))

    def test_hal_status(self):
        hal = self.on("_HAL_STATUS", hal_status_head)
        df = frame(self.h5["ARM_HAL_STATUS"])
        self.assertEqual(len(df), len(hal))
        self.assertEqual(df["state"].tolist(), [m["state"] for _, m in hal])
        self.assertEqual(df["cycles"].tolist(), [m["cycles"] for _, m in hal])
        self.assertEqual(df[[f"drive_state{i}" for i in range(1, 8)]].to_numpy().tolist(),
                         [m["drive_state"] for _, m in hal])

    def test_metadata(self):
        hal = self.on("_HAL_STATUS", hal_status_head)
        # The shipped (realistic) sim differences encoder counts, as a drive does, and says so.
        self.assertEqual({m["velocity_source"] for _, m in hal}, {"backward_difference"})
        git = subprocess.run(["git", "-C", SRC, "describe", "--always", "--dirty", "--tags"], capture_output=True,
                             text=True).stdout.strip()
        with open(os.path.join(self.csv_dir, "metadata.json")) as f:
            md = json.load(f)
        for name, get in [("json", lambda k: md[k]), ("hdf5", lambda k: self.h5.attrs[k])]:
            with self.subTest(source=name):
                self.assertEqual(get("robot"), hal[0][1]["robot"])
                self.assertEqual(get("robot"), "iiwa14")
                self.assertEqual(get("backend"), "sim")
                self.assertEqual(get("experiment_file"), self.experiment_file)
                self.assertEqual(get("hal_mode"), "lockstep")
                self.assertEqual(get("git_describe"), git if git else get("git_describe"))
        self.assertEqual(md["num_joints"], 7)
        with open(self.experiment_file) as f:
            self.assertEqual(md["run_info"]["experiment_yaml"], f.read(), "the experiment's text as it ran")
        self.assertEqual(json.loads(self.h5.attrs["metadata_json"])["robot"], "iiwa14")
        self.assertEqual(md["channels"]["ARM_JOINT_STATE"]["rows"], len(self.on("_JOINT_STATE", joint_state)))
        self.assertIn("joint_pd", md["controllers"])

    def test_without_the_sidecar_the_metadata_says_not_recorded(self):
        d = os.path.join(self.dir, "bare")
        os.makedirs(d)
        log = os.path.join(d, "run.lcmlog")
        shutil.copy(self.log, log)
        rc, out = run("export", log, "--format", "csv")
        self.assertEqual(rc, 0, out)
        with open(os.path.join(d, "run", "metadata.json")) as f:
            md = json.load(f)
        self.assertTrue(md["experiment_file"].startswith("not recorded (no RUN.run.json"), md["experiment_file"])
        self.assertTrue(md["git_describe"].startswith("not recorded"), md["git_describe"])
        self.assertEqual(md["robot"], "iiwa14", "the HAL status still carries the robot")

    # ---- bad input ----
    def test_missing_file(self):
        rc, out = run("export", os.path.join(self.dir, "nope.lcmlog"), "--format", "csv")
        self.assertEqual(rc, 2)
        self.assertIn("nope.lcmlog': no such file", out)

    def test_not_a_log(self):
        p = os.path.join(self.dir, "notes.lcmlog")
        with open(p, "w") as f:
            f.write("these are notes, not a recording\n")
        rc, out = run("export", p, "--format", "csv")
        self.assertEqual(rc, 2)
        self.assertIn("is not an LCM log: byte 0", out)
        self.assertIn("0xEDA1DA01", out)

    def test_unknown_or_missing_format(self):
        rc, out = run("export", self.log, "--format", "xlsx")
        self.assertEqual(rc, 2)
        self.assertIn("--format: 'xlsx' (expected csv or hdf5)", out)
        rc, out = run("export", self.log)
        self.assertEqual(rc, 2)
        self.assertIn("missing required option --format", out)

    def test_truncated_log_exports_the_complete_events_and_says_so(self):
        with open(self.log, "rb") as f:
            data = f.read()
        cut = len(data) - 40  # inside the last event
        p = os.path.join(self.dir, "cut.lcmlog")
        with open(p, "wb") as f:
            f.write(data[:cut])
        complete = read_log(p)
        self.assertEqual(len(complete), len(self.events) - 1)
        rc, out = run("export", p, "--format", "csv", "--out", os.path.join(self.dir, "cut_out"))
        self.assertEqual(rc, 0, out)
        self.assertIn("truncated", out)
        with open(os.path.join(self.dir, "cut_out", "cut", "metadata.json")) as f:
            md = json.load(f)
        self.assertEqual(md["events"], len(complete))
        self.assertTrue(any("truncated" in p for p in md["problems"]), md["problems"])

    def test_another_type_version_is_named(self):
        # Flip the fingerprint of every joint state: as a recording made with another joint_state_t.
        with open(self.log, "rb") as f:
            data = bytearray(f.read())
        i, flipped = 0, 0
        while i + 28 <= len(data):
            _, _, _, clen, dlen = struct.unpack(">IqqII", data[i:i + 28])
            if data[i + 28:i + 28 + clen] == b"ARM_JOINT_STATE":
                data[i + 28 + clen] ^= 0xFF
                flipped += 1
            i += 28 + clen + dlen
        p = os.path.join(self.dir, "old.lcmlog")
        with open(p, "wb") as f:
            f.write(bytes(data))
        rc, out = run("export", p, "--format", "hdf5", "--out", os.path.join(self.dir, "old_out"))
        self.assertEqual(rc, 0, out)
        self.assertIn(f"ARM_JOINT_STATE: {flipped} messages did not decode", out)
        self.assertIn("recorded with another version of lcmtypes", out)
        with h5py.File(os.path.join(self.dir, "old_out", "old.h5"), "r") as h5:
            self.assertEqual(h5["ARM_JOINT_STATE"].attrs["malformed"], flipped)
            self.assertEqual(h5["ARM_JOINT_STATE"].attrs["rows"], 0)
            self.assertEqual(len(h5["ARM_FT"]["fx"]), len(self.on("_FT", wrench)), "the other channels still export")


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
