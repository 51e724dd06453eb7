"""Exit statuses of the ``flexjoint`` command; ``flexjoint --help`` and the README list them.

Here rather than in :mod:`flexjoint.cli`, which imports the subcommands: a subcommand that
returns one of them takes it from here, and the two never import each other.
"""

EXIT_OK = 0
EXIT_UNSTABLE = 1
EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report a command stopped by Ctrl-C
