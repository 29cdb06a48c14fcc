"""Co-simulation benchmark of the UVMS system, figures printed side by side in one run:

* wall time and real-time factor of each thesis scenario at 10 ms and 1 ms macro steps (the
  master's whole run: instantiation, initialisation, 60 s of steps, recording);
* the cost of one macro step split into each FMU (raw set + doStep + get of its connected
  variables through ctypes with pre-built arrays, in a loop of its own) and the master (the rest);
* the master's cost per FMU step against those raw FMI calls;
* the coupling variants' cost per macro step (target: interface inertia + extrapolation within
  1.3x the delayed exchange);
* co-simulation wall time against the in-process monolithic reference of the same scenario.

Run: python benchmarks/bench_cosim.py [--quick] [--fmus DIR]   (--quick: a smoke run of every
part, tests/test_benchmarks_smoke.py: 8.3.2 only, 1 s at 10 ms, short timing loops, best of 1; its
figures are not the benchmark's; --fmus: the system's FMUs already built there, e.g. fmus/)
Per-step costs are slopes between two run lengths (instantiation cancels), best of 3.
"""

from __future__ import annotations

import argparse
import ctypes
import math
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from uvms_fmu.app import scenario as sc
from uvms_fmu.cosim.master import Master
from uvms_fmu.cosim.ssp import read_ssd
from uvms_fmu.app.system import SSD_NAME, build_all

REPEAT = 3


def _master(scn, ssd, coupling=None, step=None):
    """The master exactly as ``scenario.run`` builds it (iterated: Jacobi with iteration)."""
    spec = read_ssd(ssd)
    coupling = coupling or scn.coupling
    params = sc.fmu_parameters(scn, spec, coupling)
    kw = {}
    if sc.COUPLINGS[coupling][2]:
        kw = dict(ordering="jacobi", iterate=sc.default_iteration())
    return Master(
        spec, record=sc.RECORD, parameter_overrides=params, order=["vehicle", "coupling", "arm"], **kw
    ), step or scn.step


def master_step_cost(scn, ssd, coupling=None, n=(200, 1200)) -> float:
    """Seconds per macro step of the master's whole loop (slope between two run lengths)."""
    best = math.inf
    for _ in range(REPEAT):
        times = []
        for k in n:
            m, h = _master(scn, ssd, coupling)
            t0 = time.perf_counter()
            m.run(k * h, h, progress=False)
            times.append(time.perf_counter() - t0)
        best = min(best, (times[1] - times[0]) / (n[1] - n[0]))
    return best


