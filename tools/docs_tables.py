#!/usr/bin/env python3
"""docs_tables.py - write the docs' key tables from the programs that define the keys.

The key tables in the docs are never written by hand: between the lines
    <!-- BEGIN generated: NAME -->
    <!-- END generated: NAME -->
of a Markdown file, the output of NAME's command (below) is written.

    tools/docs_tables.py [--build DIR] --write   regenerate every block in place
    tools/docs_tables.py [--build DIR] --check   exit 1 (and say which) if a block is stale

Exit status: 0 current / written, 1 stale, 2 a command or file failed.
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
# block name -> (file, command relative to the build directory)
BLOCKS = {
    "calibration-keys": ("docs/calibration.md", ["gen_calib", "--doc"]),
    "scenario-keys": ("scenarios/README.md", ["mil", "--keys"]),
}


class Failed(Exception):
    """A command or a file failed: exit 2."""


def render(build: str, name: str) -> str:
    _, cmd = BLOCKS[name]
    exe = os.path.join(build, cmd[0])
    try:
        r = subprocess.run([exe, *cmd[1:]], capture_output=True, text=True, cwd=ROOT)
    except OSError as e:
        raise Failed(f"{exe}: {e.strerror} (build it: make {exe})") from None
    if r.returncode != 0:
        raise Failed(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()}")
    return r.stdout


def main(argv=None) -> int:
    try:
        return _main(argv)
    except Failed as e:
        print(f"docs_tables: {e}", file=sys.stderr)
        return 2


def _main(argv) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                epilog="exit status (docs/exit-status.md): 0 written or current, "
                                       "1 --check: a table is stale, 2 usage error or a file that "
                                       "cannot be read or written.")
    p.add_argument("--build", default=os.environ.get("IWIP_BUILD", "build"))
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", action="store_true")
    g.add_argument("--check", action="store_true")
    a = p.parse_args(argv)
    stale = []
    for name, (rel, _) in BLOCKS.items():
        path = os.path.join(ROOT, rel)
        try:
            text = open(path, encoding="utf-8").read()
        except OSError as e:
            print(f"docs_tables: {rel}: {e.strerror}", file=sys.stderr)
            return 2
        pat = re.compile(r"(<!-- BEGIN generated: %s -->\n)(.*?)(<!-- END generated: %s -->)"
                         % (re.escape(name), re.escape(name)), re.S)
        m = pat.search(text)
        if m is None:
            print(f"docs_tables: {rel}: no block '{name}'", file=sys.stderr)
            return 2
        want = render(a.build, name)
        if m.group(2) != want:
            stale.append(f"{rel} ({name})")
            if a.write:
                text = text[:m.start(2)] + want + text[m.end(2):]
                with open(path, "w", encoding="utf-8") as f:
                    f.write(text)
    if a.check and stale:
        print("docs_tables: stale: " + ", ".join(stale) + " (make docs-tables)", file=sys.stderr)
        return 1
    if a.write:
        print("docs_tables: " + (("rewrote " + ", ".join(stale)) if stale else "all current"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
