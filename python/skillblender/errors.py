"""The error every part of sb-train raises for a user's mistake."""


class CliError(Exception):
    """A user error (bad flag, run folder or policy file). Raised where it is found; only `main()`
    turns it into the one-line `sb-train: error: …` and exit status 2 (`UsageExit`)."""
