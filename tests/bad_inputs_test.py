#!/usr/bin/env python3
"""Runs every row of the README's bad-input table (between the markers <!-- bad-inputs --> and
<!-- /bad-inputs -->): the row's command, in a fresh folder holding a copy of tests/bad_inputs/,
must exit with the row's code and say the row's text on stderr, and a command that fails must
leave no new file behind (nothing half written). Rows that open the viewer's window (--screenshot)
run under xvfb-run.

usage: bad_inputs_test.py STRIDE_BINARY VIEWER_BINARY|- SOURCE_DIR
"""
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile


def rows(readme):
    text = open(readme, encoding="utf-8").read()
    m = re.search(r"<!-- bad-inputs -->(.*?)<!-- /bad-inputs -->", text, re.S)
    if not m:
        sys.exit(f"{readme}: no <!-- bad-inputs --> table")
    out = []
    for line in m.group(1).splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        if len(cells) != 4 or cells[0] in ("input or action", "---") or set(cells[0]) <= {"-"}:
            continue
        what, command, says, code = cells
        strip = lambda c: c[1:-1] if c.startswith("`") and c.endswith("`") else c
        out.append((what, strip(command), strip(says), int(code)))
    return out


def main():
    stride, viewer, src = (a if a == "-" else os.path.abspath(a) for a in sys.argv[1:4])
    fixtures = os.path.join(src, "tests", "bad_inputs")
    table = rows(os.path.join(src, "README.md"))
    failures = 0
    skipped = 0
    for what, command, says, code in table:
        args = shlex.split(command)
        if args[0] == "env" and "stride-viewer" in args:
            i = args.index("stride-viewer")
        else:
            i = 0
        if args[i] == "stride":
            args[i] = stride
        elif args[i] == "stride-viewer":
            if viewer == "-":
                print(f"skip (no viewer built): {what}")
                skipped += 1
                continue
            args[i] = viewer
        else:
            print(f"FAIL: {what}: the command must start with stride or stride-viewer")
            failures += 1
            continue
        if "--screenshot" in args:
            if not shutil.which("xvfb-run"):
                print(f"FAIL: {what}: needs xvfb-run")
                failures += 1
                continue
            args = ["xvfb-run", "-a", "-s", "-screen 0 1280x720x24"] + args
        with tempfile.TemporaryDirectory() as tmp:
            work = os.path.join(tmp, "w")
            shutil.copytree(fixtures, work)
            before = set(os.listdir(work))
            env = dict(os.environ, XDG_STATE_HOME=os.path.join(tmp, "state"))
            if "--screenshot" in args and "ASAN_OPTIONS" in env:
                # Under scripts/sanitize.sh: Mesa's llvmpipe driver (dlopen'ed, unloaded at exit,
                # so no suppression can name it) leaks at exit; the leak check is off for the rows
                # that open a GL window, every other ASan and UBSan check stays on.
                env["ASAN_OPTIONS"] += ":detect_leaks=0"
            p = subprocess.run(args, cwd=work, env=env, capture_output=True, timeout=300)
            err = p.stderr.decode("utf-8", "replace")
            problems = []
            if p.returncode != code:
                problems.append(f"exit {p.returncode}, expected {code}")
            if says not in err:
                problems.append(f"stderr lacks '{says}'")
            try:
                p.stderr.decode("utf-8")
            except UnicodeDecodeError:
                problems.append("stderr is not valid UTF-8")
            left = set(os.listdir(work)) - before
            if code != 0 and left:
                problems.append(f"a failed command left {sorted(left)}")
            if problems:
                failures += 1
                print(f"FAIL: {what}: {'; '.join(problems)}\n  command: {command}\n  stderr: {err.strip()[:600]}")
    ran = len(table) - skipped
    print(f"{ran - failures} of {ran} bad-input rows run behave as the README says"
          + (f" ({skipped} viewer rows skipped: no viewer built)" if skipped else ""))
    if len(table) < 25:
        print(f"FAIL: the table has {len(table)} rows (at least 25 expected)")
        failures += 1
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
