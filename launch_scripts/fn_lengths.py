#!/usr/bin/env python3
"""fn_lengths.py: the Rust functions longer than a limit (default 80 lines, signature to closing brace).

Usage: python3 launch_scripts/fn_lengths.py [--max 80] [--all] [PATH...]   (default PATH: src)
Prints `lines  file:line  name` for every longer function, longest first, and exits 1 if any is
left that is not a declarative table (TABLES below), so it can gate a check. `--all` lists every
function with its length. Reads the text only: string, char and comment contents are blanked
before the braces are matched, so a `{` inside a string does not count.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

# Functions that are declarative tables (one row per entry), allowed to be long (BRIEF: "except
# declarative tables"). file suffix, function name.
TABLES = {("src/app/params.rs", "specs")}

FN = re.compile(r"^\s*(?:pub(?:\([^)]*\))?\s+)?(?:const\s+)?(?:async\s+)?(?:unsafe\s+)?(?:extern\s+\"[^\"]*\"\s+)?fn\s+(\w+)")


def blank(text: str) -> str:
    """text with comments, strings and char literals replaced by spaces (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j, depth = i + 2, 1
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif (m := re.match(r'b?r(#*)"', text[i:])) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            end = '"' + m.group(1)
            j = text.find(end, i + len(m.group(0)))
            j = n if j < 0 else j + len(end)
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append(re.sub(r"[^\n]", " ", text[i:j + 1]))
            i = j + 1
        elif c == "'" and (m := re.match(r"'(\\.[^']*|[^\\'])'", text[i:])):
            out.append(" " * len(m.group(0)))
            i += len(m.group(0))
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path: Path):
    """(name, first line, line count) of every fn with a body in path."""
    text = blank(path.read_text())
    lines = text.split("\n")
    offsets = [0]
    for line in lines:
        offsets.append(offsets[-1] + len(line) + 1)
    for k, line in enumerate(lines):
        m = FN.match(line)
        if not m:
            continue
        # The body: the first `{` after the signature at depth 0 of parentheses; `;` first = no body.
        i, depth = offsets[k] + m.end(), 0
        while i < len(text):
            ch = text[i]
            if ch in "([":
                depth += 1
            elif ch in ")]":
                depth -= 1
            elif depth == 0 and ch == ";":
                i = -1
                break
            elif depth == 0 and ch == "{":
                break
            i += 1
        if i < 0 or i >= len(text):
            continue
        braces, j = 0, i
        while j < len(text):
            if text[j] == "{":
                braces += 1
            elif text[j] == "}":
                braces -= 1
                if braces == 0:
                    break
            j += 1
        end_line = text.count("\n", 0, j) + 1
        yield m.group(1), k + 1, end_line - k


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("paths", nargs="*", default=["src"])
    ap.add_argument("--max", type=int, default=80)
    ap.add_argument("--all", action="store_true")
    ap.add_argument("--exclude", action="append", default=[], help="a path prefix to leave out (repeatable)")
    args = ap.parse_args()
    rows = []
    for p in args.paths:
        files = [Path(p)] if Path(p).is_file() else sorted(Path(p).rglob("*.rs"))
        for f in files:
            if any(str(f).startswith(e) for e in args.exclude):
                continue
            for name, line, n in functions(f):
                rows.append((n, f"{f}:{line}", name, any(str(f).endswith(t) and name == fn for t, fn in TABLES)))
    rows.sort(key=lambda r: -r[0])
    bad = 0
    for n, where, name, table in rows:
        if args.all or n > args.max:
            print(f"{n:5d}  {where}  {name}{'  (declarative table)' if table else ''}")
            bad += n > args.max and not table
    print(f"fn_lengths: {bad} function(s) over {args.max} lines (declarative tables excepted)", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
