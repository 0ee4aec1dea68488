"""Helpers for tests of the testbed and of users' robot code (shipped, like trio.testing)."""
