"""Shared fixtures."""

from tests.hil.conftest import serve  # noqa: F401  (the harness as a process)
