#!/usr/bin/env python3
"""Size limits of the sources (issue 16): no file under crates/*/src longer than 1 000 lines, none
under crates/core/src longer than 900, no function longer than 200 lines (tests included; a
function that is only a table of test data may be listed in ALLOWED with its reason).

A function's length is counted from its `fn` line to the line of its closing brace, found by
matching braces outside strings, chars and comments. Exit 1 and a list when a limit is exceeded.

    python3 scripts/size_check.py [--all]   # --all: print every function over 100 lines too
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
FILE_MAX = 1000
CORE_FILE_MAX = 900
FN_MAX = 200
# "path::fn" -> reason. Only tables of test data belong here.
ALLOWED = {}

FN_RE = re.compile(r"^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?(extern\s+\"[^\"]*\"\s+)?fn\s+([A-Za-z_][A-Za-z0-9_]*)")


def strip(text):
    """The text with string/char literals and comments blanked (newlines kept)."""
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
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth += 1
                    j += 2
                elif text.startswith("*/", j):
                    depth -= 1
                    j += 2
                else:
                    j += 1
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif c == "r" and re.match(r'r#*"', text[i:i + 10]) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            m = re.match(r'r(#*)"', text[i:])
            end = '"' + m.group(1)
            j = text.find(end, i + len(m.group(0)))
            j = n if j < 0 else j + len(end)
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            j += 1
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif c == "'":
            m = re.match(r"'(\\.|\\u\{[0-9a-fA-F]+\}|\\x[0-9a-fA-F]{2}|[^\\'])'", text[i:])
            if m:
                out.append(" " * len(m.group(0)))
                i += len(m.group(0))
            else:  # a lifetime
                out.append(c)
                i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path):
    src = strip(path.read_text())
    lines = src.split("\n")
    res = []
    for ln, line in enumerate(lines):
        m = FN_RE.match(line)
        if not m:
            continue
        # find the opening brace of the body (or a ';' for a declaration)
        depth, start = 0, None
        for k in range(ln, len(lines)):
            seg = lines[k] if k != ln else lines[k][m.end():]
            for ch in seg:
                if start is None:
                    if ch == ";" and depth == 0:
                        start = -1
                        break
                    if ch == "{" and depth == 0:
                        start = k
                        depth = 1
                        continue
                    if ch in "([":
                        depth += 1
                    elif ch in ")]":
                        depth -= 1
                else:
                    if ch == "{":
                        depth += 1
                    elif ch == "}":
                        depth -= 1
                        if depth == 0:
                            res.append((m.group(7), ln + 1, k + 1))
                            break
            if start == -1 or (start is not None and depth == 0):
                break
    return res


def main():
    show_all = "--all" in sys.argv
    bad = []
    for path in sorted(ROOT.glob("crates/*/src/**/*.rs")):
        rel = path.relative_to(ROOT).as_posix()
        n = len(path.read_text().split("\n")) - 1
        lim = CORE_FILE_MAX if rel.startswith("crates/core/src/") else FILE_MAX
        if n > lim:
            bad.append(f"{rel}: {n} lines (limit {lim})")
    for path in sorted(list(ROOT.glob("crates/*/**/*.rs")) + list(ROOT.glob("tests/**/*.rs"))):
        rel = path.relative_to(ROOT).as_posix()
        if "/target/" in rel:
            continue
        for name, a, b in functions(path):
            length = b - a + 1
            key = f"{rel}::{name}"
            if length > FN_MAX and key not in ALLOWED:
                bad.append(f"{rel}:{a}: fn {name} is {length} lines (limit {FN_MAX})")
            elif show_all and length > 100:
                print(f"  {rel}:{a}: fn {name} {length} lines")
    for b in bad:
        print(b)
    if bad:
        print(f"size_check: {len(bad)} over the limits")
        return 1
    print("size_check: all files and functions within the limits")
    return 0


if __name__ == "__main__":
    sys.exit(main())
