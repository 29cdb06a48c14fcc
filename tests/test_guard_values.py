"""Values served by the FMI guard without entering Python (issue 21 item 1; uvms_fmu/fmi/guard.c
``uvms_fmi_share``, uvms_fmu/fmi/slave.py "Values served by the guard").

The reference is the FMUs' own Python path, selected with ``UVMS_GUARD_VALUES=python`` (every
FMI call through pythonfmu into ``TableSlave``, as before the guard shared the values): the same
script of good and bad FMI calls must give identical statuses, values (compared as ``repr`` of
the doubles: bit for bit) and log messages on both paths, for the toy FMUs (Integer, Boolean
and String variables, direct feedthrough, injected NaN outputs) and the three UVMS FMUs. A
second test shows that the shared path is taken: a loop of set + doStep + get calls no Python
getter or setter at all (counted with ``sys.setprofile`` in the host process, where pythonfmu
runs the FMU's Python), while the Python path calls one per FMI call.

Each script runs in a fresh interpreter (tests/test_robustness.py ``run_clean``).
"""

from __future__ import annotations

import json

import pytest

from tests.test_robustness import result, run_clean
from toy_fmus.build_toys import cached_toys
from uvms_fmu.app.system import fmu_paths

#: the script: a sequence of FMI calls, good and bad, recorded as (label, status, repr(result), messages)
SEQUENCE = r"""
path = sys.argv[1]
i = Inst(path, name="inst")
log = []
def rec(label, name, *args):
    n0 = len(i.msgs)
    s, v = i.st(name, *args)
    shown = repr(v) if name != 'getFMUstate' else (v is not None)  # a pointer: only whether made
    log.append([label, s, shown, [m for _, m in i.msgs[n0:]]])
    return v
md = i.md
V = md.modelVariables
reals = [v for v in V if v.type == 'Real']
ints = [v for v in V if v.type in ('Integer', 'Enumeration') and v.causality == 'parameter']
bools = [v for v in V if v.type == 'Boolean']
strs = [v for v in V if v.type == 'String']
outs = [v.valueReference for v in reals if v.causality == 'output']
ins = [v for v in reals if v.causality == 'input']
pars = [v for v in reals if v.causality == 'parameter']
fixed = [v for v in pars if v.variability == 'fixed']
maxvr = max(v.valueReference for v in V)
def num(x, default=0.0):
    return default if x is None else float(x)

rec('get before init', 'getReal', outs[:3])
rec('set parameter instantiated', 'setReal', [pars[0].valueReference], [num(pars[0].start)])
i.fmu.setupExperiment(startTime=0.0)
rec('enter', 'enterInitializationMode')
rec('get inputs init', 'getReal', [v.valueReference for v in ins])
rec('get outputs init', 'getReal', outs)
rec('get parameters init', 'getReal', [v.valueReference for v in pars])
for p in pars[:6]:
    rec('set parameter start ' + p.name, 'setReal', [p.valueReference], [num(p.start)])
    if p.max is not None:
        rec('set parameter above max ' + p.name, 'setReal', [p.valueReference], [float(p.max) * 2 + 1])
    if p.min is not None:
        rec('set parameter below min ' + p.name, 'setReal', [p.valueReference], [float(p.min) * 2 - 1])
rec('set nan', 'setReal', [pars[-1].valueReference], [float('nan')])
rec('set two, second bad', 'setReal', [pars[0].valueReference, pars[-1].valueReference], [num(pars[0].start), float('inf')])
rec('set output', 'setReal', [outs[0]], [0.0])
rec('set unknown', 'setReal', [maxvr + 5], [0.0])
rec('get unknown', 'getReal', [outs[0], maxvr + 5])
rec('get outputs after sets', 'getReal', outs)
if ints:
    rec('getInteger', 'getInteger', [v.valueReference for v in ints])
    rec('getInteger of a Real', 'getInteger', [reals[0].valueReference])
    rec('setReal of an Integer', 'setReal', [ints[0].valueReference], [1.0])
    for v in ints:
        rec('setInteger start ' + v.name, 'setInteger', [v.valueReference], [int(v.start)])
        if v.min is not None:
            rec('setInteger below min ' + v.name, 'setInteger', [v.valueReference], [int(v.min) - 1])
        if v.max is not None:
            rec('setInteger above max ' + v.name, 'setInteger', [v.valueReference], [int(v.max) + 1])
    rec('getInteger after', 'getInteger', [v.valueReference for v in ints])
if bools:
    b = [v.valueReference for v in bools]
    rec('getBoolean', 'getBoolean', b)
    rec('setBoolean same', 'setBoolean', b, [v.start in ('true', '1', True) for v in bools])
    rec('getBoolean of a Real', 'getBoolean', [reals[0].valueReference])
    rec('getBoolean after', 'getBoolean', b)
if strs:
    rec('getString', 'getString', [v.valueReference for v in strs])
    rec('setString', 'setString', [v.valueReference for v in strs], [v.start or 'x' for v in strs])
for name, value in json.loads(sys.argv[2]).items():
    typ = i.var[name].type
    rec('set ' + name, 'setReal' if typ == 'Real' else 'setInteger', [i.vr[name]], [value])
rec('get outputs before exit', 'getReal', outs)
rec('exit', 'exitInitializationMode')
rec('get outputs after exit', 'getReal', outs)
if fixed:
    rec('set fixed after init', 'setReal', [fixed[0].valueReference], [num(fixed[0].start)])
if ints:
    rec('setInteger fixed after init', 'setInteger', [ints[0].valueReference], [int(ints[0].start)])
iv = [v.valueReference for v in ins]
t = 0.0
h = 0.01
for k in range(12):
    vals = []
    for j, v in enumerate(ins):
        x = num(v.start) + 1e-3 * (k + 1) * ((j % 5) - 2) / 3.0
        if v.max is not None: x = min(x, float(v.max))
        if v.min is not None: x = max(x, float(v.min))
        vals.append(x)
    rec('set inputs %d' % k, 'setReal', iv, vals)
    rec('get stale outputs %d' % k, 'getReal', outs)
    rec('get inputs %d' % k, 'getReal', iv)
    rec('step %d' % k, 'doStep', t, h)
    t += h
    rec('get outputs %d' % k, 'getReal', outs)
if ins:
    rec('set input inf', 'setReal', [ins[0].valueReference], [float('inf')])
    rec('set input 1e300', 'setReal', [ins[-1].valueReference], [1e300])
rec('get outputs after rejected', 'getReal', outs)
state = rec('get state', 'getFMUstate')
rec('step after state', 'doStep', t, h)
rec('get outputs after step', 'getReal', outs)
if state is not None:
    rec('serialize state', 'serializeFMUstate', state)
    rec('set state', 'setFMUstate', state)
    rec('get outputs restored', 'getReal', outs)
    rec('step again', 'doStep', t, h)
    rec('get outputs again', 'getReal', outs)
late = json.loads(sys.argv[3])
for name, value in late.items():
    rec('set late ' + name, 'setReal', [i.vr[name]], [value])
if late:
    rec('get stale outputs late', 'getReal', outs)
    rec('get inputs late', 'getReal', [i.vr[n] for n in late])
    rec('step late', 'doStep', t, h)
rec('step wrong time', 'doStep', t + 5.0, h)
rec('terminate', 'terminate')
rec('get after terminate', 'getReal', outs)
rec('set after terminate', 'setReal', [pars[0].valueReference], [num(pars[0].start)])
rec('reset', 'reset')
i.fmu.setupExperiment(startTime=0.0)
rec('enter again', 'enterInitializationMode')
rec('exit again', 'exitInitializationMode')
rec('step after reset', 'doStep', 0.0, h)
rec('get outputs after reset', 'getReal', outs)
i.fmu.terminate(); i.fmu.freeInstance()
print(json.dumps(log))
"""

