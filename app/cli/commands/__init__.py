"""Subcommands of ``spectracad``: one module each, with ``register(subparsers)``."""
