"""Every file or directory a roller_twin command writes goes through this module.

Three rules, enforced in one place (README "Outputs: nothing lost, nothing destroyed"):

(a) **Inputs are never outputs.** An output that *is*, *contains* or *lies inside* one of the
    command's inputs is refused before anything is read or written. Paths are compared as
    resolved real paths (symlinks followed; hard links caught by inode), so
    ``replay run_0.mcap --csv run_0.mcap``, ``--csv BAG/metadata.yaml`` and
    ``-o DIR --overwrite`` with the input inside DIR all fail with one line.
(b) **Nothing is replaced without asking.** An existing target is replaced only with
    ``overwrite=True`` (the commands' ``--overwrite``; an empty directory counts as free);
    a directory is replaced only if it
    holds nothing but what the command itself writes (``replace_only`` suffixes, e.g. a bag's
    ``.mcap``/``.yaml``), so ``-o ~ --overwrite`` cannot delete a home directory.
(c) **All or nothing.** The output is written under a temporary name beside the target
    (``.NAME.tmp-PID-XXXX``, same directory so the rename cannot cross file systems) and
    renamed into place only when the writing finished without an exception. A failure (disk
    full, read-only, Ctrl-C, SIGTERM in the ``roller-twin`` command, any exception) removes
    the temporary output and leaves the target as it was: no partial or empty file, and the
    rerun works. A temporary left by a SIGKILLed process is removed by the next run writing
    the same target (its process is gone). Files are fsync'ed before the rename.

Errors are :class:`OutputError` (an ``OSError``): one line naming the path, which the
command line prints without a traceback (exit status 1).

Use::

    from roller_twin.output import atomic_output

    with atomic_output("est.csv", inputs=[bag], overwrite=args.overwrite, label="--csv") as tmp:
        with open(tmp, "w", newline="") as f:      # write everything to tmp ...
            ...
    # ... here est.csv is complete (or, after an exception, untouched)

    with atomic_output(out_dir, inputs=[bag], kind="dir", replace_only=BAG_FILES) as tmp:
        BagWriter(tmp, file_name=f"{out_dir.name}_0.mcap")   # tmp does not exist yet

For several outputs of one command, :func:`check_outputs` checks them all (rules a and b, and
that no output lies inside another) before the work starts, then each is written with
:func:`atomic_output` (or :func:`prepare_output` + :meth:`PendingOutput.commit` when the
writing does not fit a ``with`` block). A *live recording* cannot wait until the end to
exist on disk: :class:`roller_twin.nodes.recorder.BagRecorder` records into ``DIR.partial``
(flushed every second, so a SIGKILL loses < 1 s) and renames it to ``DIR`` when it closes;
``roller-twin recover DIR`` turns a ``DIR.partial`` left by a crash into ``DIR``.

A command that fills a directory (``map``, ``site``, ``correlate``, ``study``, ``replay-many``)
writes into :func:`staged_output`; :func:`check_output_dir` refuses, before any work, an
existing one holding at its top anything but what the command writes; :func:`write_failure`
tells a task's failure to write its part of the output (which fails the command) from a
problem of its input (which fails only its row).
"""
from __future__ import annotations

import errno
import os
import secrets
import shutil
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator, Sequence

__all__ = ["OutputError", "PendingOutput", "prepare_output", "atomic_output", "check_outputs",
           "check_not_input", "write_text", "staged_output", "check_output_dir", "write_failure", "BAG_FILES",
           "BATCH_FILES", "PARTIAL_SUFFIX", "TASK_WRITE_ERRNOS"]

#: suffixes of the files of a rosbag2 bag directory (what ``replace_only`` allows for bags)
BAG_FILES = (".mcap", ".yaml", ".db3", ".unfinished", ".tmp")
#: a live recording's directory until it is closed (see the module docstring)
PARTIAL_SUFFIX = ".partial"
#: what a study / replay-many output directory holds (tables, summary, bags)
BATCH_FILES: tuple[str, ...] = (".parquet", ".csv", ".md", ".png") + BAG_FILES
#: errors that only writing gives: a task that gets one cannot write its part of the output (not
#: a problem of its input; EIO is left out: reading a damaged input gives it too)
TASK_WRITE_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS)
_TMP_TAG = ".tmp-"
_WRITE_ERRNOS = {errno.ENOSPC, errno.EROFS, errno.EDQUOT, errno.EFBIG, errno.EIO}


