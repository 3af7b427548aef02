#!/usr/bin/env python3
"""Import circles between the modules of the workspace's crates (docs/DESIGN.md §1).

A module A "uses" B when A's non-test code names a `crate::B…` or `super::…` path that
resolves to module B. Prints every strongly connected group of two or more modules and
exits 1 if there is one; `.ci/run` runs it.

    scripts/import-circles.py            # all crates under crates/
"""
import os
import re
import sys


def modules(root):
    mods = {}
    for dp, _, fn in os.walk(root):
        for f in fn:
            if not f.endswith(".rs"):
                continue
            p = os.path.join(dp, f)
            parts = os.path.relpath(p, root)[:-3].split("/")
            if parts[-1] in ("mod", "lib", "main"):
                parts = parts[:-1]
            with open(p, encoding="utf-8") as fh:
                mods["::".join(parts)] = fh.read()
    return mods


def edges(mods):
    out = {m: set() for m in mods}
    for m, src in mods.items():
        src = src.split("#[cfg(test)]")[0]
        for u in re.findall(r"crate::([A-Za-z_0-9:]+)", src):
            segs = u.split("::")
            for k in range(len(segs), 0, -1):
                t = "::".join(segs[:k])
                if t in mods:
                    if t != m:
                        out[m].add(t)
                    break
        parent = "::".join(m.split("::")[:-1]) if m else None
        for u in re.findall(r"super::([A-Za-z_0-9]+)", src):
            t = (parent + "::" + u) if parent else u
            t = t if t in mods else parent
            if t is not None and t in mods and t != m:
                out[m].add(t)
    return out


def circles(g):
    index, low, stack, on, res, c = {}, {}, [], set(), [], [0]
    sys.setrecursionlimit(100000)

    def visit(v):
        index[v] = low[v] = c[0]
        c[0] += 1
        stack.append(v)
        on.add(v)
        for w in g[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                res.append(sorted(comp))

    for v in g:
        if v not in index:
            visit(v)
    return res


def main():
    top = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "crates")
    found = 0
    for crate in sorted(os.listdir(top)):
        src = os.path.join(top, crate, "src")
        if not os.path.isdir(src):
            continue
        for comp in circles(edges(modules(src))):
            print(f"{crate}: import circle {' <-> '.join(comp)}")
            found += 1
    if found:
        sys.exit(1)
    print("no import circles")


if __name__ == "__main__":
    main()
