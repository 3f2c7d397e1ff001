"""Output paths, checked before any work: a directory or file we can really write (``--out /proc/x`` is refused
at once, not after the run), and a non-empty directory of another run refused unless ``--force`` clears it.

A writability check asks the file system (it creates and removes a probe), since ``os.access`` says yes to root.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from mrsched.errors import InputError

#: Files that mark a directory as mrsched's output (a run, a benchmark): only such a directory ``--force`` clears.
OUTPUT_MARKERS = ("run.json", "summary.json", "summary.csv", "tasks.csv", "bench.json", "grid.json", "tables.md")


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def probe_dir(directory: Path, where: str) -> None:
    """InputError unless a file can be created in ``directory`` (or, if it does not exist, in the nearest
    existing directory above it, where it will be made)."""
    base = _nearest_existing(Path(directory))
    if not base.is_dir():
        raise InputError(f"{base} is not a directory", where=where)
    try:
        probe = tempfile.mkdtemp(prefix=".mrsched-probe-", dir=base)
        os.rmdir(probe)
    except OSError as e:
        raise InputError(f"cannot write under {base}: {e.strerror}", where=where) from None


def is_output_dir(path: Path) -> bool:
    """Whether ``path`` holds an earlier mrsched run or benchmark (one of :data:`OUTPUT_MARKERS`)."""
    return any((Path(path) / m).exists() for m in OUTPUT_MARKERS)


def check_out_dir(out: Path, flag: str = "--out", force: bool = False) -> None:
    """Fail before the work if ``out`` cannot become a directory of fresh results.

    A non-empty ``out`` is refused; with ``force`` it is accepted if it holds mrsched results (the caller clears
    it with :func:`clear_dir` before writing), and refused all the same if it holds anything else.
    """
    out = Path(out)
    where = f"{flag} {out}"
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a directory", where=where)
    if out.is_dir() and any(out.iterdir()):
        if not force:
            what = "another run's results" if is_output_dir(out) else "other files"
            raise InputError(f"is not empty (it holds {what}); choose a new directory, or pass --force to clear "
                             "an earlier run's directory", where=where)
        if not is_output_dir(out):
            raise InputError("is not empty and holds no mrsched results; --force clears only a directory of an "
                             "earlier run", where=where)
    probe_dir(out, where)


def clear_dir(out: Path) -> None:
    """Remove everything in ``out`` (an earlier run's directory, accepted by ``check_out_dir(force=True)``)."""
    out = Path(out)
    if not out.is_dir():
        return
    for child in out.iterdir():
        if child.is_dir() and not child.is_symlink():
            shutil.rmtree(child)
        else:
            child.unlink()


def check_out_file(path: Path, flag: str = "--out") -> None:
    """Fail before the work if the file ``path`` could not be written: its directory must exist and take files."""
    path = Path(path)
    where = f"{flag} {path}"
    if path.is_dir():
        raise InputError("is a directory", where=where)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"directory {parent} does not exist", where=where)
    try:
        fd, probe = tempfile.mkstemp(prefix=".mrsched-probe-", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise InputError(f"cannot write in {parent}: {e.strerror}", where=where) from None
