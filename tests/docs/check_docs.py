#!/usr/bin/env python3
"""The documentation names only what exists: files, folders, commands and flags.

  check_docs.py --source SRC --build BUILD --program NAME=PATH... [--install | --prefix P]
                [--self-test] [--no-clone]

Checked in every page (README.md, docs/*.md and bench/README.md of a clone; README.md and docs/*.md
of an install):

  outside  no path in code points outside the project (`../shared/…`).
  links    every relative Markdown link resolves to a file or folder, relative to the page; a
           `#section` must be a heading of the page it points to (GitHub's heading ids).
  paths    every repository path written in code (an inline `span` or a code block) — a token that
           starts with a top-level entry of the source tree (`hal/`, `robots/…`, `README.md`,
           `.ci/run`; `{a,b}` expands, a `*` must match, a `<placeholder>` ends the checked part)
           exists in the source tree; a path under `build/` exists in the build tree.
  commands every `torquelab SUB` written in code names a subcommand listed by `torquelab --help`,
           and every `--flag` after it (and after `torquelab-hal`, `torquelab-supervisor`, the
           emulators and the hub; in a table row whose first cell is `PROGRAM` or `torquelab SUB`,
           every `--flag` span of the row) appears in that program's `[SUB] --help` output
           (stdout and stderr, exit 0). Until every program answers --help, a program or subcommand whose
           --help fails falls back to its source: the flag must appear as a string literal
           ("--flag" or "flag") in the program's source files; each fallback is printed as a NOTE.

In an install (`--install`: `cmake --install BUILD --prefix TMP` first; or `--prefix P`), the
installed pages are checked against the prefix, with this rule for paths:
  README.md, docs/…                 → P/share/doc/torquelab/…
  robots/…, experiments/…           → P/share/torquelab/…
  lcmtypes/*.lcm, tools/plot_csv.py, tools/templates/… → P/share/torquelab/…
  controllers/*.h, controllers/supervisor/*.h → P/include/torquelab/controllers/…
  controllers/model/*.h             → P/include/torquelab/model/…
  lcmtypes/*.h                      → P/include/torquelab/lcmtypes/…
  tools/cmake/TorquelabController.cmake → P/lib/cmake/torquelab/…
  PREFIX/…                          → P/…
Such a path must exist there. Any other repository path (a source file, `build/…`) names a file an
install does not have: it may appear only in a block (paragraph, list item, table or code block,
or the paragraph that introduces the table or code block) that says "source tree", or on a page
whose first paragraph says so.

--self-test plants, one at a time, a broken link, a missing path, an unknown subcommand and an
unknown flag into a copy of the pages (a copy of the source tree without its builds; the install's
pages in a copy of the prefix) and requires the check to fail, reporting exactly that one problem
more than the unchanged copy does.
Exit 0 when everything holds, 1 otherwise.
"""
import argparse
import glob
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile

PROGRAMS = ("torquelab", "torquelab-hal", "torquelab-supervisor", "torquelab-arm-emulator",
            "torquelab-drive-emulator", "torquelab-can-hub")
# Where a program's flags are defined, for the fallback while its --help does not work.
PROGRAM_SOURCES = {
    "torquelab": ["tools/torquelab/*.cpp", "tools/torquelab/*.h"],
    "torquelab-hal": ["hal/*.cpp", "hal/*.h"],
    "torquelab-supervisor": ["controllers/supervisor/*.cpp", "controllers/supervisor/*.h"],
    "torquelab-arm-emulator": ["sim/can/arm/*.cpp", "sim/can/arm/*.h"],
    "torquelab-drive-emulator": ["sim/can/*.cpp", "sim/can/*.h"],
    "torquelab-can-hub": ["hal/can/port/*.cpp", "hal/can/port/*.h"],
}
INSTALL_MAP = [  # (source path, install path): the path itself, or anything below it
    ("README.md", "share/doc/torquelab/README.md"),
    ("docs", "share/doc/torquelab/docs"),
    ("robots", "share/torquelab/robots"),
    ("experiments", "share/torquelab/experiments"),
    ("tools/plot_csv.py", "share/torquelab/tools/plot_csv.py"),
    ("tools/templates", "share/torquelab/tools/templates"),
    ("tools/cmake/TorquelabController.cmake", "lib/cmake/torquelab/TorquelabController.cmake"),
]
INSTALL_FOLDERS = {"tools": "share/torquelab/tools", "lcmtypes": "share/torquelab/lcmtypes"}  # the folder only
SOURCE_TREE = "source tree"


