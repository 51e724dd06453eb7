"""Subcommands of the ``flexjoint`` CLI, one module each."""
