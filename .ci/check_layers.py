#!/usr/bin/env python3
"""The layering check of rigcal's library (run by .ci/run).

Reads the layer table of docs/architecture.md (the rows between `<!-- layers:begin -->` and
`<!-- layers:end -->`: a first cell `L<n> ...`, a second cell listing the modules of that layer in backticks), so
the page and the check cannot drift. Then scans every src/**/*.rs (except src/lib.rs, the root) for references
to other top-level modules of the crate:

- `crate::MODULE...` anywhere in code (use declarations, paths in expressions, types, `pub(in crate::...)`);
- `use crate::{a::..., b, ...}` groups (each item's first name);
- `super::` chains that climb out of the file's top-level module to the crate root (`super::MODULE`).

Comments and string literals are ignored (an intra-doc link is no dependency); so is `$crate::` in macro bodies
(the dependency is the expansion site's). A module may import itself and strictly lower layers; an import of a
module of the same layer (detect -> synth) or of a higher one is a violation, reported as
`FILE:LINE: MODULE (Ln) imports OTHER (Lm): same layer|upward import`. A top-level module that is not in the
table, or a module of the table that does not exist, is an error too.

Consumer crates of the workspace (CONSUMERS: `pose/`) may use only rigcal's public modules listed on the same
page between `<!-- consumer-api:begin -->` and `<!-- consumer-api:end -->`: a `rigcal::MODULE` (or an item of a
`use rigcal::{...}` group) in their src/ naming another module of the table is reported as
`pose/src/FILE:LINE: pose uses rigcal::MODULE, not in the consumer API`. Exit status 1 on any violation or error.

Usage: check_layers.py [--root DIR]    check DIR (default: the repository holding this script)
       check_layers.py --self-test     check the checker: synthetic cases, and an import planted in a copy of the
                                       real tree must be reported
Python 3 standard library only.
"""

import os
import re
import shutil
import subprocess
import sys
import tempfile

BEGIN, END = "<!-- layers:begin -->", "<!-- layers:end -->"
# The rigcal modules a consumer crate may use: the backticked names between these markers of the same page.
API_BEGIN, API_END = "<!-- consumer-api:begin -->", "<!-- consumer-api:end -->"
# Consumer crates of the workspace: their src/ may name only those modules of rigcal.
CONSUMERS = ("pose",)


class Level(tuple):
    """A layer: its number and an optional sub-level letter (L1 < L1a < L1b < L2), printed as in the table."""

    def __new__(cls, number, letter=""):
        return super().__new__(cls, (number, letter))

    def __str__(self):
        return f"{self[0]}{self[1]}"


def read_layers(doc_path):
    """{module: layer} from the table of the architecture page."""
    with open(doc_path, encoding="utf-8") as f:
        text = f.read()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{doc_path}: no layer table (markers {BEGIN} ... {END})")
    table = text[text.index(BEGIN) + len(BEGIN) : text.index(END)]
    layers = {}
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 2:
            continue
        m = re.match(r"\**L(\d+)([a-z]?)\b", cells[0])
        if not m:
            continue
        level = Level(int(m.group(1)), m.group(2))
        for module in re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)`", cells[1]):
            if module in layers:
                raise SystemExit(f"{doc_path}: module `{module}` is in two layers")
            layers[module] = level
    if not layers:
        raise SystemExit(f"{doc_path}: the layer table has no rows")
    return layers


def read_consumer_api(doc_path):
    """The set of rigcal modules a consumer crate may use, or None when the page has no such list."""
    with open(doc_path, encoding="utf-8") as f:
        text = f.read()
    if API_BEGIN not in text or API_END not in text:
        return None
    block = text[text.index(API_BEGIN) + len(API_BEGIN) : text.index(API_END)]
    return set(re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)`", block))


RIGCAL_RE = re.compile(r"(?<![\w$:])rigcal\s*::\s*(\{|[A-Za-z_][A-Za-z0-9_]*|\*)")


