"""Writing an output directory safely: never over an input, never half (no rclpy import).

:func:`check_output` refuses, before any work, an output that exists (unless ``overwrite``)
or that is, contains or lies inside an input. :func:`staged_output` yields a staging
directory beside the output (``.<name>.partial-<pid>``); only when the block finishes is it
moved to the output's place (an existing output, with ``overwrite``, is replaced only then);
on an error the staging directory is removed and an existing output is left as it was.
(Issue 13 builds the project's one output helper; this module is the single place the batch
commands write through until it lands.)
"""
from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Iterator

__all__ = ["check_output", "staged_output"]


def _inside(a: Path, b: Path) -> bool:
    """a is b or lies inside b."""
    try:
        a.relative_to(b)
        return True
    except ValueError:
        return False


def check_output(out: str | Path, *, overwrite: bool = False, inputs: Iterable[str | Path] = ()) -> Path:
    """Raise ValueError (one line) if ``out`` may not be written; return it resolved."""
    out = Path(out).resolve()
    for raw in inputs:
        src = Path(raw).resolve()
        if _inside(src, out) or _inside(out, src):
            raise ValueError(f"output {out} would overwrite the input {raw}: choose another output")
    if out.exists() or out.is_symlink():
        if not overwrite:
            raise ValueError(f"{out} exists already (give --overwrite to replace it, or another output)")
        if not out.is_dir():
            raise ValueError(f"{out} exists and is not a directory")
    if not out.parent.is_dir():
        raise ValueError(f"cannot write {out}: {out.parent} is not a directory")
    return out


@contextmanager
def staged_output(out: str | Path, *, overwrite: bool = False, inputs: Iterable[str | Path] = ()) -> Iterator[Path]:
    """Yield a fresh staging directory; on success it becomes ``out`` (see module doc)."""
    out = check_output(out, overwrite=overwrite, inputs=inputs)
    stage = out.parent / f".{out.name}.partial-{os.getpid()}"
    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir()
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    old = None
    if out.exists():
        check_output(out, overwrite=overwrite)   # appeared meanwhile: only with overwrite
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        out.rename(old)
    stage.rename(out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
