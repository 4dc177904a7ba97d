#!/usr/bin/env python3
"""Build the single-header edition of camo.

Starts from include/camo/camo.hpp and recursively pastes every project include -- an
`#include "x.hpp"` (or `#include <camo/x.hpp>`) that resolves to a file inside include/camo --
exactly once (detail/macro_unscope.hpp once at the very end), leaving a `// #include "x.hpp" (amalgamated)` comment where each include was.
System includes (`#include <vector>`) are kept as they are. The result is written to
single_include/camo/camo.hpp (or --output FILE). The output depends only on the headers, so the
same input always gives byte-identical output.

Python 3 standard library only.
"""

from __future__ import print_function

import argparse
import io
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
INCLUDE_DIR = os.path.join(ROOT, "include")
CAMO_DIR = os.path.join(INCLUDE_DIR, "camo")
UMBRELLA = os.path.join(CAMO_DIR, "camo.hpp")
DEFAULT_OUTPUT = os.path.join("single_include", "camo", "camo.hpp")

INCLUDE_RE = re.compile(r'^\s*#\s*include\s*([<"])([^">]+)[">]')
CONDITIONAL_OPEN_RE = re.compile(r"^\s*#\s*if(n?def)?\b")
CONDITIONAL_CLOSE_RE = re.compile(r"^\s*#\s*endif\b")
PRAGMA_ONCE_RE = re.compile(r"^\s*#\s*pragma\s+once\b")
VERSION_RE = re.compile(r"^\s*#\s*define\s+CAMO_VERSION_(MAJOR|MINOR|PATCH)\s+(\d+)", re.M)


class AmalgamationError(Exception):
    pass


def rel(path):
    """Path relative to the repository root, with forward slashes (stable across systems)."""
    return os.path.relpath(path, ROOT).replace(os.sep, "/")


def read_text(path):
    with io.open(path, "r", encoding="utf-8", newline=None) as f:  # newline=None: \r\n -> \n
        return f.read()


def resolve(kind, name, including_dir):
    """The absolute path of a project include, or None for a system include."""
    candidates = []
    if kind == '"':
        candidates.append(os.path.join(including_dir, name))
        candidates.append(os.path.join(CAMO_DIR, name))
    if name.startswith("camo/"):
        candidates.append(os.path.join(INCLUDE_DIR, name))
    camo_real = os.path.realpath(CAMO_DIR)
    for candidate in candidates:
        real = os.path.realpath(candidate)
        inside = real == camo_real or real.startswith(camo_real + os.sep)
        if inside and os.path.isfile(real):
            return real
    if kind == '"':
        raise AmalgamationError(
            '#include "{0}" (in {1}) does not resolve to a file inside include/camo'.format(
                name, rel(including_dir)))
    if name.startswith("camo/"):
        raise AmalgamationError("#include <{0}> does not resolve to a file inside include/camo"
                                .format(name))
    return None


def has_include_guard(lines):
    """True when the first directives are `#ifndef X` / `#define X` (the classic guard)."""
    directives = [l.strip() for l in lines if l.strip().startswith("#")]
    if len(directives) < 2:
        return False
    m1 = re.match(r"#\s*ifndef\s+(\w+)", directives[0])
    m2 = re.match(r"#\s*define\s+(\w+)", directives[1])
    return bool(m1 and m2 and m1.group(1) == m2.group(1))


