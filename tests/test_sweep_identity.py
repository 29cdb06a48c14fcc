"""A sweep case's identity (uvms_fmu/app/sweep/identity.py, issue 18 item 5): the case key is hashed
from what the case runs (the content of its FMUs and system file, its resolved inputs), so a
changed FMU re-runs a case, an unchanged one is reused, and the key does not depend on where the
FMUs lie; and the sweep package's modules import one way (no maps/sweep circle).

Expected values: the store's state (which cases ran, which were reused; counts, not timings), key
equality between copies of the same files, and, for a re-run whose FMU changed only by a member
the FMU never reads, the same metric floats as the first run (the FMU computes the same thing).
"""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed", reason="dask/distributed not installed (pyproject.toml dependencies)")

from uvms_fmu.app import sweep  # noqa: E402
from uvms_fmu.app.sweep import identity  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PKG = REPO / "uvms_fmu"
OL_BASE = REPO / "scenarios" / "8.3.1_downwards_still.toml"
SPEC = """
[sweep]
name = "{name}"
scenario = "{base}"
metrics = ["steady_pitch_deg", "peak_mount_moment_Nm", "stable"]
steady_window = 0.25
[fixed]
"scenario.stop_time" = 0.5
"scenario.step" = 0.05
{system}
[grid]
"joint.shoulder_pitch_deg" = [-60, 0]
"""


@pytest.fixture(scope="module")
def built():
    from uvms_fmu.app.system import FMU_DIR, ensure_built

    ensure_built(FMU_DIR)
    return FMU_DIR


def _copy_system(src: Path, dst: Path) -> Path:
    """The open-loop system (SSD and its three FMUs) copied into ``dst``; returns the SSD."""
    from uvms_fmu.cosim.ssp import read_ssd

    dst.mkdir(parents=True)
    ssd = src / "SystemStructure.ssd"
    for f in [ssd] + [read_ssd(ssd).fmu_path(c) for c in read_ssd(ssd).components]:
        shutil.copy(f, dst / f.name)  # new modification times: the digest cache must not matter
    return dst / ssd.name


def _spec(d: Path, name: str, system: Path | None = None) -> Path:
    p = d / f"{name}.toml"
    line = f'"scenario.system" = "{system}"' if system else ""
    p.write_text(SPEC.format(name=name, base=OL_BASE, system=line))
    return p


def _rewrite(fmu: Path, add: dict[str, bytes] | None = None, stamps: tuple[str, str] | None = None, date=None) -> None:
    """Rewrite an FMU's zip: extra members, other build stamps in modelDescription.xml, other member dates."""
    with zipfile.ZipFile(fmu) as z:
        members = [(i, z.read(i.filename)) for i in z.infolist()]
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in members:
            if stamps and info.filename == "modelDescription.xml":
                data = re.sub(rb'guid="[^"]*"', f'guid="{stamps[0]}"'.encode(), data, count=1)
                data = re.sub(rb'generationDateAndTime="[^"]*"', f'generationDateAndTime="{stamps[1]}"'.encode(), data)
            z.writestr(zipfile.ZipInfo(info.filename, date or info.date_time), data, zipfile.ZIP_DEFLATED)
        for name, data in (add or {}).items():
            z.writestr(name, data)
    tmp.replace(fmu)


