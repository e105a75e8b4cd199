"""The output layer: every file a command writes goes through here.

One way to write an output::

    from neurodob.io import output

    with output(args.out, inputs=[args.data], what="--out") as out:   # checked now, before any work
        ...                                                           # the long computation
        out.write_bytes(data)        # or out.write(lambda fh: ...), atomically

:func:`check_output` (called by :func:`output` on entry, i.e. *before* the work starts) refuses a
path that is a folder, whose parent is a file or cannot be written (it creates and removes a probe
file there, so read-only mounts, ``/proc`` and missing permissions are all caught), whose name is
not valid (a NUL byte, a name over the file system's limit) or that is one of the command's inputs.
Missing parent folders are allowed and made at write time. It also removes temp files left by a
writer of the same output that was killed (their names carry the writer's PID; a live writer's
temp file is left alone).

:func:`atomic_write` writes into ``.NAME.PID.XXXX.tmp`` beside the target, fsyncs and renames; on
any failure, including KeyboardInterrupt, the temp file is removed and the target is untouched.
Every ``OSError`` on the way (full disk, read-only file system) becomes one :class:`OutputError`
line naming the path and the cause. Nothing is written when the ``with`` body raises.
"""
from __future__ import annotations

import contextlib
import errno
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Callable, Iterable

from neurodob.errors import NeurodobError, OutputError

__all__ = ["output", "Output", "check_output", "atomic_write", "temp_path", "clean_stale_temps",
           "os_cause", "os_error_in", "same_file", "folder_lock", "LOCK_FILE", "json_text", "finite_json", "check_input",
           "output_folder"]

LOCK_FILE = ".neurodob.lock"

_TMP_SUFFIX = ".tmp"


def os_cause(exc: BaseException) -> str:
    """An ``OSError``'s cause in words (``No space left on device``), without the repeated file name."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


_TMP_ROOM = 32   # bytes a temp name adds to its prefix: the PID, mkstemp's 8 random characters, the suffix


def _tmp_prefix(path: Path) -> str:
    """``.NAME.``; for a name too long to take the temp name's additions within the file system's limit (a
    legal 250-byte output name), ``.HEAD~DIGEST.``: the name cut to fit and 12 hex digits of its SHA-256."""
    name = path.name
    raw = name.encode("utf-8", "surrogateescape")
    limit = _name_max(path.parent) if path.parent.is_dir() else 255
    if len(raw) + 2 + _TMP_ROOM <= limit:
        return f".{name}."
    import hashlib

    digest = hashlib.sha256(raw).hexdigest()[:12]
    head = raw[:max(0, limit - 2 - _TMP_ROOM - 13)].decode("utf-8", "ignore")   # whole characters only
    return f".{head}~{digest}."


def temp_path(path: str | os.PathLike, suffix: str = _TMP_SUFFIX) -> Path:
    """A fresh temp name beside ``path`` that :func:`clean_stale_temps` recognises (holds this PID)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f"{_tmp_prefix(path)}{os.getpid()}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    return Path(tmp)


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    except OSError:
        return False
    return True


def clean_stale_temps(path: str | os.PathLike) -> list[Path]:
    """Remove temp files of ``path`` whose writer process is gone; returns what was removed."""
    path = Path(path)
    removed = []
    pattern = re.compile(re.escape(_tmp_prefix(path)) + r"(\d+)\.[^/]*\Z")
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry.name)
        if not m or int(m.group(1)) == os.getpid() or _pid_alive(int(m.group(1))):
            continue
        try:
            if entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
        except OSError:
            pass
    return removed


