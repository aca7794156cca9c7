#!/usr/bin/env python3
"""docs/channels.md from lcmtypes/*.lcm: every field of every torquelab type with its unit,
frame and the comment written beside it (STYLE.md 5: the .lcm files are the contract).

  tools/lcm_channels_doc.py [--lcm-dir lcmtypes] [--out docs/channels.md]   # write it
  tools/lcm_channels_doc.py --check docs/channels.md                       # exit 1 if it drifted

--check (ctest ChannelsDocMatchesLcm) also fails when a field has no unit where one is due: a
double always needs one (a physical quantity, or an explicit "1" for a ratio), and so does an
integer time (utime, *_us). The unit is the first word of the field's comment when that is a
unit ("µs; HAL clock", "rad, joint angle"), or the `_us` suffix's µs; the few fields whose unit
is stated elsewhere in the file are in UNIT_ELSEWHERE below, with where.
"""
import argparse
import os
import re
import sys

UNITS = {"µs", "s", "rad", "rad/s", "N", "N·m", "m", "N / N·m", "1", "Hz"}

# Fields whose unit the .lcm file states in another place than the field's own comment.
UNIT_ELSEWHERE = {
    ("setpoint_t", "values"): "by kind (the constants above: rad; m + quaternion; m + rad; N / N·m)",
    ("param_info_t", "value"): "`unit` (the field below)",
    ("param_info_t", "default_value"): "`unit`",
    ("param_info_t", "min_value"): "`unit`",
    ("param_info_t", "max_value"): "`unit`",
    ("supervisor_request_t", "param_value"): "the parameter's unit (param_info_t.unit)",
    ("supervisor_status_t", "blend_progress"): "1 (0..1)",
}

# Where the types travel (lcmtypes/channels.h) and at what rate (docs/channels.md, the types' headers).
CHANNELS = {
    "joint_state_t": ("<P>_JOINT_STATE", "every HAL cycle (1 kHz)"),
    "wrench_t": ("<P>_FT", "every HAL cycle"),
    "joint_command_t": ("<P>_JOINT_COMMAND", "one per joint state, from the supervisor"),
    "hal_status_t": ("<P>_HAL_STATUS", "20 Hz (10–50 Hz)"),
    "hal_request_t": ("<P>_HAL_REQUEST", "on demand"),
    "supervisor_status_t": ("<P>_SUPERVISOR_STATUS", "20 Hz (10–50 Hz)"),
    "supervisor_request_t": ("<P>_SUPERVISOR_REQUEST", "on demand"),
    "setpoint_t": ("<P>_SETPOINT", "on demand or streamed"),
    "plugin_info_t": ("(inside supervisor_status_t.plugins)", ""),
    "param_info_t": ("(inside plugin_info_t.params)", ""),
}
ORDER = ["joint_state_t", "wrench_t", "joint_command_t", "setpoint_t", "hal_status_t", "hal_request_t",
         "supervisor_status_t", "supervisor_request_t", "plugin_info_t", "param_info_t"]

FIELD = re.compile(r"^\s*([A-Za-z_][\w.]*)\s+([A-Za-z_]\w*)\s*(\[[^\]]*\])?\s*;\s*(?://\s*(.*))?$")
CONST = re.compile(r"^\s*const\s+(\w+)\s+(\w+)\s*=\s*([^;]+);\s*(?://\s*(.*))?$")
FRAME = re.compile(r"(base frame|sensor frame|task frame|in `frame`|URDF axis sign|URDF zero[^,)]*|"
                   r"sign[^,;]*|z-down frame|z-up)")


def parse(path):
    """One .lcm file → (struct name, header comment, constants, fields)."""
    name, header, consts, fields = None, [], [], []
    last = None  # the previous field, for comment lines that continue its comment
    with open(path, encoding="utf-8") as f:
        lines = f.read().splitlines()
    in_struct = False
    pending = []  # comment lines above a field (inside the struct)
    for raw in lines:
        line = raw.rstrip()
        if not in_struct:
            m = re.match(r"^struct\s+(\w+)", line)
            if m:
                name, in_struct = m.group(1), True
            elif line.startswith("//"):
                header.append(line[2:].strip())
            continue
        s = line.strip()
        if s in ("{", "}") or not s:
            pending, last = [], (None if not s else last)
            continue
        m = CONST.match(line)
        if m:
            consts.append({"type": m.group(1), "name": m.group(2), "value": m.group(3).strip(),
                           "comment": (m.group(4) or "").strip()})
            last = consts[-1]
            continue
        m = FIELD.match(line)
        if m:
            fields.append({"type": m.group(1), "name": m.group(2), "dims": m.group(3) or "",
                           "comment": (m.group(4) or "").strip(), "above": " ".join(pending)})
            pending, last = [], fields[-1]
            continue
        if s.startswith("//"):
            text = s[2:].strip()
            # A comment line indented to the field comments' column continues the line above.
            if last is not None and raw.index("//") > 20:
                last["comment"] += " " + text
            else:
                pending.append(text)
            continue
        raise SystemExit(f"{path}: cannot read line: {raw!r}")
    return name, " ".join(header), consts, fields