def install_location(path):
    """Where an install keeps the repository path `path`, or None if it is not installed."""
    bare = path.rstrip("/")
    if bare in INSTALL_FOLDERS:
        return INSTALL_FOLDERS[bare]
    for src, dst in INSTALL_MAP:
        if bare == src or bare.startswith(src + "/"):
            return dst + bare[len(src):]
    if bare.startswith("lcmtypes/"):
        if bare.endswith(".lcm"):
            return "share/torquelab/" + bare
        if bare.endswith(".h"):
            return "include/torquelab/" + bare
        return None
    if bare.startswith("controllers/") and bare.endswith(".h"):
        if bare.startswith("controllers/model/"):
            return "include/torquelab/model/" + bare[len("controllers/model/"):]
        return "include/torquelab/" + bare
    return None


# ---------------------------------------------------------------------------------- Markdown

def strip_comments(text):
    return re.sub(r"<!--.*?-->", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)


def blocks(text):
    """The page as blocks: (kind, first line number, lines). kind: code, table, list, para, heading.
    List blocks are split into their items."""
    out, cur, kind, start = [], [], None, 0
    lines = text.split("\n")
    i = 0

    def flush():
        nonlocal cur, kind
        if cur:
            out.append((kind, start, cur))
        cur, kind = [], None

    while i < len(lines):
        line = lines[i]
        if re.match(r"^\s*(```|~~~)", line):
            flush()
            fence = line.strip()[:3]
            start, body = i + 1, [line]
            i += 1
            while i < len(lines) and not lines[i].strip().startswith(fence):
                body.append(lines[i])
                i += 1
            out.append(("code", start, body[1:]))
            i += 1
            continue
        if not line.strip():
            flush()
            i += 1
            continue
        if line.startswith("    ") and kind is None and (not out or out[-1][0] != "list"):
            flush()
            start, body = i + 1, []
            while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
                body.append(lines[i][4:])
                i += 1
            out.append(("code", start, body))
            continue
        if line.startswith("#"):
            flush()
            out.append(("heading", i + 1, [line]))
            i += 1
            continue
        is_item = re.match(r"^(\s{0,3})([-*+]|\d+\.)\s", line)
        if kind is None:
            start = i + 1
            kind = "table" if line.lstrip().startswith("|") else "list" if is_item else "para"
        elif kind == "list" and is_item and not line.startswith("  "):
            flush()
            start, kind = i + 1, "list"
        cur.append(line)
        i += 1
    flush()
    return out


def code_spans(line):
    """Inline code spans of a prose line."""
    return re.findall(r"(`+)(.+?)\1", line)


