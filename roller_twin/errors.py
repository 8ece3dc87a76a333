"""Errors a user fixes on the command line, and the exit statuses (README, "Exit status").

``roller-twin`` commands:

- 0: done.
- 1: error: an input cannot be used, an output cannot be written (exists, is or holds an
  input, disk full), a bad option value or parameter. Nothing was written.
- 2: the command line does not parse (argparse usage).
- 3: the input is damaged but was processed: everything readable is in the outputs, each
  kind of problem on one warning line with its count.
- 4 (``study``): some runs failed; each is a row with its reason, every output was written.
- 130: interrupted (Ctrl-C, SIGTERM): outputs discarded, targets as they were.

The executables (``simulator``, ``estimator``, ``controller``, ``twin``, ``recorder``,
``play``): 0 done or stopped (Ctrl-C, SIGTERM), 2 any error (bad ROS arguments, parameter
file, parameter, option, input, output), 3 (``play``) damaged bag played as far as readable.

Every error is one line on stderr, ``PROG: error: ...``, never a traceback.
"""
from __future__ import annotations

__all__ = ["UsageError", "EXIT_OK", "EXIT_ERROR", "EXIT_USAGE", "EXIT_DAMAGED", "EXIT_RUNS_FAILED",
           "EXIT_INTERRUPTED"]

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_DAMAGED, EXIT_RUNS_FAILED, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130


class UsageError(ValueError):
    """A bad option value or malformed ROS argument (a ValueError: exit status as above)."""
