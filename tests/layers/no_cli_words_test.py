#!/usr/bin/env python3
"""No command-line option name below cli/ (base/errors.hpp): the library's messages name options by
their API names ("shifts 9 ...", "exists"), and the front ends phrase them in their own words (the
qlift command: "--shifts 9 ...", "(use --force to overwrite)"). Every string literal in base/,
kernels/, engine/, io/ and python/ (C++ sources and headers, the Python stub) is searched for a
`--name` option; comments are not (they may say what the command does).

    tests/layers/no_cli_words_test.py [SOURCE_ROOT]

Checks the tree, then checks that the check catches an option name injected into a string literal
(plain, raw, in a Python string) and passes over one in a comment.
"""
import io
import os
import re
import sys
import tokenize

FOLDERS = ("base", "kernels", "engine", "io", "python")
CPP = (".cpp", ".hpp", ".h", ".cc")
PY = (".py", ".pyi")
OPTION = re.compile(r"(?<![-\w])--[a-z][a-z0-9-]*")


def cpp_literals(text):
    """(line, literal body) of every string literal of C++ source `text` (comments and character
    literals skipped; raw strings R"d(...)d" included)."""
    out = []
    i, n, line = 0, len(text), 1
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            line += text.count("\n", i, j)
            i = j
        elif c == "R" and i + 1 < n and text[i + 1] == '"' and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")) or (
                c in "uUL8" and re.match(r'(u8|u|U|L)R"', text[i:i + 4]) and (i == 0 or not text[i - 1].isalnum())):
            start = text.index('"', i) + 1
            paren = text.index("(", start)
            delim = ")" + text[start:paren] + '"'
            end = text.index(delim, paren)
            out.append((line, text[paren + 1:end]))
            line += text.count("\n", i, end)
            i = end + len(delim)
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append((line, text[i + 1:j]))
            i = j + 1
        elif c == "'" and not (i > 0 and (text[i - 1].isalnum())):  # a character literal, not a digit separator
            j = i + 1
            while j < n and text[j] != "'":
                j += 2 if text[j] == "\\" else 1
            i = j + 1
        else:
            i += 1
    return out


def py_literals(text):
    """(line, literal) of every string literal of Python source `text`."""
    return [(t.start[0], t.string) for t in tokenize.generate_tokens(io.StringIO(text).readline)
            if t.type == tokenize.STRING]


def findings(name, text):
    """Messages for each option name in a string literal of file `name` with contents `text`."""
    literals = py_literals(text) if name.endswith(PY) else cpp_literals(text)
    return [f"{name}:{line}: {m.group(0)} in a string literal"
            for line, body in literals for m in OPTION.finditer(body)]


def tree_findings(root):
    bad = []
    for folder in FOLDERS:
        for dirpath, _, files in os.walk(os.path.join(root, folder)):
            for f in sorted(files):
                if f.endswith(CPP + PY):
                    path = os.path.join(dirpath, f)
                    bad += findings(os.path.relpath(path, root), open(path, encoding="utf-8").read())
    return bad


def self_check():
    """The check finds injected option names in literals and none in comments."""
    caught = [
        ('a.cpp', 'throw E(path + ": exists (use --force to overwrite)");\n'),
        ('a.cpp', 'auto s = R"x(--shifts 9)x";\n'),
        ('a.cpp', "char c = 'x'; auto s = \"a\\\" --zero \\\"\";\n"),
        ('a.pyi', 'def f():\n    """As --compression does."""\n'),
    ]
    passed = [
        ('a.cpp', '// the command\'s --force\nint x = 1\'000; /* --shifts */ auto s = "shifts 9";\n'),
        ('a.cpp', 'auto s = "a - b -- c";  // "--strict"\n'),
        ('a.pyi', '# --force\nx = "overwrite=True"\n'),
    ]
    problems = []
    for name, text in caught:
        if not findings(name, text):
            problems.append(f"self-check: an option name in a literal went unnoticed: {text!r}")
    for name, text in passed:
        if findings(name, text):
            problems.append(f"self-check: flagged what is not an option name in a literal: {findings(name, text)}")
    return problems


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..")
    problems = self_check() + tree_findings(root)
    for p in problems:
        print(p)
    if problems:
        print(f"{len(problems)} problem(s): messages below cli/ name options by their API names (base/errors.hpp)")
        return 1
    print("no command-line option name in a string literal below cli/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
