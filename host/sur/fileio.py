"""Files written all or nothing: a temporary file beside the target, then a rename."""

from __future__ import annotations

import errno
import os
import tempfile

from .errors import InputFileError


def read_text(path) -> str:
    """A UTF-8 text file (a spreadsheet's BOM dropped); InputFileError naming the file."""
    try:
        with open(path, encoding="utf-8-sig", newline="") as f:
            return f.read()
    except FileNotFoundError:
        raise InputFileError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputFileError(f"{path}: cannot read: {e}") from None


def _stage(path: str, data: bytes, mode: int | None = None) -> str:
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=d)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, (0o666 & ~umask) if mode is None else mode)  # as open() would, unless told
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return tmp


def write_all_or_nothing(files: list[tuple[str, bytes]], mode: int | None = None) -> None:
    """Writes every (path, data): each into a temporary file beside it first, then renames
    them all into place, so that a failure leaves none of them written (new files are
    taken back if a later rename fails). mode: the files' permissions (default: as open()
    creates them under the umask), set before any byte is written."""
    for path, _ in files:
        if os.path.isdir(path):
            raise IsADirectoryError(errno.EISDIR, "it is a folder", str(path))
    staged, placed = [], []
    try:
        for path, data in files:
            staged.append((_stage(str(path), data, mode), str(path)))
        for tmp, path in staged:
            existed = os.path.exists(path)
            os.replace(tmp, path)
            placed.append((path, existed))
    except BaseException:
        for tmp, _ in staged:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        for path, existed in placed:
            if not existed:
                try:
                    os.unlink(path)
                except OSError:
                    pass
        raise


def write_atomic(path, data: bytes, mode: int | None = None) -> None:
    write_all_or_nothing([(str(path), data)], mode)
