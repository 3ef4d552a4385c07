"""Error types the command line turns into one line and exit status 2."""


class InputError(ValueError):
    """Bad user input: unknown names, invalid numbers, missing or malformed files."""


class UnstableRunError(RuntimeError):
    """A run diverged (non-finite or runaway state); no results are written."""
