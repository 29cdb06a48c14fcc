"""``uvms view`` (issue 24) in a real browser: the generated HTML opened from disk in headless
Chromium (Debian's ``chromium``; ``.ci/run`` installs it), driven through its page API
``window.uvmsView`` over the DevTools protocol (:mod:`uvms_fmu.app.browser`).

Expected values come from the result files themselves (the vehicle's pose, the thrust, the
reference pose: the page must show the recorded numbers) and from the package's own forward
kinematics (:func:`uvms_fmu.physics.manipulator.forward_kinematics`, Table 4.1, placed by the mount
of mount.toml, eq. 4.1-4.6), which the page recomputes in JavaScript from the DH table; the arm
FMU's own ``arm.ee_position`` output is a second, independent check. Tolerance 1e-6 (m, rad) as the
issue asks; the values agree to round-off (1e-15).

Without Chromium the tests fail when ``UVMS_REQUIRE_CHROMIUM=1`` (``.ci/run`` sets it) and are
skipped with the reason otherwise.
"""

from __future__ import annotations

import io
import json
import math
import os
import time

import numpy as np
import pytest

from uvms_fmu.app import signals as sg
from uvms_fmu.app.browser import BrowserError, Chromium
from uvms_fmu.app.cli import main
from uvms_fmu.app.scenario import SCENARIO_DIR, load_scenario
from uvms_fmu.app.view import prepare, sample_indices, write_view
from uvms_fmu.cosim.results import Results, read_results
from uvms_fmu.physics import thrusters
from uvms_fmu.physics.intervention import load_intervention
from uvms_fmu.physics.manipulator import ArmModel, forward_kinematics
from uvms_fmu.physics.mount import MountModel
from uvms_fmu.physics.params import load_parameters
from uvms_fmu.physics.rotations import euler_to_quat, euler_to_rot

SCENARIO = SCENARIO_DIR / "8.2.2_extended_moving.toml"
STOP = 4.0
TOL = 1e-6
# rows of the two slider times: t = 1.0 s and 3.5 s (10 ms rows); the base yaw turns 60 deg in
# 10 s from t = 0 (eq. 8.2-8.3), 15 deg between them, so the arm moves
ROWS = (100, 350)


@pytest.fixture(scope="module")
def browser():
    try:
        b = Chromium(width=1280, height=760)
    except BrowserError as e:
        if os.environ.get("UVMS_REQUIRE_CHROMIUM") == "1":
            pytest.fail(f"headless Chromium is required here (UVMS_REQUIRE_CHROMIUM=1) and did not start: {e}")
        print(f"test_view: no headless Chromium: {e}")
        pytest.skip(f"no headless Chromium: {e}")
    with b:
        yield b


@pytest.fixture(scope="module")
def run_csv(tmp_path_factory):
    """A real co-simulation of thesis 8.2.2 for 4 s by the command line, ``uvms run SCENARIO
    --stop-time 4 --out DIR``: ``DIR/<scenario>/results.csv`` and its provenance sidecar
    ``results.stats.json``, from which the viewer finds the scenario."""
    out = tmp_path_factory.mktemp("view")
    argv = ["run", str(SCENARIO), "--stop-time", str(STOP), "--out", str(out), "--precision", "full"]
    assert main(argv + ["--no-plot", "--quiet"]) == 0
    return out / SCENARIO.stem / "results.csv"


