"""Byte-reproducible, atomic file writing.

``numpy.savez`` stamps the current time into its zip entries, so two identical
calls give different bytes; :func:`write_npz` writes the same format with a
fixed timestamp.

:func:`atomic_path` is the project's one way to write a file or a directory so
that a killed run never leaves a half-written one under its real name: the
writer fills a hidden temporary sibling, which is renamed over the target only
when the writer returns, and deleted when it raises.  Text, shapes, meshes,
checkpoints, curves and the report all go through it.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import secrets
import shutil
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

_EPOCH = (1980, 1, 1, 0, 0, 0)
TEMP_MARK = ".tmp"  # every temporary name starts with '.' and holds this, so leftovers can be found


def write_npz(path: Path, **arrays: np.ndarray) -> None:
    """Write ``arrays`` as an uncompressed ``.npz`` whose bytes depend only on the data."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as zf:
        for name in sorted(arrays):
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.ascontiguousarray(arrays[name]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_EPOCH)
            info.external_attr = 0o644 << 16
            zf.writestr(info, buffer.getvalue())


def dumps_json(obj: Any) -> str:
    """Stable JSON text (sorted keys, trailing newline)."""
    return json.dumps(obj, indent=2, sort_keys=True) + "\n"


def read_json(path: Path, missing: Any = None, fix: str = "") -> Any:
    """The JSON value stored at ``path``; ``missing`` when there is no such file.

    ValueError naming the file, on one line, when it is not valid JSON (``fix`` is appended: what to do).
    """
    path = Path(path)
    if not path.is_file():
        return missing
    try:
        return json.loads(path.read_text())
    except ValueError as exc:  # UnicodeDecodeError included
        raise ValueError(f"{path}: not valid JSON ({' '.join(str(exc).split())}){fix}") from None


def is_temporary(name: str) -> bool:
    """Whether ``name`` is one of :func:`atomic_path`'s temporary names."""
    return name.startswith(".") and TEMP_MARK in name


def temporary_sibling(path: Path) -> Path:
    """A fresh hidden name next to ``path`` that ends with ``path``'s own suffix.

    The suffix stays last so writers that pick a format from it (mesh exporters,
    ``savefig``) write the right one; the random part keeps concurrent writers apart.
    """
    return path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}{TEMP_MARK}{path.suffix}")


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_path(path: Path, mode: int | None = None, directory: bool = False) -> Iterator[Path]:
    """Yield a temporary sibling of ``path`` to write; rename it over ``path`` if the block succeeds.

    The temporary is created up front (an empty file, or an empty directory with
    ``directory=True``) with the permissions an ordinary ``open``/``mkdir`` gives
    (``0o666``/``0o777`` less the umask), so the published file is as readable as
    one written in place; ``mode`` sets them explicitly instead.  On any exception,
    or a ``KeyboardInterrupt``, the temporary is deleted and ``path`` is untouched.
    A directory target that exists is replaced as a whole.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_sibling(path)
    if directory:
        tmp.mkdir()
    else:
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    try:
        if mode is not None:
            tmp.chmod(mode)
        yield tmp
        if directory and path.exists():
            shutil.rmtree(path)  # os.replace cannot move a directory over a non-empty one
        os.replace(tmp, path)
    except BaseException:
        _remove(tmp)
        raise


def write_text_atomic(path: Path, text: str, mode: int | None = None) -> None:
    """Write ``text`` to ``path`` through :func:`atomic_path`."""
    with atomic_path(path, mode) as tmp:
        tmp.write_text(text)


def atomic_dir(final: Path) -> contextlib.AbstractContextManager[Path]:
    """Yield a temporary directory that is renamed to ``final`` only if the block succeeds."""
    return atomic_path(final, directory=True)


_WRITER = re.compile(r"\.(\d+)-[0-9a-f]{8}" + re.escape(TEMP_MARK))


def _writer_alive(name: str) -> bool:
    """Whether the process that named a temporary ``name`` may still be writing it."""
    found = _WRITER.search(name)
    if found is None:
        return False  # an older naming without the writer's pid: nobody can still own it
    pid = int(found.group(1))
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # alive, someone else's
    return not _zombie(pid)


def _zombie(pid: int) -> bool:
    """Whether ``pid`` has exited but is not reaped yet (a killed writer looks alive to ``kill(pid, 0)``)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False  # no procfs: trust kill()
    return stat[stat.rindex(")") + 2:].startswith(("Z", "X"))


def remove_stale_temporaries(directory: Path, recursive: bool = False) -> int:
    """Delete the temporaries a killed run left in ``directory`` (and below, if ``recursive``); return how many.

    A temporary whose writer is still running (another process on the same folder) is left alone.
    """
    removed = 0
    if not directory.is_dir():
        return 0
    for child in directory.iterdir():
        if is_temporary(child.name):
            if not _writer_alive(child.name):
                _remove(child)
                removed += 1
        elif recursive and child.is_dir() and not child.is_symlink():
            removed += remove_stale_temporaries(child, recursive=True)
    return removed
