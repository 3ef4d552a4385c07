"""Error types the command line turns into one line and exit status 2."""


class InputError(ValueError):
    """Bad user input: unknown names, invalid numbers, missing or malformed files."""


class UnstableRunError(RuntimeError):
    """A run diverged (non-finite or runaway state); no results are written."""


class ControllerError(InputError):
    """A user's controller (or its factory, or its module) failed: raised, called
    ``sys.exit()``, or returned what the contract does not allow. The message names the
    controller, the member and the tick (:mod:`quartercar_mj.guard`); a study stores the
    case as failed with it and goes on."""