def test_changed_fmu_reruns_its_cases_unchanged_are_reused(built, tmp_path):
    ssd = _copy_system(built, tmp_path / "fmus")
    spec = _spec(tmp_path, "ident", ssd)
    out = tmp_path / "out"
    run = dict(out=out, workers=1, progress=False, maps=False, log=lambda *a: None)
    first = sweep.run_sweep(spec, **run)
    assert (first.total, first.ran, first.reused, first.failed) == (2, 2, 0, 0), first.frame["error"].tolist()
    again = sweep.run_sweep(spec, **run)
    assert (again.ran, again.reused) == (0, 2)  # nothing changed: both from the store, no cluster
    assert again.dashboard is None
    assert list(again.frame["key"]) == list(first.frame["key"])

    _rewrite(tmp_path / "fmus" / "MountCoupling.fmu", add={"documentation/touched.txt": b"one extra member\n"})
    keys = [c["key"] for c in sweep.build_cases(sweep.load_spec(spec))]
    assert not set(keys) & set(first.frame["key"]), "a changed FMU must give every case of its system a new key"
    third = sweep.run_sweep(spec, **run)
    assert (third.ran, third.reused, third.failed) == (2, 0, 0), third.frame["error"].tolist()
    assert list(third.frame["key"]) == keys
    assert len(list((out / "ident" / "cases").glob("*.json"))) == 4  # the old records stay, unused
    # the extra member is not read by the FMU: the re-run gives the same floats (tolerance 0)
    for m in ("steady_pitch_deg", "peak_mount_moment_Nm", "stable"):
        assert np.array_equal(third.frame[m].to_numpy(), first.frame[m].to_numpy()), m


def test_worker_refuses_an_fmu_other_than_the_one_hashed_into_the_case(built, tmp_path):
    ssd = _copy_system(built, tmp_path / "fmus")
    case = sweep.build_cases(sweep.load_spec(_spec(tmp_path, "check", ssd)))[0]
    assert set(case["fmus"]) == {"vehicle", "coupling", "arm"}
    _rewrite(tmp_path / "fmus" / "Orion7RDynamics.fmu", add={"resources/x.txt": b"x"})
    rec = sweep.run_case(case)
    assert rec["status"] == "failed" and rec["metrics"]["stable"] == 0.0
    assert "arm FMU" in rec["error"] and "not the one the client hashed" in rec["error"], rec["error"]
    assert str(tmp_path / "fmus" / "Orion7RDynamics.fmu") in rec["error"]


def test_case_key_does_not_depend_on_where_the_fmus_are(built, tmp_path):
    a = _copy_system(built, tmp_path / "a" / "fmus")
    b = _copy_system(built, tmp_path / "elsewhere" / "deeper" / "fmus")
    keys = {}
    for name, system in (("pkg", None), ("a", a), ("b", b)):  # pkg: the base scenario's own ../fmus/
        cases = sweep.build_cases(sweep.load_spec(_spec(tmp_path, name, system)))
        keys[name] = [c["key"] for c in cases]
        assert [c["fmus"] for c in cases] == [cases[0]["fmus"]] * 2
    assert keys["a"] == keys["b"] == keys["pkg"] and len(set(keys["a"])) == 2


def test_fmu_digest_ignores_build_stamps_and_zip_dates_not_content(built, tmp_path):
    """Two builds of the same sources differ only in modelDescription.xml's guid and
    generationDateAndTime and in the members' dates (measured 2026-12-21 on two `uvms build`s):
    those leave the digest as it is; one changed byte of a member changes it."""
    src = built / "MountCoupling.fmu"
    ref = identity.fmu_digest(src)
    f = tmp_path / "MountCoupling.fmu"
    shutil.copy(src, f)
    _rewrite(
        f, stamps=("00000000-0000-0000-0000-000000000000", "2030-01-01T00:00:00+00:00"), date=(2030, 1, 1, 0, 0, 0)
    )
    assert f.read_bytes() != src.read_bytes()
    assert identity.fmu_digest(f) == ref
    with zipfile.ZipFile(f) as z:
        md = z.read("modelDescription.xml")
        assert b'guid="00000000-0000-0000-0000-000000000000"' in md
        name = next(n for n in z.namelist() if n.endswith("physics/mount.py"))
        code = z.read(name)
    g = tmp_path / "g" / "MountCoupling.fmu"
    g.parent.mkdir()
    shutil.copy(f, g)
    with zipfile.ZipFile(g) as z:
        members = {n: z.read(n) for n in z.namelist()}
    members[name] = code.replace(b"import", b"import ", 1)  # one byte more in the bundled physics
    with zipfile.ZipFile(g, "w") as z:
        for n, data in members.items():
            z.writestr(n, data)
    assert identity.fmu_digest(g) != ref


