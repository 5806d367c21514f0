"""Packaging metadata lives in pyproject.toml; this file only ships ``dreamer_lvs_worlds.pth``
into site-packages (wheels and editable installs alike), so that ``gymnasium.make("worlds/...")``
works without ``import worlds`` (see ``dreamer_lvs/gym_plugin.py``)."""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

PTH = "dreamer_lvs_worlds.pth"


class BuildPyWithPth(build_py):
    """``build_py`` that also puts the ``.pth`` file at the root of the installed tree."""

    def run(self):
        super().run()
        # An editable wheel is assembled from install_lib; a normal wheel from build_lib.
        root = self.get_finalized_command("install").install_lib if self.editable_mode else None
        self.copy_file(PTH, str(Path(root or self.build_lib) / PTH))


setup(cmdclass={"build_py": BuildPyWithPth})
