"""Writing outputs so that they are never broken: temporary names, then a rename.

Every file vnlkit writes goes through :func:`atomic_path` (one file) or
:func:`staged_dir` (several files: ``vnlkit cad -o DIR``, ``reproduce --plots
DIR``); sweeps also use :func:`replace_path` to swap in a whole dataset.

The rule, the same for every command and function:

* the output is written under a hidden temporary name in the directory it goes
  to (``.NAME.tmp-XXXXXXXX.SUFFIX``, or a ``.NAME.tmp-XXXXXXXX`` directory),
  flushed to disk, and renamed over ``NAME`` only when it is complete -- so a
  failure (an exception, a full disk, a file-size limit, a kill) leaves the
  earlier file byte for byte as it was, and removes the temporary;
* the directory an output goes into (its parent) must exist: a missing one is
  an error that names it, and vnlkit never creates parent directories.  An
  output that is itself a directory is created (when complete) if it is missing.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno as _errno
import os
import shutil
import tempfile
from pathlib import Path

__all__ = ["WriteError", "atomic_path", "staged_dir", "replace_path", "check_parent", "TMP_MARK"]

TMP_MARK = ".tmp-"


class WriteError(OSError):
    """An output could not be written; the earlier file (if any) is untouched.

    An :class:`OSError` (its ``errno`` is the cause's); ``str()`` is one line
    naming the output.
    """

    def __init__(self, errno, message):
        super().__init__(errno, message)
        self.message = message

    def __str__(self):
        return self.message


def check_parent(path) -> Path:
    """``path`` as a :class:`Path`; raises if its parent directory is missing or not a directory."""
    path = Path(path)
    parent = path.parent
    if not parent.exists():
        raise FileNotFoundError(f"{path}: the directory {str(parent)!r} does not exist "
                                f"(vnlkit creates no parent directories)")
    if not parent.is_dir():
        raise NotADirectoryError(f"{path}: {str(parent)!r} is not a directory")
    return path


def _target(path) -> Path:
    """The path to replace: a symbolic link is followed (its target is rewritten, the link kept)."""
    path = Path(path)
    if path.is_symlink():
        path = Path(os.path.realpath(path))
    return check_parent(path)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync(path, directory=False):
    try:
        fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # e.g. a file system that cannot sync directories
        pass
    finally:
        os.close(fd)


def _failed(path, exc, earlier: bool, noun: str = "file is"):
    what = f"the earlier {noun} untouched" if earlier else "nothing was written"
    reason = os.strerror(exc.errno) if exc.errno else (exc.strerror or str(exc) or type(exc).__name__)
    return WriteError(exc.errno, f"could not write {path}: {reason} ({what})")


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path next to ``path``; on success rename it to ``path``.

    The temporary keeps ``path``'s suffix (writers that pick a format by suffix
    still work) and starts with a dot.  On success it gets the mode of the file
    it replaces (new files: ``0o666`` less the umask), is flushed to disk and
    renamed over ``path`` (atomically).  On any exception it is removed and
    ``path`` is not touched; an :class:`OSError` is re-raised as
    :class:`WriteError` naming ``path``.

    Raises
    ------
    FileNotFoundError, NotADirectoryError
        ``path``'s parent directory is missing (or is not a directory).
    IsADirectoryError
        ``path`` is an existing directory.
    """
    path = _target(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path}: is a directory")
    earlier = path.exists()
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}{TMP_MARK}", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.chmod(tmp, (path.stat().st_mode & 0o7777) if earlier else (0o666 & ~_umask()))
        _fsync(tmp)
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(e, OSError) and not isinstance(e, WriteError):
            raise _failed(path, e, earlier) from e
        raise
    _fsync(path.parent, directory=True)


def write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` through :func:`atomic_path`."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


@contextlib.contextmanager
def staged_dir(path, stale: str | None = None):
    """Yield an empty temporary directory; on success its files land in ``path``.

    If ``path`` does not exist the staging directory is renamed to it.  If it
    exists (it may hold other files), each staged file is renamed into it
    (atomically, one by one, after every file is complete), and files matching
    the glob ``stale`` that were not rewritten are removed (e.g. ``disk-*.stl``
    left by an earlier run with more parts).  On failure the staging directory
    is removed and ``path`` is untouched.  Staged files must be plain files
    (no subdirectories).
    """
    path = Path(path)
    if path.is_symlink():
        path = Path(os.path.realpath(path))
    check_parent(path)
    if path.exists() and not path.is_dir():
        raise NotADirectoryError(f"{path}: exists and is not a directory")
    earlier = path.exists()
    stage = Path(tempfile.mkdtemp(prefix=f".{path.name}{TMP_MARK}", dir=path.parent))
    try:
        yield stage
        names = sorted(p.name for p in stage.iterdir())
        for name in names:
            _fsync(stage / name)
        if not earlier:
            os.chmod(stage, 0o777 & ~_umask())
            os.rename(stage, path)
            _fsync(path.parent, directory=True)
            return
        mode = 0o666 & ~_umask()
        for name in names:
            dst = path / name
            if dst.is_dir():
                raise IsADirectoryError(f"{dst}: is a directory")
            os.chmod(stage / name, (dst.stat().st_mode & 0o7777) if dst.exists() else mode)
        for name in names:
            os.replace(stage / name, path / name)
        if stale is not None:
            for old in path.glob(stale):
                if old.name not in names and old.is_file():
                    old.unlink()
        stage.rmdir()
        _fsync(path, directory=True)
    except BaseException as e:
        shutil.rmtree(stage, ignore_errors=True)
        if isinstance(e, OSError):  # also a WriteError of a staged file: name the output, not the temporary
            raise _failed(path, e, earlier, "files are") from e
        raise


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a, b) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False where unsupported."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (_errno.ENOSYS, _errno.EINVAL, _errno.ENOTSUP, getattr(_errno, "EOPNOTSUPP", _errno.ENOTSUP)):
        return False
    raise OSError(err, os.strerror(err), str(b))


def replace_path(src, dst) -> None:
    """Put ``src`` (a complete file or directory) at ``dst``, replacing what is there.

    A file over a file (or anything over nothing) is one ``os.replace``.  A
    directory, or a change of kind, is swapped atomically where the system can
    (``renameat2``), otherwise ``dst`` is moved aside to a temporary name first;
    the old one is then deleted.
    """
    src, dst = Path(src), Path(dst)
    if not dst.exists() and not dst.is_symlink():
        os.rename(src, dst)
    elif not dst.is_dir() and not src.is_dir():
        os.replace(src, dst)
    else:
        if _exchange(src, dst):
            old = src
        else:
            old = Path(tempfile.mkdtemp(prefix=f".{dst.name}.old-", dir=dst.parent)) / dst.name
            os.rename(dst, old)
            os.rename(src, dst)
        if old.is_dir() and not old.is_symlink():
            shutil.rmtree(old)
        else:
            old.unlink()
        if old != src:
            shutil.rmtree(old.parent, ignore_errors=True)
    _fsync(dst.parent, directory=True)