class OutputError(OSError):
    """An output that must not or cannot be written (one line, names the path)."""


def _real(p: Path) -> Path:
    return Path(os.path.realpath(p))


def _inside(a: Path, b: Path) -> bool:
    """a lies inside b (both resolved)."""
    return a != b and b in a.parents


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _name(label: str, target: Path) -> str:
    return f"{label} {target}" if label else str(target)


def check_not_input(target, inputs: Iterable, label: str = "") -> None:
    """Rule (a): raise OutputError if ``target`` is, contains or lies inside an input."""
    target = Path(target)
    rt = _real(target)
    for inp in inputs:
        if inp is None:
            continue
        inp = Path(inp)
        ri = _real(inp)
        if rt == ri or _same_file(target, inp):
            raise OutputError(f"{_name(label, target)} is the input {inp}; choose another output "
                              "(an output may not be, contain or lie inside an input)")
        if _inside(rt, ri):
            raise OutputError(f"{_name(label, target)} lies inside the input {inp}; choose another output "
                              "(an output may not be, contain or lie inside an input)")
        if _inside(ri, rt):
            raise OutputError(f"{_name(label, target)} contains the input {inp}; choose another output "
                              "(an output may not be, contain or lie inside an input)")


def _foreign(path: Path, replace_only: Sequence[str]) -> list[str]:
    """Files under ``path`` whose suffix is not in ``replace_only`` (relative names)."""
    bad = []
    for p in sorted(path.rglob("*")):
        if p.is_symlink() or (p.is_file() and p.suffix not in replace_only and _TMP_TAG not in p.name):
            bad.append(str(p.relative_to(path)))
        elif not p.is_dir() and not p.is_file():
            bad.append(str(p.relative_to(path)))
    return bad


def _check_replace(target: Path, kind: str, overwrite: bool, label: str,
                   replace_only: Sequence[str] | None) -> None:
    """Rule (b)."""
    if not (target.exists() or target.is_symlink()):
        return
    if kind == "dir" and target.is_dir() and not target.is_symlink() and not any(target.iterdir()):
        return   # an empty directory: nothing to lose
    if not overwrite:
        raise OutputError(f"{_name(label, target)} exists already; give --overwrite to replace it or "
                          "choose another output")
    if target.is_symlink():
        raise OutputError(f"{_name(label, target)} is a symbolic link; not replacing it (remove it first)")
    if kind == "file" and target.is_dir():
        raise OutputError(f"{_name(label, target)} is a directory; not replacing it with a file")
    if kind == "dir":
        if not target.is_dir():
            raise OutputError(f"{_name(label, target)} is a file; not replacing it with a directory")
        if replace_only is not None:
            bad = _foreign(target, replace_only)
            if bad:
                raise OutputError(f"{_name(label, target)} holds files this command does not write "
                                  f"({', '.join(bad[:3])}{', ...' if len(bad) > 3 else ''}); not "
                                  "replacing it")


def check_outputs(targets: Sequence[tuple], inputs: Iterable = (), overwrite: bool = False) -> None:
    """Rules (a) and (b) for several outputs of one command, and no output inside another:
    ``targets`` = [(path or None, kind, label, replace_only), ...] (None entries are skipped)."""
    inputs = [i for i in inputs if i is not None]
    seen: list[tuple[Path, str]] = []
    for item in targets:
        path, kind, label, replace_only = (tuple(item) + (None, None, None))[:4]
        if path is None:
            continue
        path = Path(path)
        check_not_input(path, inputs, label or "")
        _check_replace(path, kind or "file", overwrite, label or "", replace_only)
        rp = _real(path)
        for other, olabel in seen:
            if rp == other or _inside(rp, other) or _inside(other, rp):
                raise OutputError(f"{_name(label or '', path)} and {olabel} overlap; give outputs that are "
                                  "not inside one another")
        seen.append((rp, _name(label or "", path)))


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        try:
            p.unlink()
        except OSError:
            pass


