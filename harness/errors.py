"""The one base class of input errors.

Every error that bad input causes (a malformed scenario, policy folder, run record, aircraft or
paper-data folder, a stream address, a matchup that does not fit) derives from :class:`InputError`:
the command line turns it into one line naming the file or option and field, exit code 2, and a
worker that meets one stops the run rather than flying the shard again (it would fail the same way).
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input: the message is one line that names the file or option and what is wrong."""
