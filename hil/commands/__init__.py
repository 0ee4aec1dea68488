"""Subcommands of ``hil``; each module has ``register(subparsers)``."""
