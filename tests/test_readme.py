"""The README's Python examples run as written: every ```python block of README.md, in order,
in one fresh interpreter started in the repository root (as a user who copied them would), must
exit 0 and leave the repository's tracked and untracked files as they were (examples write
outside the repository)."""

import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def _status() -> str:
    r = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=all"], cwd=REPO, capture_output=True, text=True
    )
    return r.stdout if r.returncode == 0 else ""


def test_readme_has_python_examples():
    blocks = python_blocks((REPO / "README.md").read_text(encoding="utf-8"))
    assert len(blocks) >= 1
    assert any("scenario.reference" in b and "simulate(" in b for b in blocks)


def test_readme_python_examples_run_as_written():
    code = "\n\n".join(python_blocks((REPO / "README.md").read_text(encoding="utf-8")))
    before = _status()
    r = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    # the example prints the pitch difference to the reference: the default coupling's 5 s error
    # (docs/coupling.md: within 5e-7 rad at 10 ms over 60 s), so it is a real comparison
    m = re.search(r"max pitch difference: (\S+) rad", r.stdout)
    assert m and 0 < float(m.group(1)) < 5e-7, r.stdout
    assert "coupling.tau_manipulator.M" in r.stdout
    assert _status() == before, "the README examples left files in the repository"
