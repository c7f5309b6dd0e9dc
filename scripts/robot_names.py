#!/usr/bin/env python3
"""Counts the Rust identifiers under src/ and crates/*/src that name a robot (issue #12).

A robot is data (robots/*.toml and its URDF), so no type, function, module, variable or field
in the runtime and its crates may be named after one. Comments and string literals may name a
robot (a doc line may say what Bbot's numbers are; an error may quote a file), and so may tests
(`#[cfg(test)]` items, tests/, benches/, examples/): they are not the runtime.

Each tree listed in CLEAN must have none. The rest may not have more than their CEILING, which
only goes down as the remaining robot-specific code becomes data; the script fails when a count
rises above it (a new robot-named identifier); when it falls, the script says so, and the
ceiling is lowered to the new count so that it cannot rise again unnoticed.

    python3 scripts/robot_names.py           # check
    python3 scripts/robot_names.py --list    # every identifier, file and line
"""

import re
import sys
from pathlib import Path

ROBOT = re.compile(r"bbot|doggo", re.IGNORECASE)
IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

# Trees whose sources name no robot: the runtime and the crates.
CLEAN = [
    "src",
    "crates/core",
    "crates/drivers",
    "crates/log",
    "crates/pybind",
    "crates/robot",
    "crates/sim",
    "crates/sysid",
]
# What remains elsewhere, per tree: identifiers (counted once per occurrence). None since
# crates/sim's dedicated plants went: every tree is CLEAN.
CEILING = {}


def strip_literals(text):
    """`text` with comments, strings and char literals blanked (newlines kept for line numbers)."""
    out = []
    i, n = 0, len(text)

    def blank(segment):
        out.append("".join(c if c == "\n" else " " for c in segment))

    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            blank(text[i:j])
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            blank(text[i:j])
            i = j
        elif (raw := re.match(r'b?r(#*)"', text[i:])) and not _ident_before(text, i):
            hashes = raw.group(1)
            end = text.find('"' + hashes, i + raw.end())
            j = n if end < 0 else end + 1 + len(hashes)
            blank(text[i:j])
            i = j
        elif c == '"' or (c == "b" and text.startswith('b"', i) and not _ident_before(text, i)):
            j = i + (2 if c == "b" else 1)
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            blank(text[i : j + 1])
            i = j + 1
        elif c == "'" and (lit := re.match(r"'(\\.[^']*|[^\\'])'", text[i:])):
            blank(lit.group(0))
            i += lit.end()
        else:
            out.append(c)
            i += 1
    return "".join(out)


def _ident_before(text, i):
    return i > 0 and (text[i - 1].isalnum() or text[i - 1] == "_")


def strip_test_items(code):
    """`code` with every `#[cfg(test)]` item blanked (a module or function with its braces)."""
    out = list(code)
    for m in re.finditer(r"#\[cfg\(test\)\]", code):
        j = code.find("{", m.end())
        semi = code.find(";", m.end())
        if j < 0 or (0 <= semi < j):
            continue  # `#[cfg(test)] mod tests;`: the file itself is skipped below
        depth, k = 0, j
        while k < len(code):
            if code[k] == "{":
                depth += 1
            elif code[k] == "}":
                depth -= 1
                if depth == 0:
                    break
            k += 1
        for p in range(m.start(), min(k + 1, len(code))):
            if out[p] != "\n":
                out[p] = " "
    return "".join(out)


def test_module_files(root):
    """Files that are `#[cfg(test)] mod NAME;` modules of their parent."""
    found = set()
    for path in root.rglob("*.rs"):
        code = strip_literals(path.read_text(encoding="utf-8"))
        for m in re.finditer(r"#\[cfg\(test\)\]\s*(?:pub(?:\([a-z]+\))?\s+)?mod\s+(\w+)\s*;", code):
            name = m.group(1)
            base = path.parent if path.name in ("mod.rs", "lib.rs", "main.rs") else path.with_suffix("")
            found.update({base / f"{name}.rs", base / name / "mod.rs"})
    return found


def robot_identifiers(path):
    code = strip_test_items(strip_literals(path.read_text(encoding="utf-8")))
    for lineno, line in enumerate(code.splitlines(), 1):
        for m in IDENT.finditer(line):
            if ROBOT.search(m.group(0)):
                yield lineno, m.group(0)


def sources(tree):
    root = Path(tree) / "src" if tree.startswith("crates/") else Path(tree)
    skip = test_module_files(root)
    return sorted(p for p in root.rglob("*.rs") if p not in skip and "tests" not in p.parts)


def self_test():
    """The scanner on a sample: what it must count and what it must not."""
    sample = (
        '//! Bbot in a doc comment\n'
        'fn wheel_rate() -> &str { "bbot in a string" }\n'
        'const R: &str = r#"Doggo "quoted""#; let c = \'b\';\n'
        '/* nested /* doggo */ bbot */ struct BbotPlant;\n'
        'fn lifetimes<\'a>(x: &\'a u8) { let doggo_gain = 1; }\n'
        '#[cfg(test)]\nmod tests { fn bbot_case() { let b = "}"; } }\n'
        'fn after_tests_doggo() {}\n'
    )
    code = strip_test_items(strip_literals(sample))
    found = [(n, m.group(0)) for n, line in enumerate(code.splitlines(), 1)
             for m in IDENT.finditer(line) if ROBOT.search(m.group(0))]
    expected = [(4, "BbotPlant"), (5, "doggo_gain"), (8, "after_tests_doggo")]
    assert found == expected, f"scanner found {found}, expected {expected}"
    print("ok: the scanner counts code and skips comments, strings and test items")


def main():
    if "--self-test" in sys.argv[1:]:
        self_test()
        return 0
    listing = "--list" in sys.argv[1:]
    failures = []
    for tree in CLEAN + list(CEILING):
        hits = [(p, line, name) for p in sources(tree) for line, name in robot_identifiers(p)]
        if listing:
            for p, line, name in hits:
                print(f"{p}:{line}: {name}")
        allowed = CEILING.get(tree, 0)
        print(f"{tree}: {len(hits)} robot-named identifiers (ceiling {allowed})")
        if len(hits) > allowed:
            failures.append(f"{tree} has {len(hits)}, more than {allowed}: rename it for what it is")
            for p, line, name in hits[:20]:
                failures.append(f"  {p}:{line}: {name}")
        elif len(hits) < allowed:
            print(f"  {tree} is down to {len(hits)}: lower its CEILING in {__file__}")
    if failures:
        print("\n".join(failures), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
