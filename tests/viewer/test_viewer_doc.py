#!/usr/bin/env python3
"""docs/viewer.md is true: every `--flag` it names is one torquelab-viewer's --help lists (and
every flag --help lists is in the page), and every project file or folder it names exists.

  test_viewer_doc.py VIEWER_EXE SOURCE_DIR
"""
import os
import re
import subprocess
import sys

exe, src = sys.argv[1], sys.argv[2]
page = open(os.path.join(src, "docs/viewer.md"), encoding="utf-8").read()
help_text = subprocess.run([exe, "--help"], capture_output=True, text=True, check=True).stdout
failures = []

in_page = set(re.findall(r"`(--[a-z][a-z-]*)", page))
in_help = set(re.findall(r"(--[a-z][a-z-]*)", help_text))
for f in sorted(in_page - in_help):
    failures.append(f"docs/viewer.md names {f}, which torquelab-viewer --help does not list")
for f in sorted(in_help - in_page - {"--help"}):
    failures.append(f"torquelab-viewer has {f}, which docs/viewer.md does not describe")

# Paths inside the project: a backticked or bare word with a slash under one of its top folders.
tops = ("tools/", "tests/", "robots/", "scripts/", "bench/", "docs/", "controllers/", "experiments/", "lcmtypes/")
for p in sorted(set(re.findall(r"[`\s(]((?:%s)[\w./-]*\w)" % "|".join(t.rstrip("/") + "/" for t in tops), page))):
    if "NAME" in p or "*" in p:
        continue
    if not os.path.exists(os.path.join(src, p)):
        failures.append(f"docs/viewer.md names {p}, which does not exist")
for p in re.findall(r"\./(scripts/[\w-]+)", page):
    if not os.access(os.path.join(src, p), os.X_OK):
        failures.append(f"docs/viewer.md names ./{p}, which is not an executable script")

for f in failures:
    print("FAIL:", f)
print(f"{len(in_page)} flags and the files named in docs/viewer.md checked: {len(failures)} problems")
sys.exit(1 if failures else 0)