class Amalgamator(object):
    def __init__(self):
        self.done = set()  # real paths already pasted
        self.stack = []    # for cycle diagnostics
        self.unscope = None  # detail/macro_unscope.hpp, pasted once at the end

    def expand(self, path, is_root):
        self.done.add(path)
        self.stack.append(path)
        lines = read_text(path).split("\n")
        if lines and lines[-1] == "":
            lines.pop()
        # Project includes inside #if blocks (other than the include guard) would be pasted
        # unconditionally only once, which is wrong if the first one is compiled out: refuse.
        allowed_depth = 1 if has_include_guard(lines) else 0
        depth = 0
        out = []
        for number, line in enumerate(lines, 1):
            if CONDITIONAL_OPEN_RE.match(line):
                depth += 1
            elif CONDITIONAL_CLOSE_RE.match(line):
                depth -= 1
            if not is_root and PRAGMA_ONCE_RE.match(line):
                continue
            m = INCLUDE_RE.match(line)
            if not m:
                out.append(line)
                continue
            kind, name = m.group(1), m.group(2).strip()
            target = resolve(kind, name, os.path.dirname(path))
            if target is None:  # system include: keep
                out.append(line)
                continue
            if depth > allowed_depth:
                raise AmalgamationError(
                    "{0}:{1}: project include inside a conditional block is not supported: {2}"
                    .format(rel(path), number, line.strip()))
            spelled = '"{0}"'.format(name) if kind == '"' else "<{0}>".format(name)
            out.append("// #include {0} (amalgamated)".format(spelled))
            if target in self.stack:
                continue  # a cycle: the include guard would make this a no-op anyway
            # the internal macros: each header defines them for its body (detail/macro_scope.hpp)
            # and undefines them after it (macro_unscope.hpp). In one file they are defined once,
            # at the first scope, and undefined once, at the very end.
            if os.path.basename(target) == "macro_unscope.hpp":
                self.unscope = target
                continue
            if target not in self.done:
                out.extend(self.expand(target, False))
        self.stack.pop()
        return out


def version():
    text = read_text(os.path.join(CAMO_DIR, "config.hpp"))
    parts = dict(VERSION_RE.findall(text))
    try:
        return "{0}.{1}.{2}".format(parts["MAJOR"], parts["MINOR"], parts["PATCH"])
    except KeyError:
        return "unknown"


def generate():
    if not os.path.isfile(UMBRELLA):
        raise AmalgamationError("umbrella header not found: " + rel(UMBRELLA))
    amalgamator = Amalgamator()
    body = amalgamator.expand(os.path.realpath(UMBRELLA), True)
    if amalgamator.unscope:
        body += [""] + amalgamator.expand(amalgamator.unscope, False)
    banner = [
        "// camo single-header edition, version {0}.".format(version()),
        "// GENERATED FILE -- DO NOT EDIT. It is generated from include/camo by tools/amalgamate.py;",
        "// edit the headers under include/camo and run `python3 tools/amalgamate.py` instead.",
        "",
    ]
    return "\n".join(banner + body) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="amalgamate.py",
        description="Generate the single header single_include/camo/camo.hpp from include/camo "
                    "(starting at include/camo/camo.hpp; each project include pasted once).")
    parser.add_argument("--output", metavar="FILE", default=None,
                        help="where to write the single header (default: {0}, relative to the "
                             "repository root)".format(DEFAULT_OUTPUT.replace(os.sep, "/")))
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if the output file is missing or differs "
                             "from what would be generated (stale)")
    args = parser.parse_args(argv)

    output = args.output if args.output is not None else os.path.join(ROOT, DEFAULT_OUTPUT)
    try:
        text = generate()
    except AmalgamationError as e:
        print("amalgamate.py: error: {0}".format(e), file=sys.stderr)
        return 2

    data = text.encode("utf-8")
    if args.check:
        try:
            with open(output, "rb") as f:
                current = f.read()
        except IOError:
            current = None
        if current != data:
            state = "is missing" if current is None else "is stale (differs from include/camo)"
            print("amalgamate.py: {0} {1}; regenerate it with `python3 tools/amalgamate.py`"
                  .format(output, state), file=sys.stderr)
            return 1
        print("amalgamate.py: {0} is up to date".format(output))
        return 0

    directory = os.path.dirname(os.path.abspath(output))
    if not os.path.isdir(directory):
        os.makedirs(directory)
    try:
        with open(output, "rb") as f:
            unchanged = f.read() == data
    except IOError:
        unchanged = False
    if not unchanged:  # leave the timestamp alone when nothing changed
        with open(output, "wb") as f:
            f.write(data)
    print("amalgamate.py: wrote {0} ({1} lines){2}".format(
        output, text.count("\n"), "" if not unchanged else ", unchanged"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
