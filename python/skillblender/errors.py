"""The error every part of sb-train raises for a user's mistake, and the command lines' parser."""

import argparse


class CliError(Exception):
    """A user error (bad flag, run folder or policy file). Raised where it is found; only `main()`
    turns it into the one-line `sb-train: error: …` and exit status 2 (`UsageExit`)."""


class UsageExit(SystemExit):
    """Exit status 2 carrying the error's message (what `main()` raises for a `CliError`)."""

    def __init__(self, message: str):
        super().__init__(2)
        self.message = message

    def __str__(self) -> str:
        return self.message


class OneLineParser(argparse.ArgumentParser):
    """argparse with a usage error as one line (argparse prints the usage first) and exit status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")