def _sweep_imports(path: Path) -> set[str]:
    """The modules of the sweep package (``uvms_fmu.app.sweep`` and its submodules) a file imports."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module:
            mods = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        else:
            continue
        for m in mods:
            parts = m.split(".")
            if parts[:3] == ["uvms_fmu", "app", "sweep"]:
                out.add(".".join(parts[:4]))  # the package or its submodule
    return out


def test_maps_does_not_import_sweep_and_the_sweep_modules_import_one_way():
    assert _sweep_imports(PKG / "app" / "maps.py") == set(), "maps.py must not import the sweep package"
    order = ["spec", "identity", "cases", "store", "tables", "ship", "runner"]  # each may import only those before it
    found = sorted(p.stem for p in (PKG / "app" / "sweep").glob("*.py") if p.stem != "__init__")
    assert found == sorted(order), found
    for i, name in enumerate(order):
        used = _sweep_imports(PKG / "app" / "sweep" / f"{name}.py") - {"uvms_fmu.app.sweep"}
        bad = used - {f"uvms_fmu.app.sweep.{m}" for m in order[:i]}
        assert not bad, f"{name}.py imports {sorted(bad)}"
    # the package's public names, as callers use them; the joints are the boundary's
    from uvms_fmu.boundary import JOINTS

    for n in ("load_spec", "run_sweep", "build_cases", "run_case", "read_table", "Store", "DERIVED", "KEY_FORMS"):
        assert hasattr(sweep, n), n
    assert sweep.JOINTS is JOINTS


def test_worker_with_another_install_runs_the_same_case_with_its_own_fmus(built, tmp_path):
    """A copy of the package elsewhere (its own uvms_fmu/ and fmus/, the FMUs copied) runs a
    client's case of a package system to the same floats (tolerance 0: the same FMUs and
    parameters); with one of its own FMUs changed it refuses the case, naming its own file."""
    import subprocess
    import sys

    case = sweep.build_cases(sweep.load_spec(_spec(tmp_path, "other", None)))[0]
    assert case["package_system"] == "SystemStructure.ssd"
    here = sweep.run_case(case)
    assert here["status"] == "ok", here["error"]
    other = tmp_path / "other_install"
    shutil.copytree(PKG, other / "uvms_fmu", ignore=shutil.ignore_patterns("__pycache__"))
    _copy_system(built, other / "fmus")  # its built FMUs, found through UVMS_FMU_DIR (uvms_fmu/app/paths.py)
    # the install's component records and system files, where an installed package carries them
    # (uvms_fmu/_data/fmus/, copied there by setup.py)
    src, data = PKG.parent / "fmus", other / "uvms_fmu" / "_data" / "fmus"
    data.mkdir(parents=True)
    shutil.copy(src / "components.toml", data / "components.toml")
    shutil.copytree(src / "systems", data / "systems")
    for rec in src.glob("*/component.toml"):
        (data / rec.parent.name).mkdir(exist_ok=True)
        shutil.copy(rec, data / rec.parent.name / rec.name)
    (tmp_path / "case.json").write_text(json.dumps(case))
    code = (
        "import json, sys, uvms_fmu; from uvms_fmu.app.sweep import run_case; "
        f"assert uvms_fmu.__file__.startswith({str(other)!r}), uvms_fmu.__file__; "
        f"json.dump(run_case(json.load(open({str(tmp_path / 'case.json')!r}))), sys.stdout)"
    )

    def run_there():
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {
            "PYTHONPATH": str(other),
            "UVMS_FMU_DIR": str(other / "fmus"),
        }
        r = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=other, env=env
        )
        assert r.returncode == 0, r.stderr[-2000:]
        return json.loads(r.stdout)

    there = run_there()
    assert there["status"] == "ok", there["error"]
    assert there["metrics"] == here["metrics"]
    _rewrite(other / "fmus" / "MountCoupling.fmu", add={"documentation/touched.txt": b"x"})
    refused = run_there()
    assert refused["status"] == "failed" and str(other / "fmus" / "MountCoupling.fmu") in refused["error"], refused
