"""The policies' error: a policy that cannot be used with a scenario (one line, naming the file)."""

from harness.errors import InputError


class PolicyError(InputError):
    """A policy folder that cannot be used with a scenario; the message is one line."""