def check_consumers(root, layers):
    """Violations of the consumer crates (CONSUMERS, when present): a `rigcal::MODULE` outside the public API list."""
    problems = []
    doc = os.path.join(root, "docs", "architecture.md")
    present = [c for c in CONSUMERS if os.path.isdir(os.path.join(root, c, "src"))]
    if not present:
        return problems
    allowed = read_consumer_api(doc)
    if allowed is None:
        return [f"docs/architecture.md: no consumer API list ({API_BEGIN} ... {API_END})"]
    for module in sorted(allowed - set(layers)):
        problems.append(f"docs/architecture.md: the consumer API lists `{module}`, which is not a module of the layer table")
    for crate in present:
        src = os.path.join(root, crate, "src")
        for dirpath, _, files in os.walk(src):
            for name in sorted(files):
                if not name.endswith(".rs"):
                    continue
                path = os.path.join(dirpath, name)
                rel = os.path.relpath(path, root).replace(os.sep, "/")
                with open(path, encoding="utf-8") as f:
                    code = strip_code(f.read())
                for m in RIGCAL_RE.finditer(code):
                    head = m.group(1)
                    names = group_heads(code, m.start(1)) if head == "{" else [head]
                    line = code.count("\n", 0, m.start()) + 1
                    for other in names:
                        if other == "*":
                            problems.append(f"{rel}:{line}: {crate} glob-imports rigcal")
                        elif other in layers and other not in allowed:
                            problems.append(f"{rel}:{line}: {crate} uses rigcal::{other}, not in the consumer API")
    return problems


def strip_code(src):
    """The source with comments, strings and char literals blanked (newlines kept, so offsets and lines hold)."""
    out = list(src)
    n, i = len(src), 0

    def blank(a, b):
        for k in range(a, min(b, n)):
            if out[k] != "\n":
                out[k] = " "

    while i < n:
        c = src[i]
        if src.startswith("//", i):
            j = src.find("\n", i)
            j = n if j < 0 else j
            blank(i, j)
            i = j
        elif src.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if src.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif src.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            blank(i, j)
            i = j
        elif c == "r" and (i == 0 or not (src[i - 1].isalnum() or src[i - 1] == "_")) and re.match(r'r#*"', src[i:]):
            hashes = re.match(r'r(#*)"', src[i:]).group(1)
            close = '"' + hashes
            j = src.find(close, i + len(hashes) + 2)
            j = n if j < 0 else j + len(close)
            blank(i, j)
            i = j
        elif c == '"':
            j = i + 1
            while j < n and src[j] != '"':
                j += 2 if src[j] == "\\" else 1
            blank(i, j + 1)
            i = j + 1
        elif c == "'":
            # A char literal ('x', '\n', '\u{..}') or a lifetime ('a, left alone).
            if i + 1 < n and src[i + 1] == "\\":
                j = src.find("'", i + 2)
                j = n if j < 0 else j
                blank(i, j + 1)
                i = j + 1
            elif i + 2 < n and src[i + 2] == "'":
                blank(i, i + 3)
                i += 3
            else:
                i += 1
        else:
            i += 1
    return "".join(out)


def file_module_path(rel):
    """src-relative file path -> module path: calib/rig.rs -> [calib, rig], calib/mod.rs -> [calib]."""
    parts = rel[:-3].split("/")
    if parts[-1] == "mod":
        parts = parts[:-1]
    return parts


def group_heads(code, open_pos):
    """The first name of each item of the `{...}` group opening at open_pos."""
    heads, depth, j, item = [], 0, open_pos, ""
    while j < len(code):
        ch = code[j]
        if ch == "{":
            depth += 1
            if depth == 1:
                j += 1
                continue
        elif ch == "}":
            depth -= 1
            if depth == 0:
                break
        if depth == 1 and ch == ",":
            heads.append(item)
            item = ""
        elif depth >= 1:
            item += ch
        j += 1
    heads.append(item)
    names = []
    for h in heads:
        m = re.match(r"\s*([A-Za-z_][A-Za-z0-9_]*|\*)", h)
        if m and m.group(1) != "self":
            names.append(m.group(1))
    return names