def unit_of(struct, f):
    if (struct, f["name"]) in UNIT_ELSEWHERE:
        return UNIT_ELSEWHERE[(struct, f["name"])]
    head = re.split(r"[,;]", f["comment"], maxsplit=1)[0].strip()
    if head in UNITS:
        return head
    if f["name"].endswith("_us"):
        return "µs"
    return ""


def needs_unit(f):
    return f["type"] in ("double", "float") or f["name"] == "utime" or f["name"].endswith("_us")


def frame_of(f):
    found = FRAME.findall(f["comment"])
    return "; ".join(dict.fromkeys(x.strip() for x in found)) if found else ""


def cell(text):
    return text.replace("|", "\\|") if text else "—"


def render(lcm_dir):
    types = {}
    for fn in sorted(os.listdir(lcm_dir)):
        if fn.endswith(".lcm"):
            name, header, consts, fields = parse(os.path.join(lcm_dir, fn))
            types[name] = (fn, header, consts, fields)
    missing = sorted(set(types) - set(ORDER))
    if missing:
        raise SystemExit(f"lcm_channels_doc.py: types {missing} are not in ORDER/CHANNELS: add them")
    problems = []
    out = ["# Channel reference",
           "",
           "<!-- Generated by tools/lcm_channels_doc.py from lcmtypes/*.lcm: do not edit here; edit the .lcm",
           "     comments and run `tools/lcm_channels_doc.py`. ctest ChannelsDocMatchesLcm fails when they differ. -->",
           "",
           "Every torquelab LCM type (package `torquelab`), the channel it travels on, and every field",
           "with its unit, frame and sign as the `.lcm` file states them. `<P>` is the arm's channel",
           "prefix (`--prefix`, default `ARM`). Units are SI; angles in rad; times `utime` in µs.",
           "Wrenches are `[fx fy fz tx ty tz]`. Arrays carry their length field (`[num_joints]`).",
           "",
           "`torquelab export` writes these fields as columns (µs fields in s, without the `_us`; one",
           "column per array element, numbered from 1: `q1…qn` for `position`) — see",
           "[experiments.md](experiments.md#looking-at-a-run) and, in the source tree,",
           "`tools/torquelab/export_tables.h`.",
           ""]
    out.append("| type | channel | rate |")
    out.append("|---|---|---|")
    for t in ORDER:
        ch, rate = CHANNELS[t]
        out.append(f"| [`{t}`](#{t}) | `{ch}` | {cell(rate)} |")
    out.append("")
    for t in ORDER:
        fn, header, consts, fields = types[t]
        ch, rate = CHANNELS[t]
        out += [f"## {t}", "", f"`lcmtypes/{fn}` — `{ch}`" + (f", {rate}" if rate else "") + ".", ""]
        if header:
            out += [header, ""]
        if consts:
            out += ["| constant | value | meaning |", "|---|---|---|"]
            for c in consts:
                out.append(f"| `{c['name']}` | {c['value']} | {cell(c['comment'])} |")
            out.append("")
        out += ["| field | LCM type | unit | frame / sign | description |", "|---|---|---|---|---|"]
        for f in fields:
            u = unit_of(t, f)
            if needs_unit(f) and not u:
                problems.append(f"lcmtypes/{fn}: {t}.{f['name']} ({f['type']}) has no unit: start its comment "
                                f"with one ({', '.join(sorted(UNITS))}) or name it in UNIT_ELSEWHERE")
            desc = f["comment"]
            m = re.match(r"^(.*)_(p99|max)(_us)?$", f["name"])
            if not desc and m:  # the rest of a statistics group: period_p50_us carries the comment
                first = next((g for g in fields if g["name"] == f"{m.group(1)}_p50{m.group(3) or ''}"), None)
                if first:
                    desc = f"{m.group(2)} of the same as `{first['name']}`"
            if f["above"]:
                desc = (f["above"] + " " + desc).strip()
            out.append(f"| `{f['name']}` | `{f['type']}{f['dims']}` | {cell(u)} | {cell(frame_of(f))} | "
                       f"{cell(desc)} |")
        out.append("")
    return "\n".join(out), problems, types


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lcm-dir", default=os.path.join(here, "..", "lcmtypes"))
    ap.add_argument("--out", default=os.path.join(here, "..", "docs", "channels.md"))
    ap.add_argument("--check", metavar="DOC", help="compare DOC with what the .lcm files give; exit 1 if it drifted")
    a = ap.parse_args()
    text, problems, types = render(a.lcm_dir)
    for p in problems:
        print(p, file=sys.stderr)
    if a.check:
        with open(a.check, encoding="utf-8") as f:
            have = f.read()
        ok = have == text + "\n"
        if not ok:
            print(f"{a.check} differs from what lcmtypes/*.lcm give: run tools/lcm_channels_doc.py", file=sys.stderr)
        fields = sum(len(v[3]) for v in types.values())
        print(f"{len(types)} types, {fields} fields; {len(problems)} without a unit; doc "
              f"{'matches' if ok else 'DIFFERS'}")
        return 0 if ok and not problems else 1
    with open(a.out, "w", encoding="utf-8") as f:
        f.write(text + "\n")
    print(f"wrote {a.out}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
