"""Errors meant for the user: the CLI prints their message on one line and exits with code 2."""


class UserError(Exception):
    """Bad input (unknown scene, category, config key, file): what is wrong and what to do."""
