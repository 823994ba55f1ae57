"""Import circles between our modules: ``python -m tools.import_cycles`` (exit 1 if any).

Builds the module import graph with grimp (import-linter's engine: imports anywhere in a
module, including inside functions, count) and reports every strongly connected
component of more than one module, i.e. every circle, with one chain through it.
"""

from __future__ import annotations

import sys

import grimp

PACKAGES = ("app", "cad", "spectral", "rig", "bench")


def import_graph(packages=PACKAGES) -> dict[str, set[str]]:
    graph = grimp.build_graph(*packages)
    mods = sorted(m for m in graph.modules if m.split(".")[0] in packages)
    return {m: {t for t in graph.find_modules_directly_imported_by(m) if t in set(mods)} for m in mods}


def circles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index, low, on_stack, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in edges:
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        m = stack.pop()
                        on_stack.discard(m)
                        comp.append(m)
                        if m == node:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
            elif child not in index:
                index[child] = low[child] = counter[0]
                counter[0] += 1
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(edges[child]))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return out


def main() -> int:
    found = circles(import_graph())
    for comp in found:
        print("circle:", " <-> ".join(comp))
    print(f"{len(found)} import circles among {', '.join(PACKAGES)}")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
