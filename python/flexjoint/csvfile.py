"""CSV files of long logs, written one block of rows at a time.

Stacking a whole log into one table before writing it doubled the memory of a long run (a
2 x 10^7-row log is 2.1 GB, and so was its stacked copy); a block of rows at a time, the text is
the same, byte for byte, and the memory beyond the columns stays at one block.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .files import staged
from .progress import is_callback, progress_bar

#: Rows formatted per block: 2^16 rows of 13 columns are 6.8 MB of float64, little beside a
#: long log, and enough rows that the per-block cost does not count.
BLOCK_ROWS = 1 << 16
#: How np.savetxt formats each value.
FORMAT = "%.10g"


def write_columns(path: str | Path, columns: dict[str, np.ndarray], header: str, progress=None,
                  block_rows: int = BLOCK_ROWS) -> Path:
    """Writes equal-length ``columns`` as comma-separated rows under the line ``header`` (none
    if empty), each value ``%.10g``: the text ``np.savetxt`` gives for the stacked table.

    The file appears whole or not at all (:func:`flexjoint.files.staged`). ``progress`` as in
    :mod:`flexjoint.progress`: a bar (in rows) once the writing has taken a second, on a terminal.
    """
    path = Path(path)
    arrays = list(columns.values())
    rows = len(arrays[0]) if arrays else 0
    bar = progress_bar(progress, rows, unit="row", desc=f"writing {path.name}") if rows else None
    try:
        with staged(path.parent) as stage, open(stage / path.name, "w", encoding="utf-8") as file:
            if header:
                file.write(header + "\n")
            for start in range(0, rows, block_rows):
                block = np.column_stack([a[start:start + block_rows] for a in arrays])
                np.savetxt(file, block, delimiter=",", fmt=FORMAT)
                _report(progress, bar, start + len(block), rows)
    finally:
        if bar is not None:
            bar.close()
    return path


def _report(progress, bar, done: int, total: int) -> None:
    if bar is not None:
        bar.update(done - bar.n)
    elif is_callback(progress):
        progress(done, total)