def slugs(path):
    """GitHub's heading ids of a Markdown file."""
    seen, ids = {}, set()
    try:
        text = strip_comments(open(path, encoding="utf-8").read())
    except OSError:
        return ids
    for kind, _, lines in blocks(text):
        if kind != "heading":
            continue
        title = re.sub(r"^#+\s*", "", lines[0]).strip()
        slug = re.sub(r"[^\w\- ]", "", title.lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        ids.add(slug if n == 0 else f"{slug}-{n}")
    return ids


# ------------------------------------------------------------------------------------ checks

class Checker:
    def __init__(self, source, build, programs, prefix=None, help_cache=None):
        self.source, self.build, self.programs, self.prefix = source, build, programs, prefix
        self.top = sorted(e for e in os.listdir(source)
                          if e not in (".git",) and not e.startswith("build"))
        self.errors, self.notes = [], {}
        self.help_cache = help_cache if help_cache is not None else {}

    def error(self, page, line, text):
        self.errors.append(f"{page}:{line}: {text}")

    # ---- programs
    def help_of(self, program, sub=None):
        """(ok, text) of `program [sub] --help`."""
        exe = self.programs.get(program)
        key = (exe, sub)
        if key not in self.help_cache:
            if not exe:
                self.help_cache[key] = (False, "")
            else:
                cmd = [exe] + ([sub] if sub else []) + ["--help"]
                try:
                    r = subprocess.run(cmd, capture_output=True, text=True, timeout=30, stdin=subprocess.DEVNULL)
                    self.help_cache[key] = (r.returncode == 0, r.stdout + r.stderr)
                except (OSError, subprocess.TimeoutExpired) as e:
                    self.help_cache[key] = (False, str(e))
        return self.help_cache[key]

    def subcommands(self):
        ok, text = self.help_of("torquelab")
        if not ok:
            return None
        subs, in_list = set(), False
        for line in text.splitlines():
            if re.match(r"^\s*(commands|subcommands)\s*:", line, re.I):
                in_list = True
                continue
            if in_list:
                m = re.match(r"^ {2}([a-z][a-z0-9-]*)(\s|$)", line)
                if m:
                    subs.add(m.group(1))
                elif line.strip() and not line.startswith(" "):
                    in_list = False
        return subs

    def flag_known(self, program, sub, flag):
        ok, text = self.help_of(program, sub)
        if flag == "--help":  # documented as working only where it does
            return ok, None
        if ok:
            return flag in set(re.findall(r"--[a-z][a-z0-9-]*", text)), None
        # Fallback while this --help does not work: the flag as a string literal in its sources.
        name = flag[2:]
        pattern = re.compile(r'"(--)?' + re.escape(name) + r'"')
        for g in PROGRAM_SOURCES.get(program, []):
            for f in glob.glob(os.path.join(self.source, g)):
                if pattern.search(open(f, encoding="utf-8", errors="replace").read()):
                    return True, "source"
        return False, "source"

    # ---- one page
    def check_page(self, page, shown, installed_root=None):
        """page: the file; shown: its name in messages; installed_root: P when checking an install."""
        text = strip_comments(open(page, encoding="utf-8").read())
        bl = blocks(text)
        prose = [b for b in bl if b[0] in ("para", "list", "table")]
        page_is_source = bool(prose) and SOURCE_TREE in " ".join(prose[0][2]).lower()
        prev = None
        for kind, start, lines in bl:
            marked = page_is_source or SOURCE_TREE in " ".join(lines).lower() or (
                kind in ("code", "table", "list") and prev is not None and prev[0] == "para"
                and SOURCE_TREE in " ".join(prev[2]).lower())
            for k, line in enumerate(lines):
                n = start + k
                if kind == "code":
                    self.check_code(line, shown, n, marked, installed_root)
                    continue
                spans = [span for _, span in code_spans(line)]
                for span in spans:
                    self.check_code(span, shown, n, marked, installed_root)
                if kind == "table" and spans:
                    self.check_table_row(line, spans, shown, n)
                line_wo_code = re.sub(r"(`+)(.+?)\1", "", line)
                for target in re.findall(r"\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)", line_wo_code):
                    self.check_link(page, target, shown, n)
            if kind != "heading":
                prev = (kind, start, lines)

    def check_table_row(self, line, spans, shown, n):
        """A table row whose first cell is a program (`torquelab-hal`) or a subcommand
        (`torquelab goal`): every `--flag` span of the row belongs to it."""
        first = line.strip().strip("|").split("|")[0]
        m = re.fullmatch(r"\s*`([^`]+)`\s*", first)
        if not m:
            return
        words = m.group(1).split()
        if not words or words[0] not in PROGRAMS or len(words) > 2:
            return
        flags = [sp.split()[0] for sp in spans if sp.startswith("--")]
        if flags:
            self.check_command(words[0], words[1:] + flags, shown, n)

    def check_link(self, page, target, shown, n):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            return
        path, _, anchor = target.partition("#")
        dest = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path else page
        if not os.path.exists(dest):
            self.error(shown, n, f"link ({target}): {path} does not exist")
            return
        if anchor and dest.endswith(".md") and anchor not in slugs(dest):
            self.error(shown, n, f"link ({target}): no heading #{anchor} in {path or 'this page'}")

    def check_code(self, code, shown, n, marked, installed_root):
        code = code.replace("…", " ")
        for word in re.split(r"[\s;()\"'=|]+", code):
            for token in [word] if "{" in word else word.split(","):
                self.check_path_token(token, shown, n, marked, installed_root)
        self.check_commands(code, shown, n)

    def check_path_token(self, token, shown, n, marked, installed_root):
        token = re.split(r"[:$]", token.strip("`[]").rstrip("."))[0]
        if token.startswith("./"):
            token = token[2:]
        if not token:
            return
        if token.startswith("../"):
            self.error(shown, n, f"`{token}` points outside the project: a user's clone does not have it")
            return
        head = token.split("/")[0]
        is_prefix = head == "PREFIX"
        if head not in self.top and head != "build" and not is_prefix:
            return
        if "/" not in token and not os.path.isfile(os.path.join(self.source, head)):
            return  # a bare word that happens to name a folder ("tools", "build") is not a path
        if is_prefix and not installed_root:
            return  # an install's path: checked against the install
        for path in expand(token):
            path = re.split(r"[<>]|\bNAME\b|\bSTAMP\b", path)[0]
            if not path or path in ("PREFIX/",):
                continue
            if installed_root:
                if is_prefix:
                    where = os.path.join(installed_root, path[len("PREFIX/"):])
                    if not exists(where):
                        self.error(shown, n, f"{path}: not in the install ({where})")
                    continue
                loc = install_location(path)
                if loc is None:
                    if not marked:
                        self.error(shown, n, f"`{path}` is not installed: name it as in the source tree, "
                                             f"or not at all, in an installed page")
                elif not exists(os.path.join(installed_root, loc)):
                    self.error(shown, n, f"`{path}`: not in the install (looked for {loc})")
            else:
                root, rel = (self.build, path[len("build/"):]) if head == "build" else (self.source, path)
                if not exists(os.path.join(root, rel)):
                    self.error(shown, n, f"`{path}` does not exist (in {root})")

    def check_commands(self, code, shown, n):
        code = re.sub(r"(^|\s)#.*$", "", code)  # a shell comment
        for seg in re.split(r";|&&|\|\||\||&(?=\s|$)|\$\(", code):
            try:
                tokens = shlex.split(seg, comments=False, posix=True)
            except ValueError:
                tokens = seg.split()
            for i, t in enumerate(tokens):
                program = os.path.basename(t)
                if program in PROGRAMS and (t == program or "/" in t):
                    self.check_command(program, tokens[i + 1:], shown, n)
                    break

    def check_command(self, program, rest, shown, n):
        sub = None
        if program == "torquelab" and rest and not rest[0].startswith("-"):
            word = rest[0]
            if not re.match(r"^[a-z][a-z0-9-]*$", word):
                return  # output ("torquelab up: …") or prose, not a command line
            subs = self.subcommands()
            if subs is None:
                self.error(shown, n, "`torquelab --help` failed: cannot check subcommands")
                return
            if word not in subs:
                self.error(shown, n, f"`torquelab {word}`: no such subcommand (torquelab --help lists "
                                     f"{', '.join(sorted(subs))})")
                return
            sub, rest = word, rest[1:]
        if rest and rest[0].endswith(":"):
            return
        if program not in self.programs:
            self.error(shown, n, f"{program}: no program given to check its flags")
            return
        for t in rest:
            if not t.startswith(("-", "[")):
                continue
            for flag in re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", t):
                known, how = self.flag_known(program, sub, flag)
                what = f"{program} {sub}" if sub else program
                if how == "source":
                    self.notes.setdefault(what, set()).add(flag)
                if not known and flag == "--help":
                    self.error(shown, n, f"`{what} --help` does not work (exit code not 0)")
                elif not known:
                    self.error(shown, n, f"`{what} {flag}`: {flag} is not an option of {what} "
                                         f"({'its source' if how else 'its --help'} does not name it)")


def expand(token):
    """`a/{b,c}.h` → [a/b.h, a/c.h]."""
    m = re.search(r"\{([^{}]*)\}", token)
    if not m:
        return [token]
    out = []
    for alt in m.group(1).split(","):
        out += expand(token[:m.start()] + alt + token[m.end():])
    return out


def exists(path):
    if any(c in path for c in "*?"):
        return bool(glob.glob(path))
    return os.path.exists(path)


# ------------------------------------------------------------------------------------ runs

def clone_pages(root):
    pages = [os.path.join(root, "README.md")] + sorted(glob.glob(os.path.join(root, "docs", "*.md")))
    if os.path.exists(os.path.join(root, "bench", "README.md")):
        pages.append(os.path.join(root, "bench", "README.md"))
    return pages


def install_pages(prefix):
    doc = os.path.join(prefix, "share", "doc", "torquelab")
    return [os.path.join(doc, "README.md")] + sorted(glob.glob(os.path.join(doc, "docs", "*.md")))


def check_clone(source, build, programs, cache):
    c = Checker(source, build, programs, help_cache=cache)
    for p in clone_pages(source):
        c.check_page(p, os.path.relpath(p, source))
    return c


def check_install(source, build, prefix, cache):
    programs = {p: os.path.join(prefix, "bin", p) for p in PROGRAMS if os.path.exists(os.path.join(prefix, "bin", p))}
    c = Checker(source, build, programs, prefix=prefix, help_cache=cache)
    pages = install_pages(prefix)
    if not os.path.exists(pages[0]):
        c.error(pages[0], 0, "README.md is not installed")
    for p in pages:
        if os.path.exists(p):
            c.check_page(p, "installed " + os.path.relpath(p, prefix), installed_root=prefix)
    return c


def report(title, c):
    print(f"== {title}: {len(c.errors)} problem(s)")
    for what, flags in sorted(c.notes.items()):
        print(f"  NOTE: `{what} --help` fails: {', '.join(sorted(flags))} checked against its source instead")
    for e in c.errors:
        print("  " + e)
    return not c.errors


PLANTS = [  # (what, text appended to a page, a fragment the error must contain, where: clone/install/both)
    ("a broken link", "\nSee [the missing page](no-such-page.md).\n", "no-such-page.md does not exist", "both"),
    ("a link to a missing section", "\nSee [the theory](architecture.md#no-such-section).\n",
     "no heading #no-such-section", "both"),
    ("a source file named as if installed", "\nThe rules are in `hal/safety.h`.\n",
     "`hal/safety.h` is not installed", "install"),
    ("a missing file", "\nThe rules are in `docs/no_such_file.md`.\n", "docs/no_such_file.md", "both"),
    ("an unknown subcommand", "\n```\ntorquelab frobnicate\n```\n", "torquelab frobnicate`: no such subcommand",
     "both"),
    ("an unknown flag", "\n```\ntorquelab up --backend sim --no-such-flag\n```\n", "--no-such-flag is not an option",
     "both"),
    ("an unknown flag in a program's table row", "\n| program | flags |\n|---|---|\n| `torquelab-hal` | `--bogus-flag` |\n",
     "--bogus-flag is not an option of torquelab-hal", "both"),
]


def self_test(source, build, programs, prefix, cache):
    ok = True
    tmp = tempfile.mkdtemp(prefix="torquelab_docs_selftest_")
    try:
        copy = os.path.join(tmp, "src")
        shutil.copytree(source, copy, symlinks=True,
                        ignore=lambda d, names: [n for n in names if (d == source and (n.startswith("build") or n == ".git"))])
        copies = [("clone", copy, os.path.join(copy, "docs", "sdk.md"), lambda: check_clone(copy, build, programs, cache))]
        if prefix:
            pcopy = os.path.join(tmp, "prefix")
            shutil.copytree(prefix, pcopy, symlinks=True)
            copies.append(("install", pcopy, os.path.join(pcopy, "share", "doc", "torquelab", "docs", "sdk.md"),
                           lambda: check_install(source, build, pcopy, cache)))
        for where, _, page, run in copies:
            original = open(page, encoding="utf-8").read()
            baseline = set(run().errors)  # what the unchanged copy reports (nothing, on a good tree)
            for what, text, expect, plant_where in PLANTS:
                if plant_where not in ("both", where):
                    continue
                with open(page, "w", encoding="utf-8") as f:
                    f.write(original + text)
                c = run()
                new = [e for e in c.errors if e not in baseline]
                good = len(new) == 1 and expect in new[0] and c.errors
                print(f"== self-test, {where}: {what} planted in {os.path.basename(page)} -> "
                      f"{'the check fails on it, as it must' if good else 'NOT DETECTED as expected'}")
                for e in new:
                    print("    " + e)
                ok &= bool(good)
            with open(page, "w", encoding="utf-8") as f:
                f.write(original)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", required=True)
    ap.add_argument("--build", required=True)
    ap.add_argument("--program", action="append", default=[], metavar="NAME=PATH")
    ap.add_argument("--install", action="store_true", help="cmake --install BUILD into a temporary prefix, check it")
    ap.add_argument("--cmake", default="cmake", help="the cmake program for --install")
    ap.add_argument("--prefix", help="check this existing install instead")
    ap.add_argument("--self-test", action="store_true")
    ap.add_argument("--no-clone", action="store_true", help="skip the clone's pages")
    a = ap.parse_args()
    source, build = os.path.abspath(a.source), os.path.abspath(a.build)
    programs = dict(p.split("=", 1) for p in a.program)
    cache = {}
    ok = True
    if not a.no_clone:
        ok &= report(f"the pages of the source tree {source}", check_clone(source, build, programs, cache))
    tmp, prefix = None, a.prefix and os.path.abspath(a.prefix)
    try:
        if a.install and not prefix:
            tmp = tempfile.mkdtemp(prefix="torquelab_docs_install_")
            prefix = tmp
            r = subprocess.run([a.cmake, "--install", build, "--prefix", prefix], capture_output=True, text=True)
            if r.returncode != 0:
                print(f"== cmake --install {build} --prefix {prefix} failed:\n{r.stdout}{r.stderr}")
                return 1
        if prefix:
            ok &= report(f"the installed pages in {prefix}", check_install(source, build, prefix, cache))
        if a.self_test:
            ok &= self_test(source, build, programs, prefix, cache)
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
    print("docs: every reference resolves" if ok else "docs: FAILED (above)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
