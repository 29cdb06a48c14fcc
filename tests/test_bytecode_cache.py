"""The compiled code of an FMU's bundled modules is kept in the user cache folder across processes
(issue 21: hosts unzip an FMU into a fresh folder each time, where no ``__pycache__`` survives, so
every first instantiation in a process compiled the bundle's ~30 modules; uvms_fmu/fmi/build.py
``_ENTRY``).

Expected: in a fresh process with an empty cache folder the bundle's sources are compiled
(the import system's ``source_to_code`` runs on them, counted with ``sys.setprofile``) and their code written to
``<cache>/bytecode``; a second fresh process with that folder compiles none of them and gives the
same outputs bit for bit; with an unwritable cache folder the FMU still works, compiling as
usual. Each process is a fresh interpreter (tests/test_robustness.py ``run_clean``).
"""

from __future__ import annotations

import os

from tests.test_robustness import result, run_clean
from uvms_fmu.app.system import fmu_paths

SCRIPT = r"""
compiled = []
def prof(frame, event, arg):  # the import system compiling a file of the bundle (not the entry module)
    if event == 'call' and frame.f_code.co_name == 'source_to_code':
        p = str(frame.f_locals.get('path', ''))
        if '/resources/_uvms_' in p and not p.endswith('_entry.py'):
            compiled.append(p)
sys.setprofile(prof)
i = Inst(sys.argv[1], 'arm')
sys.setprofile(None)
assert i.init() == 0
for k in range(5):
    i.fmu.doStep(currentCommunicationPoint=0.01 * k, communicationStepSize=0.01)
names = [v.name for v in i.md.modelVariables if v.causality == 'output']
out['y'] = [repr(x) for x in i.get(*names)]
out['compiled'] = len(compiled); out['where'] = compiled
i.fmu.terminate(); i.fmu.freeInstance()
print(json.dumps(out))
"""


def test_bundle_code_is_cached_across_processes(uvms_fmus, tmp_path):
    arm = str(fmu_paths(uvms_fmus)["arm"])
    cache = tmp_path / "cache"
    env = {"UVMS_KERNELS_CACHE": str(cache)}
    first = result(run_clean(SCRIPT, arm, env_extra=env))
    files = list((cache / "bytecode").glob("*.code"))
    second = result(run_clean(SCRIPT, arm, env_extra=env))
    # the arm bundle imports some 25 modules of its own (physics, fmi, boundary, the adapter)
    assert first["compiled"] >= 20 and len(files) >= 20, (first["compiled"], len(files))
    assert second["compiled"] == 0, second["where"]
    assert second["y"] == first["y"]
    # no writable cache folder (a file where the folder would be): compiled as usual, same outputs
    blocked = tmp_path / "blocked"
    blocked.write_text("not a folder")
    third = result(run_clean(SCRIPT, arm, env_extra={"UVMS_KERNELS_CACHE": str(blocked)}))
    assert third["compiled"] >= 20 and third["y"] == first["y"]
    assert os.path.isfile(blocked)
