"""CLI subcommands.  Each module here defines ``add_commands(subparsers)``."""
