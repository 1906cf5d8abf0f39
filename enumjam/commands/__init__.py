"""Subcommands of the `enumjam` CLI; each module has ``register(subparsers)`` and ``run(args)``."""
