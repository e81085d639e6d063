"""Files replaced all or nothing: a Ctrl-C, a kill or a crash while a tool writes its outputs
leaves the old file or the new one, never half of one.

The new content goes to a temporary file beside the target (same file system), is flushed to
disk and renamed over the target (``os.replace``, atomic on POSIX), with the stop signals held
off meanwhile (:func:`heli_common.system.shutdown.deferred_interrupt`). A params overlay cut in two
would otherwise load as another set of gains, or not load, the next time.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from heli_common.system.shutdown import deferred_interrupt

__all__ = ['replacing', 'write_text', 'write_bytes']


@contextmanager
def replacing(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path to write ``path``'s new content to; on a clean exit of the block
    it replaces ``path``, on an exception it is removed and ``path`` is left as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with deferred_interrupt():
        fd, tmp = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.part', dir=path.parent)
        os.close(fd)
        try:
            yield Path(tmp)
            with open(tmp, 'rb+') as f:
                os.fsync(f.fileno())
            os.chmod(tmp, path.stat().st_mode & 0o777 if path.exists() else 0o644)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Replace ``path`` with ``data``, all or nothing."""
    with replacing(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Replace ``path`` with ``text`` (UTF-8), all or nothing."""
    return write_bytes(path, text.encode('utf-8'))
