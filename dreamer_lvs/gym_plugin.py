"""Gymnasium ids without an import: ``gymnasium.make("worlds/CliffWalking-v0")`` works in any
Python of an environment where dreamer-lvs is installed.

Gymnasium 0.26-0.29 loaded the ``gymnasium.envs`` entry points of installed packages; this
project declares :func:`worlds.register` there (``pyproject.toml``). Gymnasium 1.x no longer
reads them, so the install also ships ``dreamer_lvs_worlds.pth``, which calls :func:`install`
at interpreter start-up. It imports nothing heavy: it waits for ``gymnasium`` to be imported,
then registers the worlds (ids and entry points only; no world module is loaded).
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys


class _RegisterAfterGymnasium(importlib.abc.MetaPathFinder):
    """Finds nothing itself; wraps the loader of ``gymnasium`` to register the worlds once
    the package has been executed."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        for finder in sys.meta_path:
            if spec is not None:
                break
            spec = finder.find_spec(name, path, target) if hasattr(finder, "find_spec") else None
        if spec is None or spec.loader is None:
            return spec
        exec_module = spec.loader.exec_module

        def exec_then_register(module):
            exec_module(module)
            try:
                import worlds

                worlds.register()
            except Exception:  # a broken install must not break gymnasium itself
                pass

        spec.loader.exec_module = exec_then_register
        return spec


def install() -> None:
    """Register the worlds as soon as ``gymnasium`` is imported (now, if it already is)."""
    if "gymnasium" in sys.modules:
        import worlds

        worlds.register()
    elif not any(isinstance(f, _RegisterAfterGymnasium) for f in sys.meta_path):
        sys.meta_path.insert(0, _RegisterAfterGymnasium())