def check_input(path: str | os.PathLike, kind: str, error=None) -> Path:
    """``path`` as a :class:`Path` if it is a regular file; else one line (``error``, default
    :class:`~neurodob.errors.InputError`) saying it is missing, not a regular file (a folder, a FIFO)
    or unreadable (no permission, a name too long, a NUL byte)."""
    from neurodob.errors import InputError

    error = error or InputError
    what = f"{kind} file" if kind else "file"
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise error(f"no such {what}", file=p) from None
    except (OSError, ValueError) as exc:
        raise error(f"cannot read ({os_cause(exc)})", file=p) from None
    import stat as _stat

    if _stat.S_ISDIR(st.st_mode):
        raise error(f"is a folder, not a {what}", file=p)
    if not _stat.S_ISREG(st.st_mode):
        raise error(f"not a regular {what}", file=p)
    return p


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """True when ``a`` and ``b`` name the same file (by inode when both exist, else by real path)."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        try:
            return os.path.realpath(a) == os.path.realpath(b)
        except (OSError, ValueError):
            return False


def check_output(path: str | os.PathLike, inputs: Iterable = (), what: str = "output",
                 suffix: str | None = None) -> Path:
    """Refuse ``path`` now, with one line, if it cannot be written later (module docstring).

    ``inputs`` are the files the command reads (none may be the output); ``suffix`` (e.g. ``".mp4"``)
    is the required ending. Returns ``path`` as a :class:`Path`.
    """
    text = os.fspath(path)
    if not text:
        raise OutputError(f"{what}: empty path")
    if "\x00" in text:
        raise OutputError(f"{what}: the path contains a NUL byte", file=repr(text)[1:-1])
    p = Path(text)
    if suffix and p.suffix.lower() != suffix:
        raise OutputError(f"{what}: the file name must end in {suffix}", file=p)
    if text.endswith(os.sep) or p.name in ("", ".", ".."):
        raise OutputError(f"{what} names a folder, not a file", file=text)
    for inp in inputs:
        if inp is not None and same_file(p, inp):
            raise OutputError(f"{what} is also an input of this command; write to another file", file=p)
    try:
        if p.is_dir():
            raise OutputError(f"{what} is a folder, not a file", file=p)
        if p.exists() and not p.is_file():
            raise OutputError(f"{what} exists and is not a regular file", file=p)
        # the nearest existing ancestor must be a writable folder (missing ones are made at write time)
        anc = p.parent
        while not anc.exists():
            if anc.parent == anc:
                break
            anc = anc.parent
        if not anc.is_dir():
            raise OutputError(f"cannot write: {anc} is not a folder", file=p)
        name_max = _name_max(anc)
        try:
            new_parts = p.relative_to(anc).parts
        except ValueError:
            new_parts = (p.name,)
        for part in new_parts:
            if len(part.encode("utf-8", "surrogateescape")) > name_max:
                raise OutputError(f"cannot write: a name in the path is longer than {name_max} bytes", file=p)
        if anc == p.parent:
            clean_stale_temps(p)
            probe = temp_path(p)
        else:
            fd, probe = tempfile.mkstemp(prefix=".neurodob-probe.", dir=anc)
            os.close(fd)
        os.unlink(probe)
    except NeurodobError:
        raise
    except (OSError, ValueError, UnicodeError) as exc:
        raise OutputError(f"cannot write ({os_cause(exc)})", file=p) from None
    return p


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def atomic_write(path: str | os.PathLike, write_fn: Callable, mode: str = "wb") -> Path:
    """Write ``path`` atomically: ``write_fn(fh)`` writes into a temp file beside it, then rename.

    On any exception (KeyboardInterrupt included) the temp file is removed and ``path`` is untouched;
    an ``OSError`` becomes :class:`OutputError` naming ``path``. Parent folders are created.
    """
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = temp_path(path)
        with open(tmp, mode) as fh:
            write_fn(fh)
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file the usual permissions
        os.replace(tmp, path)
        tmp = None
    except Exception as raised:
        # a writer that wraps the file's OSError in its own error (torch.save: "RuntimeError: ... unexpected
        # pos", after ENOSPC) is the same full disk: one line naming the path
        exc = os_error_in(raised)
        if exc is None:
            raise
        if exc.errno == errno.EPIPE or isinstance(exc, BrokenPipeError):
            raise OutputError(f"cannot write (the writer's pipe broke: {os_cause(exc)})", file=path) from None
        raise OutputError(f"cannot write ({os_cause(exc)})", file=path) from None
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
    return path


def os_error_in(exc: BaseException | None) -> OSError | None:
    """``exc`` if it is an ``OSError``, else the first ``OSError`` among its causes and contexts (or None)."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, OSError):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


@contextlib.contextmanager
def output_folder(folder: str | os.PathLike):
    """For a command that writes a folder of outputs (a sweep, the suite, a validation, a reproduction):
    when the body fails to write (an :class:`OutputError` or ``OSError``: a full disk, a read-only file
    system), what this command created is removed: the folder itself and any missing parents when they
    did not exist, else the entries of the folder that were not there before (an earlier run's files
    stay; one appended to, a resumed sweep's results, keeps its earlier records). Any other exception (an
    interruption, a caller's callback stopping a sweep) leaves the folder as it is, resumable."""
    folder = Path(folder)
    top, before = None, None
    try:
        p = folder
        while not p.exists() and p.parent != p:
            top, p = p, p.parent
        if top is None and folder.is_dir():
            before = {e.name for e in os.scandir(folder)}
    except (OSError, ValueError):
        top, before = None, None
    try:
        yield folder
    except (OutputError, OSError):
        if top is not None:
            shutil.rmtree(top, ignore_errors=True)
        elif before is not None:
            with contextlib.suppress(OSError):
                for e in list(os.scandir(folder)):
                    if e.name not in before:
                        if e.is_dir(follow_symlinks=False):
                            shutil.rmtree(e.path, ignore_errors=True)
                        else:
                            with contextlib.suppress(OSError):
                                os.unlink(e.path)
        raise


