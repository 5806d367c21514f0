"""Shared fixtures: an in-process runner for the command line."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from dreamer_lvs import cli


@pytest.fixture
def run_cli(capsys) -> Callable[[list[str]], tuple[int, str, str]]:
    """Run ``dreamer_lvs.cli.main(argv)`` in-process; return ``(exit code, stdout, stderr)``.

    argparse errors and ``--help`` leave through ``SystemExit``; its code is returned.
    """

    def run(argv: list[str]) -> tuple[int, str, str]:
        capsys.readouterr()  # drop anything printed before
        try:
            code = cli.main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        out, err = capsys.readouterr()
        return code, out, err

    return run
