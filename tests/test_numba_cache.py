"""Cross-module numba cache invalidation (numba keys a cache on the defining file only)."""

from fmav_mujoco._numba_cache import invalidate_stale_cache


def test_cache_files_go_when_a_dependency_changes(tmp_path):
    mod = tmp_path / "user.py"
    dep = tmp_path / "kernels.py"
    mod.write_text("x = 1\n")
    dep.write_text("def k(): return 1\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    files = [cache / "user.f-10.py311.nbi", cache / "user.f-10.py311.1.nbc"]
    other = cache / "kernels.k-1.py311.nbi"
    for f in files + [other]:
        f.write_bytes(b"cached")
    invalidate_stale_cache(str(mod), (str(dep),))  # first sight: no stamp, drop to be safe
    assert not any(f.exists() for f in files) and other.exists()
    for f in files:
        f.write_bytes(b"cached")
    invalidate_stale_cache(str(mod), (str(dep),))  # unchanged dependency: keep
    assert all(f.exists() for f in files)
    dep.write_text("def k(): return 2\n")
    invalidate_stale_cache(str(mod), (str(dep),))  # changed: drop the module's own cache only
    assert not any(f.exists() for f in files) and other.exists()
