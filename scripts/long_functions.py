#!/usr/bin/env python3
"""Lists the functions longer than a bound (120 lines by default) in the C++ sources.

Usage: scripts/long_functions.py [--max-lines N] [--root DIR] [FOLDER ...]
       (folders default to core api server client store, below the repository root)

A function is a body in braces at namespace or class scope whose head (the text since the last
`;`, `{` or `}` at that scope) ends in a parameter list; lambdas and blocks inside it count as
part of it. Its length runs from the first line of its head to its closing brace, both included.
Comments, string and character literals (raw strings too) and preprocessor lines are blanked
first, so braces inside them do not count. Each row is LINES PATH:LINE NAME, longest first; a
function with a comment that says why it is long (a line with "long:" in the comment just above
it) is marked [reason given]. Exits 0; this is a list to read, not a check.
"""

import argparse
import os
import re
import sys

CONTROL = {"if", "for", "while", "switch", "catch", "do", "else", "try", "return"}


def blank(text):
    """Text with comments, literals and preprocessor lines replaced by spaces (newlines kept)."""
    out = []
    i, n = 0, len(text)
    at_line_start = True
    while i < n:
        c = text[i]
        if at_line_start and c == "#":
            # A preprocessor line, with its continuations.
            while i < n and text[i] != "\n":
                if text[i] == "\\" and i + 1 < n and text[i + 1] == "\n":
                    out.append(" \n")
                    i += 2
                    continue
                out.append(" ")
                i += 1
            continue
        if c == "\n":
            out.append(c)
            i += 1
            at_line_start = True
            continue
        if c in " \t":
            out.append(c)
            i += 1
            continue
        at_line_start = False
        if text.startswith("//", i):
            while i < n and text[i] != "\n":
                out.append(" ")
                i += 1
            continue
        if text.startswith("/*", i):
            end = text.find("*/", i + 2)
            end = n if end < 0 else end + 2
            out.append(re.sub(r"[^\n]", " ", text[i:end]))
            i = end
            continue
        m = re.match(r'(?:u8|u|U|L)?R"([^()\\ ]{0,16})\(', text[i:i + 40])
        if m and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            close = ")" + m.group(1) + '"'
            end = text.find(close, i + m.end())
            end = n if end < 0 else end + len(close)
            out.append('"' + re.sub(r"[^\n]", " ", text[i + 1:end - 1]) + '"')
            i = end
            continue
        if c in "\"'":
            # A digit separator (1'000) is not a character literal.
            if c == "'" and i > 0 and text[i - 1].isalnum() and i + 1 < n and text[i + 1].isalnum():
                out.append(" ")
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            out.append(c + " " * (min(j, n) - i - 1) + (c if j < n else ""))
            i = j + 1
            continue
        out.append(c)
        i += 1
    return "".join(out)


def head_kind(head):
    """What a `{` opens, from the text before it at namespace or class scope."""
    h = " ".join(head.split())
    if not h:
        return "block"
    if re.match(r"^(inline\s+)?namespace\b", h) or re.match(r'^extern\s+"', h):
        return "namespace"
    if re.search(r"\b(class|struct|union|enum)\b", h) and not re.search(r"\)\s*(const\s*)?$", h):
        if "(" not in h or re.match(r"^(template\s*<.*>\s*)?(class|struct|union|enum)\b", h):
            return "class"
    depth = 0
    for k, ch in enumerate(h):  # an initialiser: `= {` outside parentheses
        if ch in "(<[":
            depth += 1
        elif ch in ")>]":
            depth -= 1
        elif ch == "=" and depth <= 0 and not re.search(r"operator\s*$", h[:k]):
            if k + 1 < len(h) and h[k + 1] == "=":
                continue
            if k > 0 and h[k - 1] in "=!<>":
                continue
            return "data"
    if ")" in h:
        return "function"
    return "block"


