"""Where the package's files are, in a checkout and in an installed package alike: one resolver.

The repository keeps the FMU sources with their component records and system files in the
top-level ``fmus/`` and the scenarios and sweep specs in ``scenarios/`` (the layout the design
fixes). A wheel or sdist carries copies of both as package data, ``uvms_fmu/_data/fmus/`` and
``uvms_fmu/_data/scenarios/`` (copied there at build time by ``setup.py``; never edited). This
module finds them by name in either layout:

* a **checkout** (or an editable install of one): ``uvms_fmu/`` has the repository's
  ``pyproject.toml`` and ``fmus/components.toml`` beside it; the sources are read from, and the
  built FMUs land in, the repository's ``fmus/`` (as before);
* an **installed** package (site-packages, maybe read-only): the sources are read from
  ``uvms_fmu/_data/``; the built FMUs land in a user cache folder,
  ``$XDG_CACHE_HOME/uvms_fmu/fmus/<version>-<hash>/`` (default ``~/.cache``; the temporary
  folder where that is not writable), the hash being that of the installed package's code and
  FMU sources, so two installs never share or overwrite each other's FMUs and a changed install
  builds afresh.

``UVMS_FMU_DIR`` (an environment variable) names another folder for the built FMUs in both
layouts; ``uvms build --out`` writes one build anywhere.

| name | checkout | installed |
|---|---|---|
| :data:`PACKAGE` | ``<repo>/uvms_fmu`` | ``site-packages/uvms_fmu`` |
| :data:`REPO` | ``<repo>`` | ``None`` |
| :data:`SOURCE_DIR` (FMU sources, component records) | ``<repo>/fmus`` | ``uvms_fmu/_data/fmus`` |
| :data:`SYSTEM_DIR` (system files) | ``<repo>/fmus/systems`` | ``uvms_fmu/_data/fmus/systems`` |
| :data:`SCENARIO_DIR` (scenarios, ``sweeps/``) | ``<repo>/scenarios`` | ``uvms_fmu/_data/scenarios`` |
| :data:`FMU_DIR` (built FMUs, SSP files; writable) | ``<repo>/fmus`` | ``~/.cache/uvms_fmu/fmus/<version>-<hash>`` |
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

from uvms_fmu import __version__
from uvms_fmu.errors import OutputPathError

#: the uvms_fmu package folder
PACKAGE = Path(__file__).resolve().parents[1]
#: the package data folder of an installed package (filled by setup.py's build step)
DATA_DIR = PACKAGE / "_data"
#: the environment variable that names the folder of the built FMUs
FMU_DIR_ENV = "UVMS_FMU_DIR"


def _checkout() -> Path | None:
    root = PACKAGE.parent
    if (root / "pyproject.toml").is_file() and (root / "fmus" / "components.toml").is_file():
        return root
    return None


#: the repository root of a checkout, or None for an installed package
REPO = _checkout()
_DATA_ROOT = REPO if REPO is not None else DATA_DIR
SOURCE_DIR = _DATA_ROOT / "fmus"
SYSTEM_DIR = SOURCE_DIR / "systems"
SCENARIO_DIR = _DATA_ROOT / "scenarios"
SWEEP_DIR = SCENARIO_DIR / "sweeps"


def cache_root() -> Path:
    """The user cache folder of the package: ``$XDG_CACHE_HOME/uvms_fmu`` (default
    ``~/.cache/uvms_fmu``), or ``<temp>/uvms_fmu-<uid>`` where that cannot be created or
    written (a worker running as a user without a home)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    for root in (Path(base) / "uvms_fmu", Path(tempfile.gettempdir()) / f"uvms_fmu-{os.getuid()}"):
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(root, os.W_OK | os.X_OK):
            return root
    raise OSError(f"no writable cache folder for uvms_fmu ({base}/uvms_fmu nor {tempfile.gettempdir()})")


def install_digest() -> str:
    """The first 12 hex digits of the SHA-256 of what the built FMUs of this install depend on:
    the package's ``.py``, ``.toml`` and ``.c`` files and the FMU sources (names and bytes)."""
    h = hashlib.sha256()
    scen = DATA_DIR / "scenarios"
    for f in sorted(PACKAGE.rglob("*")):
        if f.suffix not in (".py", ".toml", ".c") or "__pycache__" in f.parts or scen in f.parents:
            continue
        h.update(f.relative_to(PACKAGE).as_posix().encode() + b"\0")
        h.update(hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()[:12]


def _fmu_dir() -> Path:
    if os.environ.get(FMU_DIR_ENV):
        return Path(os.environ[FMU_DIR_ENV]).expanduser().resolve()
    if REPO is not None:
        return REPO / "fmus"
    return cache_root() / "fmus" / f"{__version__}-{install_digest()}"


#: where the package's FMUs are built and found (and their SSD, .ssp and SSP folders)
FMU_DIR = _fmu_dir()
#: FMU_DIR is named by the content it is built from (an installed package's default): what is in
#: it is current whatever the files' dates (a reinstall of the same files keeps them)
FMU_DIR_BY_CONTENT = REPO is None and not os.environ.get(FMU_DIR_ENV)


def layout() -> str:
    """``'checkout'`` or ``'installed'``."""
    return "checkout" if REPO is not None else "installed"


def check_data() -> None:
    """Raise :class:`~uvms_fmu.errors.UvmsFmuError` naming the folder when the FMU sources or the
    scenarios are missing (an install built without its package data)."""
    from uvms_fmu.errors import UvmsFmuError

    for d, what in ((SOURCE_DIR / "components.toml", "the FMU sources"), (SCENARIO_DIR, "the scenarios")):
        if not d.exists():
            raise UvmsFmuError(
                f"{d}: not found ({what} of this {layout()} of uvms_fmu; a wheel or sdist built by "
                "setup.py carries them as uvms_fmu/_data/)"
            )


def writable_folder(folder: str | Path, option: str = "--out") -> Path:
    """``folder``, created with its parents; :class:`OutputPathError` naming ``option`` (the
    command-line option or setting it came from) if it is a file, cannot be created or is not
    writable. The one check of an output folder (results of runs, sweep stores, written cases)."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(f"{option}: {folder} exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputPathError(f"{option}: cannot create folder {folder}: {e.strerror}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputPathError(f"{option}: folder {folder} is not writable")
    return folder
