"""Output files that appear whole or not at all.

A run interrupted by Ctrl-C, or failing half-way, must not leave half-written files behind,
nor a folder where some files are new and others from the previous run. Everything a command
writes goes first into a staging folder inside its output folder and is moved into place, file
by file with ``os.replace`` (atomic on one file system), only when all of it has been written.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def staged(out: str | Path):
    """Yields a staging folder for the files meant for folder ``out`` (same relative paths).

    When the block ends normally, each file moves to ``out``, replacing the file of that name;
    when it raises (KeyboardInterrupt included), the staged files are deleted, and so is ``out``
    if this created it and it is left empty.
    """
    out = Path(out)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".flexjoint-partial-", dir=out))
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if created:
            _remove_if_empty(out)
        raise
    _move_into(stage, out)


def _move_into(stage: Path, out: Path) -> None:
    for source in sorted(p for p in stage.rglob("*") if p.is_file()):
        target = out / source.relative_to(stage)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(source, target)
    shutil.rmtree(stage)


def _remove_if_empty(folder: Path) -> None:
    try:
        folder.rmdir()
    except OSError:  # not empty: someone else's files are in it
        pass


def write_text(path: str | Path, text: str) -> Path:
    """Writes ``text`` to ``path`` whole or not at all (see :func:`staged`)."""
    path = Path(path)
    with staged(path.parent) as stage:
        (stage / path.name).write_text(text, encoding="utf-8")
    return path