class Output:
    """One checked output path (see :func:`output`)."""

    def __init__(self, path: str | os.PathLike, inputs: Iterable = (), what: str = "output",
                 suffix: str | None = None):
        self.what = what
        self.path = check_output(path, inputs=inputs, what=what, suffix=suffix)
        self.written = False

    def write(self, write_fn: Callable, mode: str = "wb") -> Path:
        """:func:`atomic_write` to this output."""
        atomic_write(self.path, write_fn, mode)
        self.written = True
        return self.path

    def write_bytes(self, data: bytes) -> Path:
        return self.write(lambda fh: fh.write(data))

    def write_text(self, text: str) -> Path:
        return self.write_bytes(text.encode("utf-8"))

    def __fspath__(self) -> str:
        return os.fspath(self.path)

    def __str__(self) -> str:
        return str(self.path)


@contextlib.contextmanager
def output(path: str | os.PathLike, inputs: Iterable = (), what: str = "output", suffix: str | None = None):
    """Check ``path`` now (:func:`check_output`) and yield an :class:`Output` to write it once the
    work is done; a ``with`` body that raises leaves nothing (stale temp files of the output are
    removed on entry)."""
    out = Output(path, inputs=inputs, what=what, suffix=suffix)
    try:
        yield out
    finally:
        clean_stale_temps(out.path)


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike, what: str = "this folder", hint: str = ""):
    """Hold an exclusive lock on ``folder`` (created if missing) for the ``with`` body.

    The lock is ``folder/.neurodob.lock`` holding the owner's PID and host, locked with a POSIX record
    lock (``fcntl.lockf``): the kernel releases it when the owner exits in any way, SIGKILL included,
    and fork children (pool workers) do not inherit it, so a stale lock from a dead process is simply
    taken over. A second holder is refused with one :class:`OutputError` line naming the folder and
    the owner's PID. Within one process the lock is re-entrant (a nested ``folder_lock`` of the same
    folder holds nothing more).
    """
    import fcntl
    import json
    import socket

    folder = Path(folder)
    lock_path = folder / LOCK_FILE
    key = os.path.realpath(lock_path)
    if key in _HELD:  # this process holds it already (a sweep runs its jobs under its own lock)
        yield lock_path
        return
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o644)
    except OSError as exc:
        raise OutputError(f"cannot lock ({os_cause(exc)})", file=folder) from None
    try:
        try:
            fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EACCES, errno.EAGAIN):
                raise OutputError(f"cannot lock ({os_cause(exc)})", file=folder) from None
            owner = _read_owner(fd)
            raise OutputError(f"in use by {what} (PID {owner.get('pid', '?')} on {owner.get('host', '?')}, "
                              f"since {owner.get('since', '?')}){hint}", file=folder) from None
        import time

        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "since": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime())}
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        except OSError as exc:   # a full disk: the owner's note cannot be written, nor will the outputs
            raise OutputError(f"cannot write the lock's owner ({os_cause(exc)})", file=lock_path) from None
        _HELD.add(key)
        try:
            yield lock_path
        finally:
            _HELD.discard(key)
            with contextlib.suppress(OSError):
                os.ftruncate(fd, 0)
    finally:
        os.close(fd)  # releases the lock (POSIX locks go with any close of the file in this process)


_HELD: set[str] = set()  # lock files this process holds (a nested folder_lock on one of them is a no-op)


def _read_owner(fd: int) -> dict:
    import json

    try:
        data = json.loads(os.pread(fd, 4096, 0).decode("utf-8", "replace") or "{}")
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def finite_json(obj):
    """``obj`` with every non-finite float (NaN, inf) replaced by None (JSON ``null``), recursively."""
    import math

    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_json(v) for v in obj]
    if hasattr(obj, "item") and getattr(obj, "ndim", 1) == 0:  # numpy scalars
        return finite_json(obj.item())
    return obj


def json_text(obj, **kw) -> str:
    """Strict JSON of ``obj`` for the command line's ``--json``: never ``NaN`` or ``Infinity``
    (non-finite numbers become ``null``)."""
    import json

    return json.dumps(finite_json(obj), allow_nan=False, **kw)