#: FMU -> (parameters set in initialisation mode, inputs set late in the run). The ToySpring's
#: injected NaN outputs from t = 0.05 s give a non-finite result after a step; its unbounded
#: inputs at +-1e308 overflow F = k (x2 - x1) to inf on the stale get that follows them.
CASES = {
    "spring": ({"F_nan_time": 0.05, "c": 2.0}, {}),
    "spring_overflow": ({"c": 2.0}, {"x1": -1e308, "x2": 1e308}),
    "mass": ({}, {}),
    "coupling": ({}, {}),
    "vehicle": ({}, {}),
    "arm": ({"profile": 1, "duration": 0.05, "t_start": 0.02}, {}),
}


@pytest.fixture(scope="module")
def paths(uvms_fmus, tmp_path_factory) -> dict[str, str]:
    toys = cached_toys(tmp_path_factory.getbasetemp())
    p = {k: str(v) for k, v in fmu_paths(uvms_fmus).items()}
    p.update(spring=str(toys["spring"]), spring_overflow=str(toys["spring"]), mass=str(toys["mass"]))
    return p


@pytest.mark.parametrize("case", list(CASES))
def test_shared_values_give_the_python_paths_statuses_values_and_messages(paths, case):
    logs = {}
    for mode in ("shared", "python"):
        env = {"UVMS_GUARD_VALUES": "python"} if mode == "python" else {"UVMS_GUARD_VALUES": ""}
        r = run_clean(SEQUENCE, paths[case], *(json.dumps(x) for x in CASES[case]), env_extra=env)
        logs[mode] = result(r)
    a, b = logs["shared"], logs["python"]
    assert [x[0] for x in a] == [x[0] for x in b]
    for x, y in zip(a, b):
        assert x == y, f"{case}: {x[0]}: shared path {x[1:]} != Python path {y[1:]}"
    # the script does reach the checks (else the comparison would be vacuous): errors (3) from
    # rejected values and the state machine, and successful steps
    statuses = [x[1] for x in a]
    assert statuses.count(3) >= 6 and statuses.count(0) >= 30, statuses
    nonfinite = [x[0] for x in a if x[1] == 3 and any("is not finite at t =" in m for m in x[3])]
    if case == "spring":
        assert "step 4" in nonfinite, nonfinite  # the step to t = 0.05 s
    if case == "spring_overflow":
        assert "get stale outputs late" in nonfinite, nonfinite


