#!/usr/bin/env python3
"""The documentation holds together (docs/contributing.md, "Tests of the tree"):

- README.md is a user's guide of at most 300 lines that starts (right after its title) with the two
  commands a new user runs, `scripts/demo` and `scripts/test`, each with its one-line comment;
- every relative link in README.md and docs/*.md names a file that exists, and every `#anchor`
  names a heading of the file it points to (GitHub's heading slugs);
- no issue reference (a '#' and digits, or the word issue and a number) and no who-measured-when
  phrase (WHO_WHEN below) in README.md, docs/, CMakeLists.txt, or any text file under base kernels
  engine io cli python bench scripts tests cmake (test data and fuzz corpora excepted). This file writes its own
  examples in pieces, so that it passes its own check.

    tests/layers/docs_test.py [SOURCE_ROOT]

Checks the tree, then checks that each check catches a violation injected into a copy of what it
read (a long README, the commands moved, a dangling link, a dangling anchor, issue references).
"""
import os
import re
import sys

MAX_README_LINES = 300
# The two commands at the top of README.md, exactly (a fenced sh block).
COMMANDS = [
    "# the main job: installs packages, builds, imports tests/data/louise.bvh, denoises it, computes features",
    "scripts/demo",
    "# the whole test suite: installs packages, builds everything in build/, runs ctest",
    "scripts/test",
]
# How far down the block may start: the title, a blank line, the fence.
COMMANDS_WITHIN = 4
SOURCE_DIRS = ("base", "kernels", "engine", "io", "cli", "python", "bench", "scripts", "tests", "cmake")
SOURCE_FILES = ("CMakeLists.txt",)
# Test data: BVH captures, archives, fuzz seeds and reproducers (their bytes are not prose).
EXCLUDED = ("tests/data/", "tests/fuzz/corpus/", "tests/fuzz/hdf5-known/")
EXCLUDED_KEEP = ("tests/fuzz/hdf5-known/README.md", "tests/fuzz/hdf5-known/h5walk.c")
BINARY_SUFFIXES = (".h5", ".hdf5", ".png", ".bvh", ".gz")

# An issue number: a '#' and digits not preceded by a word character, '&' or '/' (so an HTML
# entity, "a#1" and a URL fragment are not), and the word issue (or issues) followed by a number.
ISSUE_REFS = [re.compile(r"(?<![\w&/])#[0-9]+\b"), re.compile(r"\bissues?\s*#?\s*[0-9]+", re.I)]
WHO_WHEN = re.compile(r"\bthis session\b|\bthis VM\b|\bthat hour\b|\bthe issue's\b", re.I)

LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)|!\[[^\]]*\]\(([^)\s]+)\)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def slug(text):
    """GitHub's anchor for a heading: lower case, markup and punctuation dropped, spaces to '-'."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link's text only
    text = text.lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def strip_code(lines):
    """The lines outside fenced code blocks (inline code stays: links do not live there anyway)."""
    out, fence = [], None
    for line in lines:
        m = re.match(r"^\s*(```+|~~~+)", line)
        if m:
            if fence is None:
                fence = m.group(1)[0] * 3
            elif line.strip().startswith(fence):
                fence = None
            out.append("")
            continue
        out.append("" if fence else line)
    return out


def anchors(lines):
    seen, result = {}, set()
    for line in strip_code(lines):
        m = HEADING.match(line)
        if not m:
            continue
        s = slug(m.group(2))
        n = seen.get(s, 0)
        seen[s] = n + 1
        result.add(s if n == 0 else f"{s}-{n}")
    return result


def readme_problems(lines):
    bad = []
    if len(lines) > MAX_README_LINES:
        bad.append(f"README.md: {len(lines)} lines, more than {MAX_README_LINES}")
    start = None
    for i, line in enumerate(lines[: COMMANDS_WITHIN + 1]):
        if line.startswith("```"):
            start = i
            break
    if start is None or lines[start + 1 : start + 1 + len(COMMANDS)] != COMMANDS or \
            lines[start + 1 + len(COMMANDS)].strip() != "```":
        bad.append("README.md: does not start with the two commands (scripts/demo, scripts/test) "
                   f"in a code block within its first {COMMANDS_WITHIN + 1} lines")
    return bad


def link_problems(docs):
    """docs: {relative path: lines}. Every relative link resolves, every anchor names a heading."""
    bad = []
    heads = {path: anchors(lines) for path, lines in docs.items()}
    for path, lines in sorted(docs.items()):
        for n, line in enumerate(strip_code(lines), 1):
            line = re.sub(r"`[^`]*`", "", line)  # inline code is not a link
            for m in LINK.finditer(line):
                target = m.group(1) or m.group(2)
                if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):
                    continue  # http:, https:, mailto:
                file_part, _, anchor = target.partition("#")
                if file_part:
                    dest = os.path.normpath(os.path.join(os.path.dirname(path), file_part)).replace(os.sep, "/")
                else:
                    dest = path
                if dest not in docs and not docs_exists(dest):
                    bad.append(f"{path}:{n}: link to {target}: no file {dest}")
                    continue
                if anchor:
                    if dest not in heads:
                        if dest.endswith(".md"):
                            heads[dest] = anchors(read_lines(os.path.join(ROOT, dest)))
                        else:
                            bad.append(f"{path}:{n}: link to {target}: an anchor into a file that is not markdown")
                            continue
                    if anchor not in heads[dest]:
                        bad.append(f"{path}:{n}: link to {target}: no heading #{anchor} in {dest}")
    return bad


def issue_problems(texts):
    """texts: {relative path: text}. No issue number, no who-measured-when phrase."""
    bad = []
    for path, text in sorted(texts.items()):
        for n, line in enumerate(text.split("\n"), 1):
            for pattern in ISSUE_REFS:
                m = pattern.search(line)
                if m:
                    bad.append(f"{path}:{n}: an issue reference '{m.group(0)}'")
            m = WHO_WHEN.search(line)
            if m:
                bad.append(f"{path}:{n}: says who measured when: '{m.group(0)}'")
    return bad


ROOT = "."


def docs_exists(rel):
    return os.path.exists(os.path.join(ROOT, rel))


def read_lines(path):
    with open(path, encoding="utf-8") as f:
        return f.read().splitlines()


def read_text(path):
    with open(path, "rb") as f:
        data = f.read()
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def scan_texts(root):
    texts = {}
    for rel in ["README.md"] + [f"docs/{n}" for n in sorted(os.listdir(os.path.join(root, "docs")))] + list(SOURCE_FILES):
        texts[rel] = read_text(os.path.join(root, rel))
    for top in SOURCE_DIRS:
        for d, dirs, files in os.walk(os.path.join(root, top)):
            dirs[:] = [x for x in dirs if not x.startswith(".") and x != "__pycache__"]
            for name in files:
                rel = os.path.relpath(os.path.join(d, name), root).replace(os.sep, "/")
                if rel.startswith(EXCLUDED) and rel not in EXCLUDED_KEEP:
                    continue
                if name.endswith(BINARY_SUFFIXES):
                    continue
                text = read_text(os.path.join(root, rel))
                if text is not None:
                    texts[rel] = text
    return {k: v for k, v in texts.items() if v is not None}


def main():
    global ROOT
    ROOT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
    ROOT = os.path.abspath(ROOT)
    if not os.path.isdir(os.path.join(ROOT, "docs")):
        print(f"docs: no docs/ folder under {ROOT}: wrong root?")
        return 1
    readme = read_lines(os.path.join(ROOT, "README.md"))
    docs = {"README.md": readme}
    for name in sorted(os.listdir(os.path.join(ROOT, "docs"))):
        if name.endswith(".md"):
            docs[f"docs/{name}"] = read_lines(os.path.join(ROOT, "docs", name))
    texts = scan_texts(ROOT)
    if len(texts) < 100:
        print(f"docs: only {len(texts)} text files under {ROOT}: wrong root?")
        return 1
    bad = readme_problems(readme) + link_problems(docs) + issue_problems(texts)
    if bad:
        print("documentation problems (tests/layers/docs_test.py explains the rules):")
        print("\n".join(bad))
        return 1

    # Each check must catch a violation injected into a copy of what it read.
    def caught(name, problems):
        if not problems:
            print(f"docs: the check missed an injected violation: {name}")
            return False
        return True

    cases = [
        ("a README of 301 lines", readme_problems(readme + [""] * (MAX_README_LINES + 1 - len(readme)))),
        ("the commands moved down", readme_problems(readme[:1] + ["", "Some text."] * 3 + readme[1:])),
        ("a command's comment changed", readme_problems([l.replace("the whole test suite", "the suite") for l in readme])),
        ("a link to a missing file", link_problems({**docs, "docs/method.md": docs["docs/method.md"] + ["[x](no-such-file.md)"]})),
        ("a link to a missing anchor", link_problems({**docs, "README.md": readme + ["[x](docs/method.md#no-such-heading)"]})),
        ("a link to a missing anchor in the same file", link_problems({**docs, "docs/benchmarks.md": docs["docs/benchmarks.md"] + ["[x](#nowhere)"]})),
        ("a '#' number in a comment", issue_problems({"engine/denoise/denoise.hpp": texts["engine/denoise/denoise.hpp"] + "// as #" + "12 asks\n"})),
        ("an issue number in a script", issue_problems({"scripts/bench": "# the target of iss" + "ue 9\n"})),
        ("who measured when in docs", issue_problems({"docs/benchmarks.md": "measured on this " + "VM\n"})),
    ]
    # ... and must not flag what is fine: a valid link and anchor, a hex colour, a heading.
    fine = link_problems({**docs, "README.md": readme + ["[m](docs/method.md)", "[c](#qlift)"]}) + \
        issue_problems({"bench/x.py": "color = '#1f77b4'  # a colour\n## 3 levels\n&#160;\n"})
    if fine:
        print("docs: the check flagged what is fine:\n" + "\n".join(fine))
        return 1
    if not all(caught(name, problems) for name, problems in cases):
        return 1
    print(f"docs: README {len(readme)} lines, {len(docs)} markdown files' links resolve, "
          f"{len(texts)} files free of issue references; {len(cases)} injected violations caught")
    return 0


if __name__ == "__main__":
    sys.exit(main())
