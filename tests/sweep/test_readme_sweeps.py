"""The README's sweeps run as written, in the order it gives them, from one folder: no example finds
the results file of an earlier one ("already exists: add --resume"), and git ignores them."""

from __future__ import annotations

import fnmatch
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def readme_sweeps() -> list[list[str]]:
    """Every ``rbt sweep ...`` command of the README's code blocks, in order, as words."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    out = []
    for block in re.findall(r"```[a-z]*\n(.*?)```", text, re.S):
        for line in block.splitlines():
            line = line.removeprefix("$ ").strip()
            if line.startswith("rbt sweep "):
                out.append(shlex.split(line, comments=True))
    return out


def target(words: list[str]) -> str:
    """The results file a sweep writes: ``--out``, else SCENARIO-NAME.sweep.sqlite here."""
    for i, word in enumerate(words):
        if word in ("--out", "-o"):
            return words[i + 1]
    return f"{Path(words[2]).stem}.sweep.sqlite"


def test_each_readme_sweep_writes_a_results_file_of_its_own() -> None:
    sweeps = readme_sweeps()
    assert len(sweeps) >= 3
    seen: dict[str, list[str]] = {}
    for words in sweeps:
        out = target(words)
        assert out not in seen or "--resume" in words, (
            f"{shlex.join(words)} finds {shlex.join(seen[out])}'s {out}"
        )
        seen[out] = words


def test_results_files_are_ignored_by_git_here_and_in_a_task_of_ones_own(tmp_path: Path) -> None:
    scaffold = (ROOT / "rbt_cli" / "scaffold" / "gitignore").read_text(encoding="utf-8").split()
    for words in readme_sweeps():
        if "--out" not in words:
            assert any(fnmatch.fnmatch(target(words), p) for p in scaffold)
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    for words in readme_sweeps():
        if "--out" not in words:  # the default name, in the checkout's root
            done = subprocess.run(["git", "check-ignore", "-q", target(words)], cwd=ROOT, check=False)
            assert done.returncode == 0, f"{target(words)} is not ignored by git"
