"""Keep numba's on-disk cache honest across modules.

numba's ``cache=True`` keys a cached function on the source file that defines it, not on the files
of the numba functions it calls and compiles in. After an edit of, say, ``vortex_kernels.py``, the
cached machine code of ``vortex_strips.py`` still holds the old kernels (wrong results, or a crash
if an array layout changed). Each module whose numba functions call another module's calls
:func:`invalidate_stale_cache` at import: it hashes the dependencies' sources and drops the module's
own cache files when the hash differs from the one stored beside them.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["invalidate_stale_cache"]


def invalidate_stale_cache(module_file: str, dependencies: tuple[str, ...]) -> None:
    """Delete ``module_file``'s numba cache files if any dependency source changed since they were made.

    module_file: the caller's ``__file__``; dependencies: its numba dependencies' ``__file__`` paths.
    Any error (read-only install, missing folder) leaves the cache alone.
    """
    try:
        src = Path(module_file)
        cache = src.parent / "__pycache__"
        digest = hashlib.sha256()
        for dep in dependencies:
            digest.update(Path(dep).read_bytes())
        tag = digest.hexdigest()
        stamp = cache / f"{src.stem}.deps"
        if stamp.is_file() and stamp.read_text().strip() == tag:
            return
        cache.mkdir(exist_ok=True)
        for f in cache.glob(f"{src.stem}.*.nb[ic]"):
            f.unlink()
        stamp.write_text(tag + "\n")
    except OSError:
        pass
