"""Import structure of the rig package: the simulator behind one door, no import circles.

The contract itself ("production rig code does not import rig.sim") is import-linter's,
run by tests/test_architecture.py; these check that it covers every production module
(a new module cannot slip past it) and that no rig modules import each other in a circle.
"""

import tomllib
from pathlib import Path

import grimp

PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"
#: the simulator and its entry point: the modules the contract leaves out
SIMULATION = ("rig.sim", "rig.simulate", "rig.simulate_display")  # the simulated benches
CONTRACT = "production rig code does not import rig.sim"


def _graph():
    return grimp.build_graph("rig", include_external_packages=False)


def _contract() -> dict:
    contracts = tomllib.loads(PYPROJECT.read_text())["tool"]["importlinter"]["contracts"]
    return next(c for c in contracts if c["name"] == CONTRACT)


def test_the_sim_contract_covers_every_production_rig_module():
    covered = _contract()["source_modules"]
    modules = {m for m in _graph().modules if m != "rig"}
    production = {m for m in modules
                  if not any(m == s or m.startswith(s + ".") for s in SIMULATION)}
    uncovered = {m for m in production
                 if not any(m == c or m.startswith(c + ".") for c in covered)}
    assert not uncovered, f"rig modules outside the contract's source_modules: {sorted(uncovered)}"


def _cycle(graph) -> list[str]:
    """One import circle among the modules of ``graph`` (empty if none); depth-first."""
    colour, stack = {}, []

    def visit(m):
        colour[m] = "grey"
        stack.append(m)
        for n in sorted(graph.find_modules_directly_imported_by(m)):
            if colour.get(n) == "grey":
                return stack[stack.index(n):] + [n]
            if n not in colour and (found := visit(n)):
                return found
        colour[m] = "black"
        stack.pop()
        return []

    for m in sorted(graph.modules):
        if m not in colour and (found := visit(m)):
            return found
    return []


def test_no_import_circles_inside_rig():
    assert _cycle(_graph()) == []