CRATE_RE = re.compile(r"(?<![\w$])crate\s*::\s*(\{|[A-Za-z_][A-Za-z0-9_]*|\*)")
SUPER_RE = re.compile(r"(?<![\w:$])((?:super\s*::\s*)+)(\{|[A-Za-z_][A-Za-z0-9_]*|\*)")
INLINE_MOD_RE = re.compile(r"\bmod\s+([A-Za-z_][A-Za-z0-9_]*)\s*\{")


def imports_of(code):
    """(offset, [top-level modules]) for every reference to the crate root's modules in stripped code."""
    found = []
    for m in CRATE_RE.finditer(code):
        head = m.group(1)
        names = group_heads(code, m.start(1)) if head == "{" else [head]
        found.append((m.start(), names))
    # super:: chains: how deep is the code at each match (the file's module path plus inline `mod x { }`)?
    opens = {m.end() - 1 for m in INLINE_MOD_RE.finditer(code)}
    supers = list(SUPER_RE.finditer(code))
    depth_at, stack, k = {}, [], 0
    for pos, ch in enumerate(code):
        while k < len(supers) and supers[k].start() == pos:
            depth_at[pos] = sum(1 for is_mod in stack if is_mod)
            k += 1
        if ch == "{":
            stack.append(pos in opens)
        elif ch == "}" and stack:
            stack.pop()
    return found, [(m.start(), m.group(1).count("super"), m, depth_at.get(m.start(), 0)) for m in supers]


def check(root):
    """The violations and errors of the tree at root, as printable lines."""
    layers = read_layers(os.path.join(root, "docs", "architecture.md"))
    src = os.path.join(root, "src")
    problems = []
    top_modules = set()
    for entry in os.listdir(src):
        if entry.endswith(".rs") and entry not in ("lib.rs", "main.rs"):
            top_modules.add(entry[:-3])
        elif os.path.isdir(os.path.join(src, entry)):
            top_modules.add(entry)
    for module in sorted(top_modules - set(layers)):
        problems.append(f"src/{module}: module `{module}` is not in the layer table of docs/architecture.md")
    for module in sorted(set(layers) - top_modules):
        problems.append(f"docs/architecture.md: the layer table lists `{module}`, but src/ has no such module")

    for dirpath, _, files in os.walk(src):
        for name in sorted(files):
            if not name.endswith(".rs"):
                continue
            rel = os.path.relpath(os.path.join(dirpath, name), src).replace(os.sep, "/")
            if rel in ("lib.rs", "main.rs"):
                continue
            path = file_module_path(rel)
            me = path[0]
            if me not in layers:
                continue
            with open(os.path.join(dirpath, name), encoding="utf-8") as f:
                code = strip_code(f.read())
            crate_refs, super_refs = imports_of(code)
            refs = list(crate_refs)
            for pos, ups, m, inline_depth in super_refs:
                depth = len(path) + inline_depth
                if ups > depth:
                    problems.append(f"src/{rel}:{code.count(chr(10), 0, pos) + 1}: `super::` climbs above the crate")
                elif ups == depth:
                    # Resolves to the crate root: the next name is a top-level module.
                    head = m.group(2)
                    refs.append((pos, group_heads(code, m.start(2)) if head == "{" else [head]))
            for pos, names in refs:
                line = code.count("\n", 0, pos) + 1
                for other in names:
                    if other == me:
                        continue
                    if other == "*":
                        problems.append(f"src/{rel}:{line}: {me} (L{layers[me]}) glob-imports the crate root")
                        continue
                    if other not in layers:
                        if other in top_modules:
                            continue  # reported above as missing from the table
                        # Items of the root itself (`crate::Error`, `crate::Result` re-exported by lib.rs).
                        continue
                    if layers[other] > layers[me]:
                        kind = "upward import"
                    elif layers[other] == layers[me]:
                        kind = "same layer"
                    else:
                        continue
                    problems.append(
                        f"src/{rel}:{line}: {me} (L{layers[me]}) imports {other} (L{layers[other]}): {kind}"
                    )
    problems.extend(check_consumers(root, layers))
    return problems


