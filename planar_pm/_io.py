"""Atomic writes: a temporary file in the target's directory, then a rename.

The temporary file is named ``.<target>.planar_pm-partial-XXXX<suffix>``
(hidden, recognisable); one left behind by a killed process is removed by
the next write of the same target once it is older than
:data:`STALE_SECONDS`. The file written gets the user's umask, not
``mkstemp``'s private 0600.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

#: Age [s] after which a partial file of ours is taken as left by a dead writer.
STALE_SECONDS = 600.0
_MARK = ".planar_pm-partial-"


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _remove_stale(path: Path) -> None:
    now = time.time()
    for old in path.parent.glob(f".{path.name}{_MARK}*"):
        with contextlib.suppress(OSError):
            if now - old.stat().st_mtime > STALE_SECONDS:
                old.unlink()


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    On an exception the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}{_MARK}", suffix=suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, _umask_mode())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def read_text(path: str | Path, error: Callable[[str], Exception]) -> str:
    """The UTF-8 text of ``path``, or ``error(reason)`` raised for what a user can mistype.

    A folder, a file that cannot be read (permissions, I/O) and content that
    is not UTF-8 text (a binary file) each get their reason in words.

    Args:
        path: The file to read.
        error: Makes the library's exception from a reason (e.g.
            ``lambda why: UrdfError(str(path), why)``).
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except IsADirectoryError:
        raise error("is a folder, not a file") from None
    except PermissionError:
        raise error("permission denied") from None
    except OSError as exc:
        raise error(f"cannot be read ({exc.strerror or exc})") from None
    if b"\x00" in data:
        raise error("is a binary file, not text") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"is not UTF-8 text (byte {data[exc.start]:#04x} at offset {exc.start})"
        ) from None
