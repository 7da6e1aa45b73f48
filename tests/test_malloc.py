"""bpcsp._malloc: the command line keeps freed frame-sized buffers (glibc mallopt)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

_CODE = ("import bpcsp._malloc as m; a = m.keep_freed_memory(); b = m.keep_freed_memory(); "
         "print(a, b)")


def _run(env_extra):
    env = {**os.environ, **env_extra}
    out = subprocess.run([sys.executable, "-c", _CODE], capture_output=True, text=True,
                         env=env, timeout=60, check=True)
    return out.stdout.split()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc only")
def test_applied_once_per_process_on_glibc():
    import platform

    if platform.libc_ver()[0] != "glibc":
        pytest.skip("not glibc")
    assert _run({}) == ["True", "True"]


def test_switched_off_by_the_environment():
    assert _run({"BPCSP_MALLOC": "0"}) == ["False", "False"]


def test_the_command_line_applies_it(monkeypatch):
    import bpcsp._malloc as m
    from bpcsp.cli import main

    calls = []
    monkeypatch.setattr(m, "keep_freed_memory", lambda: calls.append(1) or True)
    with pytest.raises(SystemExit):
        main(["--help"])
    assert calls == [1]
