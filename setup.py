"""The build step that puts the repository's FMU sources, component records, system files,
scenarios and sweep specs into the package as ``uvms_fmu/_data/`` (everything else is in
pyproject.toml).

The repository keeps them in the top-level ``fmus/`` and ``scenarios/`` (the design's layout);
an installed package finds them in ``uvms_fmu/_data/`` (``uvms_fmu/app/paths.py``). The files
are copied into the build folder only, never into the checkout; an editable install
(``pip install -e .``) copies nothing: it reads the checkout's folders. MANIFEST.in puts the same
files into the sdist, so a wheel built from the sdist carries them too.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
#: the package data taken from the repository's top level (globs relative to it); MANIFEST.in lists the same
DATA = (
    "fmus/components.toml",
    "fmus/systems/*.toml",
    "fmus/*/component.toml",
    "fmus/*/*.py",
    "fmus/*/README.md",
    "scenarios/*.toml",
    "scenarios/*/*.toml",
)


def data_files(root: Path = ROOT) -> list[Path]:
    """The files of :data:`DATA` under ``root``, relative to it."""
    out = set()
    for pattern in DATA:
        out.update(p.relative_to(root) for p in root.glob(pattern) if p.is_file() and "__pycache__" not in p.parts)
    return sorted(out)


class build_py_with_data(build_py):
    """build_py, then the repository's fmus/ and scenarios/ files copied to uvms_fmu/_data/."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads the checkout's fmus/ and scenarios/
        dest = Path(self.build_lib) / "uvms_fmu" / "_data"
        shutil.rmtree(dest, ignore_errors=True)
        files = data_files()
        if not any(f.as_posix() == "fmus/components.toml" for f in files):
            raise SystemExit(f"setup.py: {ROOT}/fmus/components.toml not found: the package data is missing")
        for rel in files:
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, dest / rel)


setup(cmdclass={"build_py": build_py_with_data})
