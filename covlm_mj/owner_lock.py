"""Owner locks: an exclusive flock on a file that names the process holding it (pid, host, start time,
command), so that a second process is refused with one line saying who has it.

The kernel drops a flock when its process dies, however it dies (SIGKILL, out of memory; a lost NFS
client when its lease runs out), so a file left behind never blocks a later owner. The holder unlinks the
file while it still holds it, and a new owner checks that the file it locked is the one on disk, so no
two processes can each hold a lock on a different copy. On a file system that cannot lock files at all,
the block runs unguarded with a warning. The run directory's trainer (`training.rundir.run_lock`) and
the sweep of an output folder (`experiments.sweep.sweep_lock`) are the two owners.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shlex
import socket
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

#: Locks this process holds re-entrantly: lock file -> [descriptor, depth].
_HELD: dict[str, list[int]] = {}
_NO_LOCKS = (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL)


def held() -> list[str]:
    """The lock files this process holds re-entrantly now (tests read it: nothing left held)."""
    return list(_HELD)


def owner_record() -> str:
    """This process as the lock file holds it (JSON: pid, host, started, command cut to 120 characters)."""
    command = shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv and sys.argv[0] else ""
    if len(command) > 120:
        command = command[:117] + "..."
    started = time.strftime("%Y-%m-%d %H:%M:%S %z")
    return json.dumps(
        {"pid": os.getpid(), "host": socket.gethostname(), "started": started, "command": command}
    )


def read_owner(fd: int) -> dict | None:
    """The holder's record (pid and host checked), or None when it has not written it yet."""
    try:
        owner = json.loads(os.pread(fd, 4096, 0).decode("utf-8", "replace"))
        return {**owner, "pid": int(owner["pid"]), "host": str(owner["host"])}
    except (OSError, ValueError, KeyError, TypeError):
        return None


def describe(owner: dict) -> str:
    """'pid P on host H, since S[, running: C]' of an owner record."""
    ran = f", running: {owner['command']}" if owner.get("command") else ""
    return f"pid {owner['pid']} on host {owner['host']}, since {owner.get('started', '?')}{ran}"


def _same_file(path: Path, fd: int) -> bool:
    try:
        on_disk, mine = os.stat(path), os.fstat(fd)
    except FileNotFoundError:
        return False
    return (on_disk.st_dev, on_disk.st_ino) == (mine.st_dev, mine.st_ino)


def _acquire(lock: Path, refusal: Callable[[dict | None], Exception]) -> int:
    for _ in range(20):
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            error = refusal(read_owner(fd))
            os.close(fd)
            raise error from None
        except OSError as err:
            if err.errno not in _NO_LOCKS:
                os.close(fd)
                raise
            warnings.warn(
                f"{lock}: the file system cannot lock files ({err.strerror}); nothing stops a second owner",
                stacklevel=4,
            )
            return fd
        if _same_file(lock, fd):  # else the previous owner unlinked it as it let go: lock the new one
            os.ftruncate(fd, 0)
            os.pwrite(fd, owner_record().encode(), 0)
            return fd
        os.close(fd)
    raise OSError(errno.EAGAIN, f"{lock}: its lock file keeps being replaced")


@contextlib.contextmanager
def owner_lock(
    lock: Path | str, refusal: Callable[[dict | None], Exception], reentrant: bool = False
) -> Iterator[None]:
    """Hold `lock` for the block. Held by another process: raise `refusal(its record, or None if it has
    not written it yet)`. `reentrant`: a nested hold by this process passes (else it is refused too).
    Opening the file can raise OSError (FileNotFoundError: no such folder)."""
    lock = Path(os.path.abspath(lock))
    key = str(lock)
    if reentrant and key in _HELD:
        _HELD[key][1] += 1
        try:
            yield
        finally:
            _HELD[key][1] -= 1
        return
    fd = _acquire(lock, refusal)
    if reentrant:
        _HELD[key] = [fd, 1]
    try:
        yield
    finally:
        if reentrant:
            del _HELD[key]
        with contextlib.suppress(OSError):  # unlinked while held: nobody can lock the old file after us
            if _same_file(lock, fd):
                os.unlink(lock)
        os.close(fd)
