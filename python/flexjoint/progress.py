"""Progress bars for long work (a batch, a long run, a large CSV): one rule for all of them.

``progress=None`` (the default everywhere) shows a tqdm bar once the work has taken a second,
and only where a bar can be drawn: on a terminal, or as a widget in a notebook. Redirected to a
file or a pipe, a bar would fill the log with carriage-return fragments, so it stays off there.
``True`` always shows one, ``False`` never; a callable ``progress(done, total)`` is called
instead of a bar.
"""

from __future__ import annotations

import sys

#: Seconds the work runs before its bar appears (``progress=None``): short work shows none.
DELAY_S = 1.0


def is_callback(progress) -> bool:
    """True if ``progress`` is a function to call rather than a bar setting."""
    return callable(progress) and not isinstance(progress, bool)


def _bars_can_be_drawn() -> bool:
    """stderr is a terminal, or tqdm draws widgets (a Jupyter notebook)."""
    isatty = getattr(sys.stderr, "isatty", None)
    if isatty is not None and isatty():
        return True
    try:
        # tqdm.auto first: it imports tqdm.autonotebook without the warning that one gives alone.
        from tqdm import auto, autonotebook, std  # noqa: F401
    except ImportError:
        return False
    return autonotebook.tqdm is not std.tqdm


def progress_bar(progress, total: int, unit: str, desc: str):
    """A tqdm bar for ``total`` units of work, or None when ``progress`` asks for none (see
    the module doc); the caller updates and closes it."""
    if progress is False or is_callback(progress):
        return None
    if progress is None and not _bars_can_be_drawn():
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit=unit, desc=desc, delay=0.0 if progress else DELAY_S, leave=False, disable=False)