@pytest.fixture(scope="module")
def view_html(run_csv):
    """The viewer written by the command line, ``uvms view RESULTS --out ...``."""
    out = run_csv.parent / "view.html"
    assert main(["view", str(run_csv), "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def tab(browser):
    """One tab for every page of the module (a second tab's WebGL context is slow to create on
    the software renderer, SwiftShader; navigating the same tab is not)."""
    p = browser.new_page()
    p.shown = None
    yield p
    p.close()


def load(tab, path):
    tab.open(path)
    tab.wait_for("window.uvmsView && window.uvmsView.ready", timeout=60)
    tab.shown = path
    return tab


@pytest.fixture
def page(tab, view_html):
    """The tab showing the viewer of the real run."""
    return tab if tab.shown == view_html else load(tab, view_html)


def _models():
    ps = load_parameters()
    return ArmModel.from_parameters(ps), MountModel.from_parameters(ps)


def _ee_ned(arm, mount, P, E, q):
    """Frame-6 origin in NED: p + R_nb(Theta) (r_b0 + R_b0 o_6(q))."""
    return P + euler_to_rot(*E) @ (mount.r + mount.R_b0 @ forward_kinematics(arm, np.asarray(q, float)).o[6])


def _png(data: bytes) -> np.ndarray:
    import matplotlib.image as mpimg

    return mpimg.imread(io.BytesIO(data), format="png")[..., :3]


# ------------------------------------------------------------------------------ state
def test_state_equals_results_and_forward_kinematics(page, run_csv):
    """At two slider times (rows of the result) the page's vehicle pose is the recorded one, its
    quaternion that of the recorded Euler angles (eq. 2.6 -> 2.10), and its end effector the
    package's forward kinematics of the recorded joint angles placed by the recorded pose, and
    the arm FMU's own ee_position output placed the same way; all to 1e-6."""
    res = read_results(run_csv)
    arm, mount = _models()
    P, E, Q, EE0 = (g.stack(res) for g in (sg.POSITION, sg.EULER, sg.Q, sg.EE_POSITION))
    for i in ROWS:
        t = float(res.time[i])
        s = page.evaluate(f"window.uvmsView.setTime({json.dumps(t)})")
        assert s["t"] == t and s["row"] == i
        v = s["vehicle"]
        assert np.abs(np.array(v["position"]) - P[i]).max() < TOL
        assert np.abs(np.array(v["euler"]) - E[i]).max() < TOL
        assert np.abs(np.array(v["quaternion"]) - euler_to_quat(*E[i])).max() < TOL
        assert np.abs(np.array(s["q"]) - Q[i]).max() < TOL
        ee = np.array(s["ee_position"])
        assert np.abs(ee - _ee_ned(arm, mount, P[i], E[i], Q[i])).max() < TOL
        fmu_ee = P[i] + euler_to_rot(*E[i]) @ (mount.r + mount.R_b0 @ EE0[i])
        assert np.abs(ee - fmu_ee).max() < TOL
    # the arm really moved between the two times (so the screenshots below can differ)
    a, b = (_ee_ned(arm, mount, P[i], E[i], Q[i]) for i in ROWS)
    assert np.linalg.norm(a - b) > 0.2


def test_state_between_rows_interpolates(page, run_csv):
    """Between two rows the page interpolates linearly (the playback between kept rows): at a
    quarter of the way from row 200 to 201 the position is 0.75 x row 200 + 0.25 x row 201
    (1e-12 m)."""
    res = read_results(run_csv)
    t0, t1 = float(res.time[200]), float(res.time[201])
    s = page.evaluate(f"window.uvmsView.setTime({json.dumps(t0 + 0.25 * (t1 - t0))})")
    P = sg.POSITION.stack(res)
    assert s["row"] is None
    assert np.abs(np.array(s["vehicle"]["position"]) - (0.75 * P[200] + 0.25 * P[201])).max() < 1e-12


def test_screenshots_differ_where_the_arm_moved(page, run_csv, browser):
    """Fixed camera; screenshots of the region the arm covers at the two times: they differ (more
    than 2 % of the pixels by more than 0.1 in a colour channel), while two screenshots at the same
    time are identical (the rendering is deterministic, so the difference is the motion)."""
    res = read_results(run_csv)
    page.evaluate("window.uvmsView.setCamera('fixed')")
    page.evaluate(f"window.uvmsView.setTime({json.dumps(float(res.time[0]))})")
    boxes = []
    for i in ROWS:
        page.evaluate(f"window.uvmsView.setTime({json.dumps(float(res.time[i]))})")
        boxes.append(page.evaluate("window.uvmsView.armBox(0)"))
    rect = page.evaluate("window.uvmsView.sceneRect(0)")
    x0 = max(rect["x"], min(b["x"] for b in boxes) - 10)
    y0 = max(rect["y"], min(b["y"] for b in boxes) - 10)
    x1 = min(rect["x"] + rect["width"], max(b["x"] + b["width"] for b in boxes) + 10)
    y1 = min(rect["y"] + rect["height"], max(b["y"] + b["height"] for b in boxes) + 10)
    assert x1 - x0 > 20 and y1 - y0 > 20, (boxes, rect)
    clip = {"x": x0, "y": y0, "width": x1 - x0, "height": y1 - y0}
    shots = []
    for i in (*ROWS, ROWS[0]):
        page.evaluate(f"window.uvmsView.setTime({json.dumps(float(res.time[i]))})")
        shots.append(_png(page.screenshot(clip)))
    moved = np.abs(shots[0] - shots[1]).max(axis=-1) > 0.1
    same = np.abs(shots[0] - shots[2]).max()
    assert moved.mean() > 0.02, moved.mean()
    assert same == 0.0
    assert shots[0].std() > 0.02  # not a blank image
    assert browser.errors == []


def test_controls_and_no_console_errors(page, browser):
    """Play at 10x advances the time by about 10x the wall time (within the frame timing) and
    stays within the result; pause stops it; the plots are the ones the result has; no console
    error or exception was reported at any point."""
    lo, hi = page.evaluate("window.uvmsView.range")
    assert lo == 0.0 and hi == pytest.approx(STOP, abs=1e-12)
    page.evaluate(f"window.uvmsView.setTime({lo})")
    page.evaluate("window.uvmsView.setSpeed(10)")
    page.evaluate("window.uvmsView.setCamera('follow')")
    page.evaluate("window.uvmsView.play()")
    w0 = time.perf_counter()
    time.sleep(0.25)
    t_play = page.evaluate("window.uvmsView.time()")
    wall = time.perf_counter() - w0
    page.evaluate("window.uvmsView.pause()")
    t_paused = page.evaluate("window.uvmsView.time()")
    time.sleep(0.1)
    assert page.evaluate("window.uvmsView.time()") == t_paused
    assert 0 < t_play <= min(hi, 10 * wall + 0.5)
    with pytest.raises(BrowserError, match="speed 3"):
        page.evaluate("window.uvmsView.setSpeed(3)")
    browser.errors.clear()  # the refused speed was an exception on purpose
    titles = page.evaluate("window.uvmsView.plotTitles()")
    assert titles[:4] == [
        "roll, pitch, yaw",
        "position of CO",
        "arm's force on the vehicle at CO",
        "arm's moment on the vehicle at CO",
    ]
    assert "thrust" not in titles  # open loop: no thrusters recorded
    assert page.evaluate("window.uvmsView.errors") == [] and browser.errors == []


# ------------------------------------------------------------------------------ other results
def _synthetic(n: int, dt: float, dp: bool = True, env: bool = True) -> Results:
    """A result of ``n`` rows at ``dt`` s with every column the viewer draws (DP and contact
    systems): smooth made-up values, for the size, decimation and scene checks."""
    t = np.arange(n) * dt
    cols = {"time": t}
    w = 2 * math.pi / 20.0
    for k, name in enumerate(sg.POSITION):
        cols[name] = 0.1 * (k + 1) * np.sin(w * t + k)
    for k, name in enumerate(sg.EULER):
        cols[name] = 0.05 * np.sin(w * t + 2 * k)
    q0 = np.radians([0, -45, 100, 0, -55, -90])
    for k, name in enumerate(sg.Q):
        cols[name] = q0[k] + 0.2 * np.sin(w * t + k)
    for k, name in enumerate(sg.TAU_MANIPULATOR):
        cols[name] = 100 * np.cos(w * t + k)
    if dp:
        for k, name in enumerate(sg.THRUSTER_FORCE):
            cols[name] = 150 * np.sin(w * t + k) - 40
        for k, name in enumerate(sg.REFERENCE_POSE):
            cols[name] = 0.01 * k * np.ones(n)
    if env:
        for k, name in enumerate(sg.NORMAL_FORCE):
            cols[name] = np.where(t > 1.0, 200.0 * k, 0.0)
        for k, name in enumerate(sg.TIP_NED):
            cols[name] = np.full(n, (2.5475, 0.1, 0.2)[k])
    return Results.from_columns(cols)


@pytest.fixture(scope="module")
def big(tmp_path_factory):
    """A 60 s result at 10 ms with every drawn column (DP + contact, 6001 rows) and its page
    with the valve scenario's scene (int_valve_turn.toml: panel point, valve on)."""
    res = _synthetic(6001, 0.01)
    out, items = write_view(
        [res], tmp_path_factory.mktemp("big") / "one.html", scenarios=[SCENARIO_DIR / "int_valve_turn.toml"]
    )
    return res, out, items


def test_file_size_of_a_60_s_result_and_decimation(tmp_path, big):
    """A 60 s result at 10 ms with every drawn column (DP + contact, 6001 rows) keeps every row
    and stays under the issue's 10 MB; two of them side by side too. The same 60 s at 1 ms
    (60001 rows) is decimated to the display rate (intervention.toml viewer_sample_rate, 100/s:
    6001 rows, exactly the rows at multiples of 10 ms). Its open time and frame rate in the
    browser: benchmarks/bench_view.py (docs/viewer.md); the page opens without errors in
    test_dp_contact_scene."""
    rate = load_intervention()["viewer_sample_rate"]
    assert rate == 100.0
    res, out, items = big
    assert len(items[0].blocks["t"]) == 6001
    assert out.stat().st_size < 10e6, out.stat().st_size
    out2, _ = write_view([res, res], tmp_path / "two.html", labels=["A", "B"])
    assert out2.stat().st_size < 10e6
    fine = _synthetic(60001, 0.001, env=False)
    idx = sample_indices(fine.time, rate)
    assert len(idx) == 6001 and np.array_equal(idx, np.arange(0, 60001, 10))
    v = prepare(fine, label="1 ms")
    assert len(v.blocks["t"]) == 6001 and v.blocks["t"][-1] == fine.time[-1]


def test_dp_contact_scene(big, tab, browser):
    """The 60 s DP + contact result with the valve scenario's scene (int_valve_turn.toml: panel
    point, valve on): the thrust arrows are |f_i| x viewer_thrust_arrow_scale long at the thrusters of
    Table 1.4 posed by the recorded pose, the reference pose's ghost at the recorded reference,
    the panel through the scenario's panel point with intervention.toml's normal, the valve where
    the tool first touched the panel; 1e-9."""
    scn = load_scenario(SCENARIO_DIR / "int_valve_turn.toml")
    res, out, _ = big
    ip, ps = load_intervention(), load_parameters()
    page = load(tab, out)
    i = 555
    s = page.evaluate(f"window.uvmsView.setTime({json.dumps(float(res.time[i]))})")
    info = page.evaluate("window.uvmsView.scene(0)")
    f = sg.THRUSTER_FORCE.stack(res)[i]
    assert np.abs(np.array(s["thrust"]) - f).max() < 1e-12
    P, E = sg.POSITION.stack(res)[i], sg.EULER.stack(res)[i]
    r = thrusters.cad_to_body(ps["minerva2.thruster_positions_cad"]) / 1000.0
    for k, a in enumerate(info["thrust_arrows"]):
        assert a["visible"]
        assert a["length"] == pytest.approx(abs(f[k]) * ip["viewer_thrust_arrow_scale"], abs=1e-9)
        assert np.abs(np.array(a["origin"]) - (P + euler_to_rot(*E) @ r[k])).max() < 1e-9
    assert np.abs(np.array(info["ghost"]) - sg.REFERENCE_POSE.stack(res)[i][:3]).max() < 1e-9
    n = np.asarray(ip["panel_normal"], float)
    pp = np.asarray(scn.fmu_parameters[sg.PANEL_POINT.prefix], float)
    assert abs(np.dot(np.array(info["panel_centre"]) - pp, n)) < 1e-9  # on the scenario's panel plane
    assert info["valve"] is not None and abs(np.dot(np.array(info["valve"]["at"]) - pp, n)) < 1e-9
    assert info["links"] == 6 and info["payload"] is None
    assert browser.errors == []


def test_engine_result_without_joint_angles(tmp_path, run_csv, tab, browser):
    """An engine run records the pose and the joint torques only (uvms_fmu.app.engine_runs), and
    beside it ``<engine>.provenance.json``, the record ``uvms engines`` writes
    (:func:`uvms_fmu.app.provenance.engine_record`, made here for the co-simulation's columns so
    that no engine has to run), in a folder not named after the scenario: the viewer finds the
    scenario from that record alone, and the arm follows the scenario's prescribed trajectory,
    which the recorded joint angles of the co-simulation equal (the arm FMU's mode 0), so the
    page's end effector equals the forward kinematics of the recorded angles (1e-6)."""
    from uvms_fmu.app import provenance

    full = read_results(run_csv)
    keep = ["time"] + list(sg.POSITION + sg.EULER + sg.TAU)
    eng = Results.from_columns({n: full[n] for n in keep})
    d = tmp_path / "engine_run"
    d.mkdir()
    csv = d / "libcosim.csv"
    eng.save(csv, precision="full")
    scn = load_scenario(SCENARIO)
    rec = provenance.engine_record(scn, "libcosim", {"stop_time": STOP}, scn.system, csv)
    provenance.write_json(provenance.engine_record_path(csv), rec)
    out, items = write_view([csv], d / "view.html")
    notes = " ".join(items[0].notes)
    assert "trajectory" in notes and "libcosim.provenance.json" in notes and SCENARIO.name in notes, notes
    page = load(tab, out)
    arm, mount = _models()
    i = ROWS[1]
    s = page.evaluate(f"window.uvmsView.setTime({json.dumps(float(full.time[i]))})")
    P, E, Q = sg.POSITION.stack(full)[i], sg.EULER.stack(full)[i], sg.Q.stack(full)[i]
    assert np.abs(np.array(s["ee_position"]) - _ee_ned(arm, mount, P, E, Q)).max() < TOL
    assert browser.errors == []


def test_two_results_side_by_side(tmp_path, run_csv, tab, browser):
    """``uvms view A B``: two scenes, one slider; state(1) is B's (here A shifted 1 m east)."""
    a = read_results(run_csv)
    cols = {n: np.array(a[n]) for n in a.names}
    cols[sg.POSITION["east"]] = cols[sg.POSITION["east"]] + 1.0
    b_path = tmp_path / "shifted" / "results.csv"
    b_path.parent.mkdir()
    Results.from_columns(cols).save(b_path, precision="full")
    out = tmp_path / "ab.html"
    assert main(["view", str(run_csv), str(b_path), "--out", str(out), "--scenario", str(SCENARIO), str(SCENARIO)]) == 0
    page = load(tab, out)
    assert page.evaluate("window.uvmsView.count") == 2
    i = ROWS[0]
    page.evaluate(f"window.uvmsView.setTime({json.dumps(float(a.time[i]))})")
    sa, sb = page.evaluate("window.uvmsView.state(0)"), page.evaluate("window.uvmsView.state(1)")
    d = np.array(sb["vehicle"]["position"]) - np.array(sa["vehicle"]["position"])
    assert np.abs(d - [0.0, 1.0, 0.0]).max() < 1e-12
    assert np.abs(np.array(sb["ee_position"]) - np.array(sa["ee_position"]) - [0.0, 1.0, 0.0]).max() < 1e-12
    assert browser.errors == []


# ------------------------------------------------------------------------------ user errors
def test_user_errors_are_one_line(tmp_path, run_csv, capsys):
    """A result without the pose columns, three results, an --out that is a folder: exit 2 and
    one line naming the problem."""
    bad = tmp_path / "bad.csv"
    Results.from_columns({"time": [0.0, 0.1], sg.Q["base_yaw"]: [0.0, 0.0]}).save(bad)
    cases = [
        (["view", str(bad), "--scenario", str(SCENARIO)], "vehicle.position_ned.north"),
        (["view", str(run_csv)] * 1 + [str(run_csv), str(run_csv)], "one or two results"),
        (["view", str(run_csv), "--out", str(tmp_path)], "is a folder"),
        (["view", str(run_csv), "--rate", "0"], "--rate 0"),
    ]
    for argv, text in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert text in err and "\n" not in err, err


def test_serve(view_html, run_csv, tmp_path):
    """``--serve``: a local http.server on the file's folder; the page it serves is the file
    (byte for byte). The server is stopped with SIGTERM (exit 143, the CLI's convention)."""
    import subprocess
    import sys
    import urllib.request

    out = tmp_path / "served.html"
    proc = subprocess.Popen(
        [sys.executable, "-m", "uvms_fmu", "view", str(run_csv), "--out", str(out), "--serve", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        url = None
        for line in proc.stdout:
            if line.startswith("serving "):
                url = line.split()[1]
                break
        assert url and url.startswith("http://127.0.0.1:") and url.endswith("/served.html"), url
        with urllib.request.urlopen(url, timeout=30) as r:
            assert r.read() == out.read_bytes()
    finally:
        proc.terminate()
        code = proc.wait(timeout=30)
    assert code == 143, proc.stderr.read()


def test_payload_and_slider(tmp_path, tab, browser):
    """The pick-and-stow scenario's payload (int_pick_stow.toml: intervention.toml's 20 kg object,
    0.0025 m3, grasped at 8.6 s, released at 19 s): a sphere of that volume, at the end effector
    (its centre of mass at the frame-6 origin, payload_com) while held, where it was grasped
    before and where it was released after; positions from the package's forward kinematics
    (1e-9 m). Moving the slider (an input event) sets the time."""
    scn = load_scenario(SCENARIO_DIR / "int_pick_stow.toml")
    res = _synthetic(2201, 0.01, env=False)
    out, items = write_view([res], tmp_path / "pick.html", scenarios=[scn])
    ip = load_intervention()
    pl = items[0].scene["payload"]
    assert pl["volume"] == ip["scenario_payload_volume"] and pl["t_grasp"] == 8.6 and pl["t_release"] == 19.0
    assert pl["radius"] == pytest.approx((3 * 0.0025 / (4 * math.pi)) ** (1 / 3), rel=1e-12)
    page = load(tab, out)
    arm, mount = _models()
    P, E, Q = (g.stack(res) for g in (sg.POSITION, sg.EULER, sg.Q))

    def ee(i):
        return _ee_ned(arm, mount, P[i], E[i], Q[i])

    for t, row in ((5.0, 860), (12.0, 1200), (20.0, 1900)):  # before: at the grasp; held; after: at the release
        page.evaluate(f"window.uvmsView.setTime({t})")
        got = np.array(page.evaluate("window.uvmsView.scene(0)")["payload"])
        assert np.abs(got - ee(row)).max() < 1e-9, (t, got, ee(row))
    page.evaluate(
        "(() => { const s = document.getElementById('slider'); s.value = 5000;"
        " s.dispatchEvent(new Event('input')); })()"
    )
    lo, hi = page.evaluate("window.uvmsView.range")
    assert page.evaluate("window.uvmsView.time()") == pytest.approx(lo + 0.5 * (hi - lo), abs=1e-9)
    assert browser.errors == []


# ------------------------------------------------------------------------------ where the scene comes from
def _pose_only(res, path):
    """``res`` with the pose only (no joint angles, as an engine records it), saved at ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    Results.from_columns({n: res[n] for n in ["time"] + list(sg.POSITION + sg.EULER)}).save(path, precision="full")
    return path


def test_run_result_scene_from_its_provenance(run_csv, tmp_path, capsys):
    """``uvms run``'s sidecar names the scenario and the options the run was given: the viewer
    takes the scene from it (not from the folder's name: a copy in a folder named after no
    scenario, its sidecar recording ``--set thesis``, is drawn with the thesis set's mount,
    mount.toml, which differs from the default's by more than 1 mm). A sidecar naming a
    scenario file that is not there, and a result with neither a sidecar nor a scenario named
    as its folder: exit 2 and one line naming the file and ``--scenario``."""
    from uvms_fmu.cosim.results import stats_path

    v = prepare(run_csv)
    assert "results.stats.json" in v.notes[0] and SCENARIO.name in v.notes[0], v.notes
    d = tmp_path / "copied"
    d.mkdir()
    (d / "results.csv").write_bytes(run_csv.read_bytes())
    info = json.loads(stats_path(run_csv).read_text())
    info["metadata"]["overrides"]["set"] = "thesis"
    (d / "results.stats.json").write_text(json.dumps(info))
    v = prepare(d / "results.csv")
    thesis, default = (MountModel.from_parameters(load_parameters(s)) for s in ("thesis", "default"))
    assert np.abs(thesis.r - default.r).max() > 1e-3
    assert np.abs(np.array(v.scene["geometry"]["mount"]["r"]) - thesis.r).max() < 1e-15
    assert "--set" in v.notes[0] and "'thesis'" in v.notes[0], v.notes
    info["metadata"]["scenario"]["path"] = str(tmp_path / "gone.toml")
    (d / "results.stats.json").write_text(json.dumps(info))
    for needle in ("gone.toml", "copied.toml"):
        assert main(["view", str(d / "results.csv"), "--out", str(d / "v.html")]) == 2
        err = capsys.readouterr().err.strip()
        assert needle in err and "--scenario" in err and "\n" not in err, err
        (d / "results.stats.json").unlink(missing_ok=True)


SWEEP_SPEC = """[sweep]
name = "sw"
scenario = "{base}"
metrics = ["steady_pitch_deg"]
steady_window = 0.1
[grid]
"joint.shoulder_pitch_deg" = [-40.0]
"""


def test_sweep_case_scene(tmp_path):
    """A sweep case (8.2.2 with the shoulder pitch starting at -40 deg instead of eq. 8.2's -60):
    written with ``--write-cases`` and run with ``uvms run`` (0.1 s), the viewer finds the case
    file from the run's sidecar with no option (its trajectory starts at -40 deg); and from the
    sweep store's case record (``OUT/sw/cases/<key>.json`` with the provenance a worker stores,
    :func:`uvms_fmu.app.provenance.case_record`), the case's scenario is rebuilt from the spec,
    the base scenario and the sweep's values: a result without joint angles gets them from that
    trajectory, equal to the angles the case's run recorded (the arm FMU's mode 0 follows the
    same trajectory; 1e-12 rad)."""
    from uvms_fmu.app.provenance import case_record
    from uvms_fmu.app.sweep import check_sweep
    from uvms_fmu.app.sweep.runner import case_scenario
    from uvms_fmu.app.sweep.store import Store
    from uvms_fmu.app.view import find_source

    spec = tmp_path / "sw.toml"
    spec.write_text(SWEEP_SPEC.format(base=SCENARIO))
    cases = check_sweep(spec, write_cases=tmp_path / "cases", log=lambda *a: None)
    case_file = tmp_path / "cases" / "sw" / "case_0000.toml"
    out = tmp_path / "results"
    argv = ["run", str(case_file), "--stop-time", "0.1", "--out", str(out), "--precision", "full"]
    assert main(argv + ["--no-plot", "--quiet"]) == 0
    res_path = out / "case_0000" / "results.csv"
    src = find_source(res_path)
    assert "case_0000.toml" in src.note and "results.stats.json" in src.note, src.note
    assert src.scenario.trajectory(0.0)[0][1] == pytest.approx(math.radians(-40.0), abs=1e-15)
    assert load_scenario(SCENARIO).trajectory(0.0)[0][1] == pytest.approx(math.radians(-60.0), abs=1e-15)
    scn, _ = case_scenario(cases[0])
    store = Store(tmp_path / "sweeps" / "sw")
    store.put({"key": cases[0]["key"], "index": 0, "status": "ok", "provenance": case_record(cases[0], scn)})
    rec = read_results(res_path)
    v = prepare(_pose_only(rec, tmp_path / "pose" / "results.csv"), scenario=store.path(cases[0]["key"]))
    assert "sweep case 0 of sw.toml" in v.notes[0], v.notes
    assert np.abs(v.blocks["q"] - sg.Q.stack(rec)).max() < 1e-12


def test_user_system_result(tmp_path):
    """A user's system file (docs/systems.md: ``extends`` the package's contact system) and a
    scenario beside it, outside ``scenarios/`` (int_valve_turn's tables): ``uvms run`` (0.1 s),
    then the viewer with no option finds the scenario from the sidecar and the contact
    environment from the system, the panel through the scenario's ``env.panel_point`` (2.5475 m
    north, not the FMU's default; exact). A system that names the environment ``contact`` (the
    package's FMU without its record): its columns and parameters are drawn as the
    environment's (the panel point of the scenario's ``contact.panel_point``; the contact
    forces of the ``contact.*`` columns, exactly)."""
    from fmpy import read_model_description

    from uvms_fmu.app.system import FMU_DIR

    (tmp_path / "my_system.toml").write_text('[system]\nname = "My_UVMS"\nextends = "uvms_contact"\n')
    text = (SCENARIO_DIR / "int_valve_turn.toml").read_text()
    (tmp_path / "my_valve.toml").write_text(text.replace('system = "uvms_contact"', 'system = "my_system.toml"'))
    out = tmp_path / "results"
    assert (
        main(["run", str(tmp_path / "my_valve.toml"), "--stop-time", "0.1", "--out", str(out), "--no-plot", "--quiet"])
        == 0
    )
    v = prepare(out / "my_valve" / "results.csv")
    assert "my_valve.toml" in v.notes[0], v.notes
    md = read_model_description(str(FMU_DIR / "ContactEnvironment.fmu"), validate=False)
    default = [float(x.start) for x in md.modelVariables if x.name.startswith("panel_point.")]
    assert v.scene["env"]["panel_point"] == [2.5475, 0.0, 0.0] != default

    # the environment under another instance name
    contact = [
        '["vehicle.position_ned", "contact.position_ned"]',
        '["vehicle.quaternion", "contact.quaternion"]',
        '["arm.ee_position", "contact.ee_position"]',
        '["contact.wrench_ee", "arm.wrench_ee"]',
    ]
    (tmp_path / "renamed.toml").write_text(
        '[system]\nname = "Renamed"\nextends = "uvms_armctl"\nconnections = [' + ", ".join(contact) + "]\n"
        f'[components]\ncontact = {{ fmu = "{FMU_DIR / "ContactEnvironment.fmu"}" }}\n'
    )
    body = text.replace('system = "uvms_contact"', 'system = "renamed.toml"').replace('"env.', '"contact.')
    body = body.replace("[2.5475, 0.0, 0.0]", "[2.25, 0.0, 0.0]")
    (tmp_path / "renamed_valve.toml").write_text(body)
    res = _synthetic(201, 0.01)
    cols = {n.replace(f"{sg.ENV}.", "contact.", 1): res[n] for n in res.names}
    v = prepare(Results.from_columns(cols), scenario=tmp_path / "renamed_valve.toml")
    assert v.scene["env"]["panel_point"] == [2.25, 0.0, 0.0]
    assert np.array_equal(v.blocks["contact"], sg.NORMAL_FORCE.stack(res))