COUNT = r"""
i = Inst(sys.argv[1])
assert i.init() == 0
md = i.md
ins = [v.valueReference for v in md.modelVariables if v.type == 'Real' and v.causality == 'input'][:6]
outs = [v.valueReference for v in md.modelVariables if v.type == 'Real' and v.causality == 'output'][:6]
vi = (ctypes.c_uint * len(ins))(*ins); bi = (ctypes.c_double * len(ins))(*i.fmu.getReal(ins))
vo = (ctypes.c_uint * len(outs))(*outs); bo = (ctypes.c_double * len(outs))()
calls = {}
def prof(frame, event, arg):
    if event == 'call' and frame.f_code.co_filename.endswith('slave.py'):
        calls[frame.f_code.co_name] = calls.get(frame.f_code.co_name, 0) + 1
N = 50
t = 0.0
sys.setprofile(prof)
for k in range(N):
    s1 = i.fmu.dll.fmi2SetReal(i.fmu.component, vi, len(ins), bi)
    s2 = i.fmu.dll.fmi2DoStep(i.fmu.component, ctypes.c_double(t), ctypes.c_double(0.01), 1)
    s3 = i.fmu.dll.fmi2GetReal(i.fmu.component, vo, len(outs), bo)
    assert s1 == s2 == s3 == 0, (s1, s2, s3)
    t += 0.01
st = ctypes.c_void_p()
for k in range(10):  # save (overwriting the state given back) and restore, as the master's step='auto'
    s1 = i.fmu.dll.fmi2GetFMUstate(i.fmu.component, ctypes.byref(st))
    s2 = i.fmu.dll.fmi2SetFMUstate(i.fmu.component, st)
    assert s1 == s2 == 0, (s1, s2)
sys.setprofile(None)
i.fmu.freeFMUstate(st)
print(json.dumps(calls))
"""


@pytest.mark.parametrize("inst", ["coupling", "vehicle", "arm"])
def test_plain_set_and_get_do_not_enter_python(paths, inst):
    """50 x (fmi2SetReal of 6 inputs, fmi2DoStep, fmi2GetReal of 6 outputs) through ctypes: on the
    shared path no Python getter/setter runs and do_step runs once a step; on the Python path
    (the reference) one get_real and one set_real run per FMI call. Then 10 x (fmi2GetFMUstate,
    fmi2SetFMUstate): on the shared path through the guard's callbacks (one each per call), on
    the Python path through pythonfmu (none); the same state methods on both."""
    shared = result(run_clean(COUNT, paths[inst], env_extra={"UVMS_GUARD_VALUES": ""}))
    python = result(run_clean(COUNT, paths[inst], env_extra={"UVMS_GUARD_VALUES": "python"}))
    assert shared.get("set_real", 0) == 0 and shared.get("get_real", 0) == 0, shared
    assert shared["do_step"] == 50, shared
    assert python["set_real"] == 50 and python["get_real"] == 50 and python["do_step"] == 50, python
    assert shared["_guard_get_state"] == shared["_guard_set_state"] == 10, shared
    assert "_guard_get_state" not in python and "_guard_set_state" not in python, python
    for d in (shared, python):
        assert d["_get_fmu_state"] == d["_set_fmu_state"] == 10, d
