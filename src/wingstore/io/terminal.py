"""Progress bars only where someone watches: on a terminal.

A bar drawn into a file or a pipe (a batch job's log, ``2> err.txt``, a notebook's captured
stream) is a screenful of carriage returns, so :func:`progress_bar` is disabled unless
standard error is a terminal, whatever the caller asked for.
"""

from __future__ import annotations

import sys

__all__ = ["stderr_is_terminal", "progress_bar"]


def stderr_is_terminal() -> bool:
    """Whether ``sys.stderr`` is an interactive terminal (``False`` when it is closed, replaced or redirected)."""
    stream = sys.stderr
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def progress_bar(total: int, desc: str, enabled: bool = True, **kwargs):
    """A ``tqdm`` bar on stderr, disabled unless ``enabled`` and stderr is a terminal."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=not (enabled and stderr_is_terminal()), leave=False, **kwargs)
