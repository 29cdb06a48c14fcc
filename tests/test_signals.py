"""One vocabulary for the FMU boundary (issue 9 item 2): the signal names app modules use are
defined once, in uvms_fmu/app/signals.py, and exist in the FMUs.

* every group and scalar of ``signals`` is a variable of the built FMU of its instance (the FMUs'
  own model descriptions are the source of truth), and every instance name is a system's;
* no other module of ``uvms_fmu/app`` spells out such a name as a string (a literal or an
  f-string that *is* a name, e.g. ``"vehicle.euler.pitch"`` or ``f"vehicle.euler.{a}"``);
  docstrings and help texts that mention names are prose, not copies, and are not counted.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from fmpy import read_model_description

from uvms_fmu.app import signals
from uvms_fmu.app.system import ALL_FMUS

APP = Path(signals.__file__).parent
#: modules allowed to spell instance.variable names: the vocabulary itself and the system
#: definitions (their wiring tables are the data the names come from)
ALLOWED = {"signals.py", "system.py"}


def _prefixes() -> tuple[str, ...]:
    return tuple(g.prefix for g in signals.GROUPS) + signals.SCALARS


@pytest.fixture(scope="module")
def variables(uvms_fmus):
    out = {}
    for inst, (_, mid) in ALL_FMUS.items():
        md = read_model_description(str(uvms_fmus / f"{mid}.fmu"), validate=False)
        out[inst] = {v.name for v in md.modelVariables}
    return out


def test_every_signal_is_a_variable_of_its_fmu(variables):
    assert {g.instance for g in signals.GROUPS} <= set(ALL_FMUS)
    for g in signals.GROUPS:
        names = [n.split(".", 1)[1] for n in g.names]
        missing = [n for n in names if n not in variables[g.instance]]
        assert not missing, f"{g.prefix}: not in {ALL_FMUS[g.instance][1]}.fmu: {missing}"
        # and the group is the whole vector: no component of the FMU's variable left out
        fmu_side = {
            v for v in variables[g.instance] if v.startswith(g.variable + ".") or v.startswith(g.variable + "[")
        }
        assert fmu_side == set(names), (g.prefix, sorted(fmu_side ^ set(names)))
    for s in signals.SCALARS:
        inst, var = s.split(".", 1)
        assert var in variables[inst], s


def test_group_names_and_access():
    """The names follow FMI 2.0's structured naming (section 2.2.9) as the FMU tables write them."""
    assert signals.EULER.names == ("vehicle.euler.roll", "vehicle.euler.pitch", "vehicle.euler.yaw")
    assert signals.EULER["pitch"] == "vehicle.euler.pitch"
    assert signals.THRUSTER_FORCE[1] == "dp.thruster_force[1]" and len(signals.THRUSTER_FORCE) == 7
    assert signals.POSITION + signals.EULER == list(signals.POSITION.names) + list(signals.EULER.names)
    with pytest.raises(KeyError, match="no component 'heave'"):
        signals.POSITION["heave"]


def _name_strings(path: Path) -> list[tuple[int, str]]:
    """(line, text) of every string in ``path`` that starts with a signal's name (literals and
    the leading literal part of f-strings), docstrings excluded."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docstrings.add(id(first.value))
    for node in ast.walk(tree):  # an f-string's literal parts are judged with the f-string
        if isinstance(node, ast.JoinedStr):
            docstrings.update(id(v) for v in node.values if isinstance(v, ast.Constant))
    prefixes = _prefixes()
    hits = []
    for node in ast.walk(tree):
        text = None
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            text = node.value
        elif isinstance(node, ast.JoinedStr) and node.values and isinstance(node.values[0], ast.Constant):
            text = str(node.values[0].value)
        if text and any(text == p or text.startswith(p + ".") or text.startswith(p + "[") for p in prefixes):
            hits.append((node.lineno, text))
    return hits


def test_no_app_module_copies_a_signal_name(tmp_path):
    # the checker itself finds a copy (it would otherwise pass vacuously); the probe in a
    # temporary folder, not in the checkout (other test workers check that it stays unchanged)
    probe = tmp_path / "_signals_probe.py"
    probe.write_text('X = "vehicle.euler.pitch"\nY = [f"arm.q.{j}" for j in "ab"]\n', encoding="utf-8")
    assert [t for _, t in _name_strings(probe)] == ["vehicle.euler.pitch", "arm.q."]
    copies = {p.name: _name_strings(p) for p in sorted(APP.glob("*.py")) if p.name not in ALLOWED}
    copies = {k: v for k, v in copies.items() if v}
    assert not copies, f"signal names spelled out outside uvms_fmu/app/signals.py: {copies}"
