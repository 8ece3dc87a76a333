"""Errors a user fixes on the command line, and the exit statuses (README, "Exit status").

- 0: done.
- 1: an input cannot be used or an output cannot be written (``OSError``, ``ValueError``: not
  a bag, no such topic, an output that exists or is an input, ...). Nothing was written.
- 2: the command line is wrong: an option value (:class:`UsageError`), a parameter or
  parameter file (``roller_twin.params.ParamError``), ROS arguments, argparse usage.
- 3: the input is damaged but was processed: everything readable is in the outputs, each
  kind of problem on one warning line with its count.
- 130: ``roller-twin`` interrupted (Ctrl-C, SIGTERM); the nodes exit 0 on Ctrl-C/SIGTERM.

Every error is one line on stderr, ``PROG: error: ...``, never a traceback.
"""
from __future__ import annotations

__all__ = ["UsageError", "EXIT_OK", "EXIT_ERROR", "EXIT_USAGE", "EXIT_DAMAGED", "EXIT_INTERRUPTED"]

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_DAMAGED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class UsageError(ValueError):
    """A bad option value or malformed ROS argument (exit status 2)."""