def raw_fmu_costs(scn, ssd, n_steps=2000) -> dict[str, float]:
    """Seconds per (fmi2SetReal + fmi2DoStep + fmi2GetReal) of each FMU on its connected
    variables, pre-built ctypes arrays, values from the end of a short master run."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    spec = read_ssd(ssd)
    params = sc.fmu_parameters(scn, spec)
    m, h = _master(scn, ssd)
    res = m.run(1.0, h, progress=False)
    out = {}
    for inst in ("vehicle", "coupling", "arm"):
        path = spec.fmu_path(inst)
        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        types = {v.name: v.type for v in md.modelVariables}
        ins = [c[3] for c in spec.connections if c[2] == inst]
        srcs = [f"{c[0]}.{c[1]}" for c in spec.connections if c[2] == inst]
        outs = list(dict.fromkeys(c[1] for c in spec.connections if c[0] == inst))
        d = extract(str(path), unzipdir=tempfile.mkdtemp())
        f = FMU2Slave(
            guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=inst
        )
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        for k, v in params.items():
            i, name = k.split(".", 1)
            if i != inst:
                continue
            t = types[name]
            if t == "Real":
                f.setReal([vr[name]], [float(v)])
            elif t in ("Integer", "Enumeration"):
                f.setInteger([vr[name]], [int(v)])
            elif t == "Boolean":
                f.setBoolean([vr[name]], [bool(v)])
        f.exitInitializationMode()
        vi = (ctypes.c_uint * len(ins))(*[vr[x] for x in ins])
        bi = (ctypes.c_double * len(ins))(*[float(res[s][-1]) for s in srcs])
        vo = (ctypes.c_uint * len(outs))(*[vr[x] for x in outs])
        bo = (ctypes.c_double * len(outs))()
        setr, dostep, getr, comp = f.dll.fmi2SetReal, f.dll.fmi2DoStep, f.dll.fmi2GetReal, f.component
        best = math.inf
        t = 0.0  # the FMU's own time: the guard rejects a step from any other communication point
        for _ in range(REPEAT):
            t0 = time.perf_counter()
            for _k in range(n_steps):
                setr(comp, vi, len(ins), bi)
                st = dostep(comp, ctypes.c_double(t), ctypes.c_double(h), 1)
                getr(comp, vo, len(outs), bo)
                t += h
            best = min(best, (time.perf_counter() - t0) / n_steps)
            if st != 0:
                raise RuntimeError(
                    f"{inst}: fmi2DoStep returned status {st} at t = {t - h:g} s (the raw loop must step)"
                )
        f.terminate()
        f.freeInstance()
        out[inst] = best
    return out


THESIS = sc.THESIS  # the five thesis scenarios of ch. 8


def main():
    global REPEAT
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a smoke run: 8.3.2 only, 1 s at 10 ms, short loops")
    ap.add_argument("--fmus", type=Path, help="the system's FMUs already built in DIR (default: a fresh build)")
    args = ap.parse_args()
    if args.fmus is not None and (args.fmus / SSD_NAME).is_file():
        d = args.fmus
    else:
        d = args.fmus or Path(tempfile.mkdtemp(prefix="uvms_bench_"))
        build_all(d)
    ssd = d / SSD_NAME
    if args.quick:
        REPEAT = 1
    slope = (20, 60) if args.quick else (200, 1200)
    print(
        f"uvms_fmu co-simulation benchmark, {time.strftime('%Y-%m-%d')}, {platform.machine()}, Python {platform.python_version()}, numpy {np.__version__}"
        + (" (--quick: a smoke run, 1 s runs and short loops, not the benchmark's figures)" if args.quick else "")
    )
    print(f"\n{'scenario':26s} {'step':>6s} {'wall s':>8s} {'RTF':>7s} {'reference s':>12s} {'cosim/ref':>10s}")
    for name in THESIS[-1:] if args.quick else THESIS:
        scn = sc.load_scenario(f"{name}.toml")
        stop = 1.0 if args.quick else scn.stop_time
        t0 = time.perf_counter()
        sc.reference(scn, stop_time=stop)
        t_ref = time.perf_counter() - t0
        for h in (0.01,) if args.quick else (0.01, 0.001):
            m, _ = _master(scn, ssd)
            t0 = time.perf_counter()
            m.run(stop, h, progress=False)
            wall = time.perf_counter() - t0
            print(f"{name:26s} {h * 1000:4g}ms {wall:8.2f} {stop / wall:7.1f} {t_ref:12.2f} {wall / t_ref:10.2f}")
    scn = sc.load_scenario("8.3.2_downwards_moving.toml")
    raw = raw_fmu_costs(scn, ssd, n_steps=100 if args.quick else 2000)
    per_step = master_step_cost(scn, ssd, n=slope)
    print("\ncost of one 10 ms macro step, 8.3.2 (default coupling), us:")
    for k, v in raw.items():
        print(f"  {k:10s} raw set+doStep+get {v * 1e6:8.1f}")
    s = sum(raw.values())
    print(f"  {'sum of FMUs':10s}                   {s * 1e6:8.1f}")
    print(f"  {'master':10s} (rest of the step)    {(per_step - s) * 1e6:8.1f}")
    print(
        f"  {'total':10s}                         {per_step * 1e6:8.1f}   master / raw FMI calls = {per_step / s:.2f}x"
    )
    print("\ncoupling variants, us per macro step (8.3.2, Gauss-Seidel except iterated):")
    base = None
    for c in ("delayed", "delayed+extrapolation", "interface-inertia", "interface-inertia+extrapolation", "iterated"):
        n = (10, 30) if args.quick else ((100, 400) if c == "iterated" else slope)
        v = master_step_cost(scn, ssd, coupling=c, n=n)
        base = base or v
        print(f"  {c:34s} {v * 1e6:8.1f}   {v / base:5.2f}x delayed")


if __name__ == "__main__":
    main()