def _clean_stale(target: Path) -> None:
    """Remove temporaries of ``target`` left by processes that no longer exist (SIGKILL)."""
    prefix = f".{target.name}{_TMP_TAG}"
    try:
        siblings = list(target.parent.iterdir())
    except OSError:
        return
    for p in siblings:
        if not p.name.startswith(prefix):
            continue
        pid = p.name[len(prefix):].split("-", 1)[0].split(".", 1)[0]
        if pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
            _remove(p)


def _fsync(path: Path) -> None:
    """fsync one file or directory (best effort: what cannot be opened or synced is passed over)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _fsync_tree(path: Path) -> None:
    """fsync a file, or every file under a directory."""
    for f in [path] if path.is_file() else [p for p in path.rglob("*") if p.is_file()]:
        _fsync(f)


@dataclass
class PendingOutput:
    """An output being written under :attr:`tmp`; :meth:`commit` renames it to :attr:`target`,
    :meth:`discard` removes it (and any parent directory created for it)."""

    target: Path
    tmp: Path
    kind: str = "file"
    overwrite: bool = False
    label: str = ""
    replace_only: Sequence[str] | None = None
    created_dirs: list[Path] = field(default_factory=list)
    done: bool = False

    def commit(self, discard_on_error: bool = True) -> Path:
        """Move the finished output into place (atomically for a file; a replaced directory
        is moved aside first and removed after). Returns the target. If that fails, the
        temporary is removed (``discard_on_error``; a recording keeps it) and OutputError raised."""
        if self.done:
            return self.target
        t, tmp = self.target, self.tmp
        if not (tmp.exists() or tmp.is_symlink()):
            self.done = True
            raise OutputError(f"{_name(self.label, t)}: nothing was written")
        try:
            _check_replace(t, self.kind, self.overwrite, self.label, self.replace_only)  # appeared meanwhile?
            _fsync_tree(tmp)
            if self.kind == "file" or not t.exists():
                os.replace(tmp, t)
            else:
                old = t.parent / f".{t.name}{_TMP_TAG}{os.getpid()}-{secrets.token_hex(3)}.old"
                os.replace(t, old)
                try:
                    os.replace(tmp, t)
                except OSError:
                    os.replace(old, t)
                    raise
                _remove(old)
            _fsync(t.parent)
        except OutputError:
            if discard_on_error:
                self.discard()
            raise
        except OSError as exc:
            if discard_on_error:
                self.discard()
            raise OutputError(f"cannot write {_name(self.label, t)}: {exc.strerror or exc}") from None
        self.done = True
        return t

    def discard(self) -> None:
        """Remove what was written (the target is left as it was)."""
        self.done = True
        _remove(self.tmp)
        for d in reversed(self.created_dirs):
            try:
                d.rmdir()
            except OSError:
                break


def prepare_output(target, *, inputs: Iterable = (), overwrite: bool = False, kind: str = "file",
                   label: str = "", replace_only: Sequence[str] | None = None,
                   tmp: str | Path | None = None) -> PendingOutput:
    """Check ``target`` (rules a, b), create its parent directories and choose the temporary
    path (``tmp``: a fixed one, e.g. a recording's ``DIR.partial``). Nothing is created at the
    temporary path: the writer creates it (a file, or a directory for ``kind="dir"``)."""
    if kind not in ("file", "dir"):
        raise ValueError(f"kind {kind!r}: must be 'file' or 'dir'")
    target = Path(target)
    if target.name in ("", ".", ".."):
        raise OutputError(f"{_name(label, target)}: not a usable output name")
    check_not_input(target, inputs, label)
    _check_replace(target, kind, overwrite, label, replace_only)
    created = []
    parent = target.parent
    missing = []
    while not parent.exists():
        missing.append(parent)
        parent = parent.parent
    for d in reversed(missing):
        try:
            d.mkdir()
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputError(f"cannot create the directory {d} for {_name(label, target)}: "
                              f"{exc.strerror or exc}") from None
        created.append(d)
    if not target.parent.is_dir():
        raise OutputError(f"{_name(label, target)}: {target.parent} is not a directory")
    _clean_stale(target)
    if tmp is None:   # a file keeps its suffix at the end (writers that go by it: savefig)
        tail = target.suffix if kind == "file" else ""
        tmp = target.parent / f".{target.name}{_TMP_TAG}{os.getpid()}-{secrets.token_hex(4)}{tail}"
    tmp = Path(tmp)
    try:   # fail now (read-only directory, no space for an inode), not after the work
        fd = os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        os.close(fd)
        os.unlink(tmp)
    except FileExistsError:
        raise OutputError(f"{_name(label, target)}: the temporary {tmp} exists already (another run "
                          "writing the same output?)") from None
    except OSError as exc:
        for d in reversed(created):
            try:
                d.rmdir()
            except OSError:
                pass
        raise OutputError(f"cannot write {_name(label, target)}: {exc.strerror or exc}") from None
    return PendingOutput(target, tmp, kind, overwrite, label, replace_only, created)


@contextmanager
def atomic_output(target, *, inputs: Iterable = (), overwrite: bool = False, kind: str = "file",
                  label: str = "", replace_only: Sequence[str] | None = None) -> Iterator[Path]:
    """``with atomic_output(target, ...) as tmp:`` write to ``tmp``; on a clean exit it is
    renamed to ``target``, on any exception (Ctrl-C included) removed. See the module
    docstring for the rules and arguments."""
    out = prepare_output(target, inputs=inputs, overwrite=overwrite, kind=kind, label=label,
                         replace_only=replace_only)
    try:
        yield out.tmp
    except OutputError:
        out.discard()
        raise
    except OSError as exc:   # disk full, read-only, ...: name the output, not the temporary
        out.discard()
        if exc.errno not in _WRITE_ERRNOS and str(out.tmp) not in str(exc.filename or ""):
            raise   # not about the output (e.g. the input cannot be read): as it is
        raise OutputError(f"cannot write {_name(label, out.target)}: {exc.strerror or exc}") from None
    except BaseException:
        out.discard()
        raise
    out.commit()


def write_text(target, text: str, **kwargs) -> Path:
    """Write ``text`` to ``target`` through :func:`atomic_output` (same keyword arguments)."""
    with atomic_output(target, **kwargs) as tmp:
        Path(tmp).write_text(text)
    return Path(target)


@contextmanager
def staged_output(out, *, replace_only: Sequence[str], overwrite: bool = False, inputs: Iterable = (),
                  label: str = "-o") -> Iterator[Path]:
    """A new empty directory to fill (:func:`atomic_output` of a directory): it becomes ``out``
    when the block ends cleanly, and is removed on any error; an existing ``out`` is replaced
    only with ``overwrite`` and only if it holds nothing but ``replace_only`` files."""
    with atomic_output(Path(out), inputs=list(inputs), overwrite=overwrite, kind="dir", label=label,
                       replace_only=tuple(replace_only)) as tmp:
        Path(tmp).mkdir()
        yield Path(tmp)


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


def check_output_dir(out: str | Path, *, overwrite: bool = False, inputs: Iterable = (),
                 replace_only: Sequence[str] = (), names: Sequence[str] | None = None,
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
    :data:`TASK_WRITE_ERRNOS`. None for anything else (a problem of the task's input)."""
    if isinstance(exc, OutputError):
        return OutputError(str(exc).replace(stage, out))
    if isinstance(exc, OSError) and exc.errno in TASK_WRITE_ERRNOS:
        return OutputError(f"cannot write {where}: {exc.strerror or exc}")
    return None
