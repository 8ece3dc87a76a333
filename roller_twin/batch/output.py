"""The batch commands' output directory, through the project's output helper
(:mod:`roller_twin.output`): never over an input, replaced only with ``--overwrite`` and only if
it holds nothing but what these commands write (at its top: only the command's own tables and
directories), written whole under a temporary name and renamed into place at the end (an error
or Ctrl-C leaves the previous output as it was). A task that cannot write its part of the
output (disk full, read-only, quota) fails the command, not its row: :func:`write_failure`."""
from __future__ import annotations

import errno
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Iterator, Sequence

from ..output import BAG_FILES, OutputError, atomic_output, check_outputs

__all__ = ["check_output", "staged_output", "write_failure", "BATCH_FILES", "WRITE_ERRNOS"]

#: what a study / replay-many output directory holds (tables, summary, bags)
BATCH_FILES: tuple[str, ...] = (".parquet", ".csv", ".md", ".png") + BAG_FILES

#: errors that only writing gives: the output cannot be written (not a problem of an input)
WRITE_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS)


def _foreign_top(out: Path, names: Sequence[str], dirs: Sequence[str] | None) -> list[str]:
    """Entries at the top of ``out`` the command does not write (files not in ``names``,
    directories not in ``dirs``; ``dirs`` None: any directory)."""
    bad = []
    for p in sorted(out.iterdir()):
        if p.is_dir() and not p.is_symlink():
            if dirs is not None and p.name not in dirs:
                bad.append(p.name + "/")
        elif p.name not in names:
            bad.append(p.name)
    return bad


def check_output(out: str | Path, *, overwrite: bool = False, inputs: Iterable = (),
                 replace_only: Sequence[str] = BATCH_FILES, names: Sequence[str] | None = None,
                 dirs: Sequence[str] | None = None, command: str = "this command") -> None:
    """Refuse (OutputError, one line) an output that may not be written, before any work: an
    input in it (or it in an input), an existing one without ``overwrite``, and with ``names``
    an existing one holding at its top anything but the files ``names`` and the directories
    ``dirs`` (None: any) that ``command`` writes."""
    out = Path(out)
    check_outputs([(out, "dir", "-o", tuple(replace_only))], list(inputs), overwrite)
    if names is not None and out.is_dir() and not out.is_symlink():
        bad = _foreign_top(out, names, dirs)
        if bad:
            raise OutputError(f"-o {out} holds files {command} does not write ({', '.join(bad[:3])}"
                              f"{', ...' if len(bad) > 3 else ''}); not replacing it")


def write_failure(exc: BaseException, where: str, stage: str, out: str) -> OutputError | None:
    """The command's OutputError when ``exc``, raised in a task writing ``where`` (a path in the
    final output ``out``) into the staged ``stage``, says that the output cannot be written: an
    OutputError (its message naming the final path, not the staged one) or an OSError of
    :data:`WRITE_ERRNOS`. None for anything else (a problem of the task's input)."""
    if isinstance(exc, OutputError):
        return OutputError(str(exc).replace(stage, out))
    if isinstance(exc, OSError) and exc.errno in WRITE_ERRNOS:
        return OutputError(f"cannot write {where}: {exc.strerror or exc}")
    return None


@contextmanager
def staged_output(out: str | Path, *, overwrite: bool = False, inputs: Iterable = (),
                  replace_only: Sequence[str] = BATCH_FILES) -> Iterator[Path]:
    """Yield a new empty directory to write into; it becomes ``out`` when the block finishes."""
    with atomic_output(Path(out), inputs=list(inputs), overwrite=overwrite, kind="dir", label="-o",
                       replace_only=tuple(replace_only)) as tmp:
        Path(tmp).mkdir()
        yield Path(tmp)