def function_name(head):
    h = " ".join(head.split())
    # The name is what stands before the parameter list's opening parenthesis.
    depth = 0
    for k in range(len(h) - 1, -1, -1):
        if h[k] == ")":
            depth += 1
        elif h[k] == "(":
            depth -= 1
            if depth == 0:
                m = re.search(r"([~\w:<>,\s]*?(?:operator\s*\S+|[~\w]+))\s*$", h[:k])
                if m:
                    name = m.group(1).strip()
                    # The parameter list of a function, not of a ctor initialiser like `x_(y)`.
                    prior = h[:k].rstrip()
                    if re.search(r"\)\s*(const|noexcept|override|final|\s)*:\s*[\w:]*$", prior) or (
                            prior.endswith(",") or re.search(r"[\w)}]\s*,\s*[\w:]+$", prior)):
                        continue
                    return name.split()[-1] if name.split() else name
    return h[:60]


def skip_braces(text, i):
    """The index just past the brace that closes the one at `i`."""
    depth, j = 1, i + 1
    while j < len(text) and depth:
        depth += {"{": 1, "}": -1}.get(text[j], 0)
        j += 1
    return j


def scan(path):
    with open(path, encoding="utf-8", errors="replace") as f:
        text = blank(f.read())
    found = []
    stack = []  # kinds of the open braces
    head_start = 0
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        scope = stack[-1] if stack else "namespace"
        if scope in ("namespace", "class"):
            if c in ";":
                head_start = i + 1
            elif c == "}":
                stack.pop()
                head_start = i + 1
            elif c == "{":
                head = text[head_start:i]
                if head.count("(") > head.count(")"):
                    # A brace inside a parameter list (a default argument `= {}`).
                    i = skip_braces(text, i)
                    continue
                kind = head_kind(head)
                # `Foo() : a_{1}, b_{2} {`: a brace after a name in an initialiser list is a
                # member's initialiser, not the body.
                if kind == "function" and re.search(r"\)\s*(const|noexcept|\s)*:", " ".join(head.split())):
                    before = text[head_start:i].rstrip()
                    if before and (before[-1].isalnum() or before[-1] == "_"):
                        i = skip_braces(text, i)
                        continue
                if kind == "function":
                    first = head_start + len(head) - len(head.lstrip())
                    start_line = text.count("\n", 0, first) + 1
                    j = skip_braces(text, i)
                    end_line = text.count("\n", 0, j) + 1
                    found.append((end_line - start_line + 1, start_line, function_name(head)))
                    i = j
                    head_start = j
                    continue
                stack.append(kind if kind in ("namespace", "class") else "other")
                head_start = i + 1
        else:
            if c == "{":
                stack.append("other")
            elif c == "}":
                stack.pop()
                if not stack or stack[-1] in ("namespace", "class"):
                    head_start = i + 1
        i += 1
    return found


def has_reason(lines, start_line):
    """A comment just above the function (or its template line) saying `long:`."""
    k = start_line - 2
    while k >= 0 and lines[k].strip().startswith("//"):
        if "long:" in lines[k]:
            return True
        k -= 1
    return False


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-lines", type=int, default=120)
    parser.add_argument("--root", default=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    parser.add_argument("folders", nargs="*", default=["core", "api", "server", "client", "store"])
    args = parser.parse_args()
    rows = []
    for folder in args.folders:
        top = os.path.join(args.root, folder)
        for dirpath, dirnames, filenames in os.walk(top):
            dirnames[:] = sorted(d for d in dirnames if d not in ("node_modules", "dist", "build"))
            for name in sorted(filenames):
                if not name.endswith(".cc"):
                    continue
                path = os.path.join(dirpath, name)
                with open(path, encoding="utf-8", errors="replace") as f:
                    lines = f.read().split("\n")
                for length, line, fn in scan(path):
                    if length > args.max_lines:
                        rel = os.path.relpath(path, args.root)
                        rows.append((length, rel, line, fn, has_reason(lines, line)))
    rows.sort(key=lambda r: (-r[0], r[1], r[2]))
    for length, rel, line, fn, reason in rows:
        print(f"{length:5d} {rel}:{line} {fn}" + (" [reason given]" if reason else ""))
    print(f"{len(rows)} functions over {args.max_lines} lines "
          f"({sum(1 for r in rows if r[4])} with a stated reason)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
