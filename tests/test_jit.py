"""The compiled code is cached beside its module only, never in a fallback folder."""

from __future__ import annotations

from pathlib import Path

from numba.core.caching import NullCache

from matec.search import layered
from matec.search.jit import cache_beside, compiled


def _function_from(path: Path):  # noqa: ANN202 - a plain function "defined" in that file
    namespace: dict = {}
    exec(compile("def f(x):\n    return x + 1\n", str(path), "exec"), namespace)  # noqa: S102
    return namespace["f"]


def test_a_module_folder_that_cannot_hold_a_cache_means_no_cache(tmp_path: Path) -> None:
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("a file where the module's folder would be")
    function = _function_from(blocker / "module.py")
    assert not cache_beside(function)
    kernel = compiled(function)
    assert kernel(1) == 2  # compiled all the same, only not cached anywhere
    assert isinstance(kernel._cache, NullCache)


def test_the_projects_kernels_are_cached_beside_their_module() -> None:
    folder = Path(layered.__file__).parent / "__pycache__"
    assert cache_beside(layered.advance.py_func)
    assert Path(layered.advance._cache._cache_path) == folder
