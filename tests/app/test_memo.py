"""The pipeline's memo (app.core.memo)."""

from __future__ import annotations

from app.core.memo import Memo


def test_clear_keeps_the_kinds_asked_for():
    memo, calls = Memo(), []
    for kind in ("G", "floor_mesh"):
        memo.get(kind, 1, lambda k=kind: calls.append(k) or k)
    memo.clear(keep=("floor_mesh",))
    assert memo.get("floor_mesh", 1, lambda: calls.append("again")) == "floor_mesh"
    assert memo.get("G", 1, lambda: calls.append("G") or "G2") == "G2"
    assert calls == ["G", "floor_mesh", "G"]
    memo.clear()
    assert memo.get("floor_mesh", 1, lambda: "new") == "new"
