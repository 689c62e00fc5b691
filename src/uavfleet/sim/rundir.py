"""Run directories written whole: a reader (or a crash) sees the previous run or the new
one, never a mix of two and never a stale file of another run.

Everything is written into a hidden sibling staging directory (``.NAME.XXXX.staging``,
on the same file system), which then takes the place of ``NAME``: with Linux's
``renameat2(RENAME_EXCHANGE)`` the two are swapped in one atomic step; elsewhere the old
directory is renamed aside first (a crash between the two renames leaves the old run under
``.NAME.XXXX.old``, never a mixed ``NAME``). The old run is deleted afterwards. A process
killed while writing leaves at most a hidden staging directory beside ``NAME``.

:func:`check_out_dir` finds an unusable target (below a file, on a read-only or virtual
file system, an existing directory that is not a run) before any work is done.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from uavfleet.errors import InputError

RUN_MARKERS = ("trajectory.csv", "summary.json", "events.jsonl")
"""Files by which an existing directory is recognised as a run directory (replaceable)."""

_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap directories ``a`` and ``b`` atomically; ``False`` where the system cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd = -100
    rc = fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (38, 22, 95):  # ENOSYS, EINVAL, EOPNOTSUPP: not on this kernel / file system
        return False
    raise OSError(err, os.strerror(err), str(b))


def _fail(out: Path, exc: OSError | str) -> InputError:
    why = exc if isinstance(exc, str) else (exc.strerror or str(exc))
    return InputError(f"--out {out}: cannot write a run directory there ({why})")


def check_out_dir(out: str | os.PathLike[str]) -> Path:
    """``out`` as a :class:`Path` if a run directory can be written there, else an
    :class:`InputError` naming it: an existing file, an existing directory that holds
    other things than a run, a parent that is a file or cannot be written. Missing parent
    directories are created (as the write would)."""
    target = Path(out)
    if target.exists() or target.is_symlink():
        if not target.is_dir() or target.is_symlink():
            raise _fail(target, "it exists and is not a directory")
        entries = {p.name for p in target.iterdir()}
        if entries and not entries & set(RUN_MARKERS):
            raise _fail(target, "it is a directory with other files, not a run directory")
    parent = target.absolute().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        probe = tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".probe", dir=parent)
        try:
            with open(os.path.join(probe, "probe"), "w", encoding="utf-8") as fh:
                fh.write("probe\n")
                fh.flush()
                os.fsync(fh.fileno())
        finally:
            shutil.rmtree(probe, ignore_errors=True)
    except OSError as exc:
        raise _fail(target, exc) from None
    return target


@contextlib.contextmanager
def staged_run_dir(out: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield an empty staging directory; when the block ends normally it replaces ``out``
    (see the module doc); when it raises, the staging directory is removed and ``out`` is
    untouched."""
    target = check_out_dir(out)
    parent = target.absolute().parent
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".staging", dir=parent))
        os.chmod(stage, 0o777 & ~_umask())
    except OSError as exc:
        raise _fail(target, exc) from None
    try:
        yield stage
        _fsync_dir(stage)
        _swap(stage, target)
    except BaseException as exc:
        shutil.rmtree(stage, ignore_errors=True)
        if isinstance(exc, OSError):
            raise _fail(target, exc) from None
        raise
    shutil.rmtree(stage, ignore_errors=True)  # after a swap: the previous run


def _swap(stage: Path, target: Path) -> None:
    """Put ``stage`` at ``target``; afterwards ``stage`` holds the old run (or nothing)."""
    if not target.exists():
        os.rename(stage, target)
    elif not _exchange(stage, target):
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=stage.parent))
        os.rename(target, old / "run")
        os.rename(stage, target)
        os.rename(old / "run", stage)
        old.rmdir()
    _fsync_dir(target.absolute().parent)


def _fsync_dir(d: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(d, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
