"""Write files so that a crash never leaves a partial file under the final name.

The temporary file is created with mode 0666 and the kernel applies the umask (and a
default ACL of the folder), as for any file a program creates: tempfile.mkstemp would
give 0600 whatever the user asked for."""
from __future__ import annotations

import os
import secrets
from pathlib import Path

from .errors import EngineModelError


def _create(folder: Path, name: str) -> tuple[int, str]:
    """A new file beside the final one (O_EXCL: never someone else's), open for writing."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    while True:
        tmp = os.path.join(folder, f".{name}.{secrets.token_hex(4)}.tmp")
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue


def _open_beside(path: Path) -> tuple[int, str]:
    folder = path.parent if str(path.parent) else Path(".")
    try:
        if path.is_dir():
            raise IsADirectoryError(21, os.strerror(21))
        return _create(folder, path.name)
    except OSError as exc:
        raise EngineModelError(f"cannot write '{path}': {exc.strerror or exc}") from None


def check_writable(path: Path) -> None:
    """Raise now, with the message write_bytes would give, if ``path`` could not be written
    (no folder, a read-only or foreign one, a folder of that name): before a long
    computation rather than after it."""
    handle, tmp = _open_beside(Path(path))
    os.close(handle)
    os.unlink(tmp)


def write_bytes(path: Path, data: bytes) -> None:
    path = Path(path)
    handle, tmp = _open_beside(path)
    try:
        with os.fdopen(handle, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise EngineModelError(f"cannot write '{path}': {exc.strerror or exc}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text(path: Path, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))
