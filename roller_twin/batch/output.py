"""The batch commands' output directory, through the project's output helper
(:mod:`roller_twin.output`): never over an input, replaced only with ``--overwrite`` and only if
it holds nothing but what these commands write, written whole under a temporary name and renamed
into place at the end (an error or Ctrl-C leaves the previous output as it was)."""
from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Iterator, Sequence

from ..output import BAG_FILES, atomic_output, check_outputs

__all__ = ["check_output", "staged_output", "BATCH_FILES"]

#: what a study / replay-many output directory holds (tables, summary, bags)
BATCH_FILES: tuple[str, ...] = (".parquet", ".csv", ".md", ".png") + BAG_FILES


def check_output(out: str | Path, *, overwrite: bool = False, inputs: Iterable = (),
                 replace_only: Sequence[str] = BATCH_FILES) -> None:
    """Refuse (OutputError, one line) an output that may not be written, before any work."""
    check_outputs([(Path(out), "dir", "-o", tuple(replace_only))], list(inputs), overwrite)


@contextmanager
def staged_output(out: str | Path, *, overwrite: bool = False, inputs: Iterable = (),
                  replace_only: Sequence[str] = BATCH_FILES) -> Iterator[Path]:
    """Yield a new empty directory to write into; it becomes ``out`` when the block finishes."""
    with atomic_output(Path(out), inputs=list(inputs), overwrite=overwrite, kind="dir", label="-o",
                       replace_only=tuple(replace_only)) as tmp:
        Path(tmp).mkdir()
        yield Path(tmp)
