"""The one exception type the command line turns into a single error line and exit code 2."""


class LfpidError(ValueError):
    """Bad input a user can fix (unknown robot, malformed file, wrong DOF count, NaN values)."""
