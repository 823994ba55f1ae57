"""Qt-free evented application state."""