def self_test():
    """The checker on synthetic cases, then on a copy of the real tree with a planted upward import."""
    failures = []
    table = (
        "# page\n\n" + BEGIN + "\n| Layer | Modules |\n|---|---|\n| L0 | `base` |\n| L1 | `alpha`, `beta` |\n"
        "| L2 | `top` |\n" + END + "\n"
    )
    files = {
        "base.rs": "pub fn f() {}\n",
        # Allowed: lower layer, itself, root items, comments and strings naming higher modules, $crate.
        "alpha/mod.rs": (
            "//! See [`crate::top`].\nuse crate::base::f;\nuse crate::alpha::x;\nuse crate::Error;\n"
            'const S: &str = "crate::top::y";\n/* crate::beta */\nmacro_rules! m { () => { $crate::top::z } }\n'
            "pub mod x;\n#[cfg(test)]\nmod tests {\n    use super::*;\n    use super::super::base;\n}\n"
        ),
        "alpha/x.rs": "use super::super::base::f;\nuse super::*;\nfn g<'a>(c: char) -> bool { c == '{' }\n",
        # Violations: same layer (line 1), upward in a group over two lines (line 3), super escape (line 5).
        "beta.rs": (
            "use crate::alpha::x;\nuse crate::{\n    base::f,\n    top::T,\n};\nuse super::top::U;\n"
            "fn h() { let _ = crate::top::V; }\n"
        ),
        "top.rs": "use crate::{alpha, beta::{self as b}};\n",
        "extra.rs": "",
    }
    expected = [
        "src/extra: module `extra` is not in the layer table of docs/architecture.md",
        "src/beta.rs:1: beta (L1) imports alpha (L1): same layer",
        "src/beta.rs:2: beta (L1) imports top (L2): upward import",
        "src/beta.rs:6: beta (L1) imports top (L2): upward import",
        "src/beta.rs:7: beta (L1) imports top (L2): upward import",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        os.makedirs(os.path.join(tmp, "docs"))
        with open(os.path.join(tmp, "docs", "architecture.md"), "w") as f:
            f.write(table)
        for rel, text in files.items():
            p = os.path.join(tmp, "src", rel)
            os.makedirs(os.path.dirname(p), exist_ok=True)
            with open(p, "w") as f:
                f.write(text)
        got = check(tmp)
        if sorted(got) != sorted(expected):
            failures.append("synthetic tree: expected\n  " + "\n  ".join(expected) + "\ngot\n  " + "\n  ".join(got))
        else:
            print("self-test: synthetic tree: the 4 planted violations and the unlisted module reported, nothing else")

    # The real tree, copied, with one upward import planted in the lowest module of the table's first row.
    real = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    layers = read_layers(os.path.join(real, "docs", "architecture.md"))
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copytree(os.path.join(real, "src"), os.path.join(tmp, "src"))
        shutil.copytree(os.path.join(real, "docs"), os.path.join(tmp, "docs"))
        before = set(check(tmp))
        low = min(layers, key=lambda m: (layers[m], m != "error"))
        high = max(layers, key=lambda m: layers[m])
        target = os.path.join(tmp, "src", low + ".rs")
        if not os.path.exists(target):
            target = os.path.join(tmp, "src", low, "mod.rs")
        with open(target, encoding="utf-8") as f:
            lines = f.read().split("\n")
        # After the inner doc comments, so the module stays valid Rust.
        at = next(i for i, l in enumerate(lines) if not l.startswith("//!"))
        lines.insert(at, f"use crate::{high}::*;")
        with open(target, "w", encoding="utf-8") as f:
            f.write("\n".join(lines))
        after = set(check(tmp))
        rel = os.path.relpath(target, tmp).replace(os.sep, "/")
        want = f"{rel}:{at + 1}: {low} (L{layers[low]}) imports {high} (L{layers[high]}): upward import"
        if after - before != {want}:
            failures.append(f"real tree: planted `use crate::{high}::*;` in {rel}: expected {want!r}, got {after - before}")
        else:
            print(f"self-test: real tree: the import planted in {rel} is reported: {want}")
    # A consumer crate naming a rigcal module outside the consumer API list.
    with tempfile.TemporaryDirectory() as tmp:
        os.makedirs(os.path.join(tmp, "docs"))
        os.makedirs(os.path.join(tmp, "src"))
        os.makedirs(os.path.join(tmp, CONSUMERS[0], "src"))
        with open(os.path.join(tmp, "docs", "architecture.md"), "w") as f:
            f.write(table + API_BEGIN + "\n`base`, `alpha`\n" + API_END + "\n")
        for rel, text in files.items():
            if rel.startswith("beta") or rel == "extra.rs":
                continue
            p = os.path.join(tmp, "src", rel)
            os.makedirs(os.path.dirname(p), exist_ok=True)
            with open(p, "w") as f:
                f.write(text if rel != "top.rs" else "use crate::alpha;\n")
        with open(os.path.join(tmp, "src", "beta.rs"), "w") as f:
            f.write("")
        with open(os.path.join(tmp, CONSUMERS[0], "src", "lib.rs"), "w") as f:
            f.write('//! rigcal::top in a comment\nuse rigcal::base::f;\nuse rigcal::{alpha, top::T};\nconst S: &str = "rigcal::beta";\n')
        got = check(tmp)
        want = [f"{CONSUMERS[0]}/src/lib.rs:3: {CONSUMERS[0]} uses rigcal::top, not in the consumer API"]
        if got != want:
            failures.append(f"consumer crate: expected {want}, got {got}")
        else:
            print("self-test: consumer crate: the module outside the consumer API is reported, nothing else")
    # The script run as CI runs it must exit non-zero on a violation.
    with tempfile.TemporaryDirectory() as tmp:
        os.makedirs(os.path.join(tmp, "docs"))
        os.makedirs(os.path.join(tmp, "src"))
        with open(os.path.join(tmp, "docs", "architecture.md"), "w") as f:
            f.write(table.replace("`alpha`, `beta`", "`alpha`").replace("| L0 | `base` |\n", ""))
        for rel, text in (("alpha.rs", "use crate::top::T;\n"), ("top.rs", "")):
            with open(os.path.join(tmp, "src", rel), "w") as f:
                f.write(text)
        r = subprocess.run([sys.executable, os.path.abspath(__file__), "--root", tmp], capture_output=True, text=True)
        if r.returncode != 1 or "src/alpha.rs:1: alpha (L1) imports top (L2): upward import" not in r.stdout:
            failures.append(f"exit status: expected 1 and the violation, got {r.returncode}: {r.stdout}{r.stderr}")
        else:
            print("self-test: exit status 1 on a violation")
    for f in failures:
        print("SELF-TEST FAILED: " + f)
    return 1 if failures else 0


def main(argv):
    if argv[1:] == ["--self-test"]:
        return self_test()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if len(argv) == 3 and argv[1] == "--root":
        root = argv[2]
    elif len(argv) != 1:
        print(__doc__)
        return 2
    problems = check(root)
    for p in problems:
        print(p)
    if problems:
        print(f"layering: {len(problems)} violation(s) of the table in docs/architecture.md")
        return 1
    layers = read_layers(os.path.join(root, "docs", "architecture.md"))
    print(f"layering: src/ follows the table in docs/architecture.md ({len(layers)} modules)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
