"""Errors the CLI reports as usage problems (exit 2)."""


class UsageError(Exception):
    """Bad command-line input that argparse itself cannot see."""
