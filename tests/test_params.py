"""Parameter files: every validation rule rejects a broken file, naming the key and the file."""

import re
import shutil

import numpy as np
import pytest

from uvms_fmu.errors import ParameterError
from uvms_fmu.physics.params import DATA_DIR, SCHEMA, load_parameters


@pytest.fixture
def data(tmp_path):
    d = tmp_path / "data"
    shutil.copytree(DATA_DIR, d)
    return d


def set_value(path, key, new_value_toml):
    text = path.read_text()
    pat = re.compile(rf"(\[{re.escape(key)}\]\s*\nvalue\s*=\s*)(.*?)(\nunit\s*=)", re.S)
    assert pat.search(text), key
    path.write_text(pat.sub(lambda m: m.group(1) + new_value_toml + m.group(3), text, count=1))


def test_every_entry_has_value_unit_source():
    ps = load_parameters()
    assert len(ps.entries) == sum(len(v) for v in SCHEMA.values())
    for key, e in ps.entries.items():
        assert e.unit and e.source, key


@pytest.mark.parametrize(
    "file,key,value,reason",
    [
        ("minerva2", "mass", "-5.0", "must be > 0"),
        ("minerva2", "volume", "-1.0", "must be > 0"),
        ("orion7r", "mass_air", "0.0", "must be > 0"),
        ("minerva2", "mass", "nan", "must be finite"),
        ("minerva2", "r_b", "[0.0, 0.0]", "shape"),
        ("minerva2", "inertia_cg", "[[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]", "symmetric"),
        ("minerva2", "inertia_cg", "[[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]", "positive definite"),
        (
            "minerva2",
            "added_mass",
            "[[-1.0,0,0,0,0,0],[0,1.0,0,0,0,0],[0,0,1.0,0,0,0],[0,0,0,1.0,0,0],[0,0,0,0,1.0,0],[0,0,0,0,0,1.0]]",
            "positive semi-definite",
        ),
        ("orion7r", "drag_enabled", '"maybe"', "true or false"),
        ("environment", "rho", '"salty"', "numeric"),
    ],
)
def test_bad_value_rejected_with_key_and_file(data, file, key, value, reason):
    set_value(data / f"{file}.toml", key, value)
    with pytest.raises(ParameterError) as exc:
        load_parameters(data_dir=data)
    msg = str(exc.value)
    assert f"{file}.{key}" in msg and f"{file}.toml" in msg and reason in msg


def test_missing_entry_and_missing_source(data):
    p = data / "mount.toml"
    p.write_text(p.read_text().replace('source = "assumption: frame 0 rotated', 'sauce = "assumption: frame 0 rotated'))
    with pytest.raises(ParameterError, match=r"mount\.rpy.*no 'source'"):
        load_parameters(data_dir=data)
    p.write_text("[position]\nvalue = [1.0, 0.0, 0.0]\nunit = 'm'\nsource = 'x'\n")
    with pytest.raises(ParameterError, match=r"mount\.rpy.*missing"):
        load_parameters(data_dir=data)


def test_unknown_key_malformed_toml_and_bad_set(data):
    p = data / "environment.toml"
    p.write_text(p.read_text() + '\n[salinity]\nvalue = 35.0\nunit = "g/kg"\nsource = "x"\n')
    with pytest.raises(ParameterError, match=r"environment\.salinity.*unknown"):
        load_parameters(data_dir=data)
    p.write_text("[rho\nvalue = 1")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_parameters(data_dir=data)
    with pytest.raises(ParameterError, match="unknown set 'nope'"):
        load_parameters("nope")


def test_overrides_validated():
    ps = load_parameters(overrides={"minerva2.mass": 1800.0})
    assert ps["minerva2.mass"] == 1800.0
    with pytest.raises(ParameterError, match=r"minerva2\.mass.*must be > 0"):
        load_parameters(overrides={"minerva2.mass": -1.0})
    with pytest.raises(ParameterError, match=r"minerva2\.colour.*unknown parameter"):
        load_parameters(overrides={"minerva2.colour": 1.0})


def test_thesis_set_overrides_mount_and_cob():
    d, t = load_parameters("default"), load_parameters("thesis")
    assert not np.allclose(d["mount.position"], t["mount.position"])
    assert "calibrated" in t.entries["mount.position"].source
