"""Qt-free orchestration of the render pipeline (see DESIGN.md)."""
