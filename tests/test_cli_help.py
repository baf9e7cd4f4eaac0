"""Every command of pyproject.toml answers --help with its usage and exit 0 (the contract,
docs/conventions.md).  Outside a test, `simulate-accordion --help` once exited 3: a help text
with a bare '%' (2026-12-14, --seeds; argparse formats help with %)."""

import importlib
import tomllib
from pathlib import Path

import pytest

SCRIPTS = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]["scripts"]


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_every_command_answers_help(name, capsys):
    module, func = SCRIPTS[name].split(":")
    main = getattr(importlib.import_module(module), func)
    assert main(["--help"]) == 0
    cap = capsys.readouterr()
    assert cap.out.startswith("usage:") and name in cap.out.splitlines()[0] and "error" not in cap.err
