#!/usr/bin/env python3
"""The module layering rule of docs/design.md, checked over every crate's src/ (CI runs it).

  python3 scripts/layering.py          # exit 1 and list the offences, if any

1. No module imports an item *defined* in one of its ancestors' files: a parent is a facade
   (`pub mod`, `pub use`), and a child may name what the facade re-exports, but never code
   that lives in the facade itself. Tests (`#[cfg(test)] mod ...`) are not looked at.
2. No two modules import each other.

Paths are read from `use` items and from every `crate::`/`super::`/`self::` path in the
code, with comments and string literals removed. A regex reading, not a parser: good enough
for this code base's style (rustfmt's), and it fails loudly (an offence), never silently.
"""
import collections
import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def modules():
    """(crate, seg, ...) -> file, for every module file under crates/*/src."""
    mods = {}
    for crate in sorted(os.listdir(os.path.join(ROOT, "crates"))):
        src = os.path.join(ROOT, "crates", crate, "src")
        if not os.path.isdir(src):
            continue
        for dirpath, _, files in os.walk(src):
            for f in files:
                if not f.endswith(".rs"):
                    continue
                rel = os.path.relpath(os.path.join(dirpath, f), src)[:-3].split(os.sep)
                if rel[0] == "bin":
                    continue
                if rel[-1] in ("mod", "lib", "main"):
                    rel = rel[:-1]
                mods[(crate.replace("-", "_"),) + tuple(rel)] = os.path.join(dirpath, f)
    return mods


def code(path):
    text = open(path, encoding="utf-8").read()
    text = re.sub(r"//[^\n]*", "", text)
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    text = re.sub(r"'(?:\\.|[^'\\])'", "' '", text)  # char literals, '"' among them
    text = re.sub(r'r#*"(?:.|\n)*?"#*', '""', text)
    text = re.sub(r'"(?:\\.|[^"\\])*"', '""', text)
    # Test modules, wherever they stand: from `#[cfg(test)] mod x {` to its matching brace.
    while tests := re.search(r"#\[cfg\(test\)\]\s*(pub\s+)?mod\s+\w+\s*\{", text):
        depth, end = 1, tests.end()
        while depth and end < len(text):
            depth += {"{": 1, "}": -1}.get(text[end], 0)
            end += 1
        text = text[: tests.start()] + text[end:]
    return text


def expand(use):
    """`a::{b, c::{d, e as f}}` -> ["a::b", "a::c::d", "a::c::e"]."""
    use = use.strip()
    m = re.match(r"^(.*?)::\{(.*)\}$", use, re.S)
    if not m:
        return [use.split(" as ")[0].strip()]
    prefix, inner = m.group(1), m.group(2)
    parts, depth, cur = [], 0, ""
    for ch in inner:
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        depth += (ch == "{") - (ch == "}")
        cur += ch
    parts.append(cur)
    out = []
    for p in map(str.strip, parts):
        if p == "self":
            out.append(prefix)
        elif p:
            out += [prefix + "::" + q for q in expand(p)]
    return out


def defines(path, name):
    pattern = r"\b(?:fn|struct|enum|union|const|static|type|trait|macro_rules!)\s+" + re.escape(name) + r"\b"
    return re.search(pattern, code(path)) is not None


def main():
    mods = modules()
    upward, edges = [], set()
    for here, path in sorted(mods.items()):
        text = code(path)
        paths = [p for m in re.finditer(r"\buse\s+([^;]+);", text) for p in expand(m.group(1))]
        paths += re.findall(r"\b((?:crate|super|self)(?:::\w+)+)(?![\w:]*::\{)", text)
        for p in paths:
            segs = [s for s in p.split("::") if s]
            if not segs or segs[0] not in ("crate", "super", "self"):
                continue  # another crate, or a name in scope
            base = (here[0],) if segs[0] == "crate" else here
            if segs[0] == "crate":
                segs = segs[1:]
            while segs and segs[0] in ("super", "self"):
                base = base[:-1] if segs[0] == "super" else base
                segs = segs[1:]
            target = base
            for s in segs:
                if target + (s,) not in mods:
                    break
                target += (s,)
            full = base + tuple(segs)
            if target == here or target[: len(here)] == here:
                continue  # itself, or downward
            if here[: len(target)] == target:
                name = full[len(target)] if len(full) > len(target) else "*"
                if name == "*" or defines(mods[target], name):
                    upward.append((here, target, p))
            else:
                edges.add((here, target))
    name = "::".join
    offences = [f"{name(h)} imports {p}, defined in its ancestor {name(t)}" for h, t, p in sorted(set(upward))]
    offences += [f"{name(a)} and {name(b)} import each other" for a, b in sorted(edges) if (b, a) in edges and a < b]
    for o in offences:
        print(o)
    if offences:
        print(f"layering: {len(offences)} offence(s); see docs/design.md", file=sys.stderr)
        return 1
    print(f"layering: {len(mods)} modules, no upward or mutual imports")
    return 0


if __name__ == "__main__":
    sys.exit(main())
