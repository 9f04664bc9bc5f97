"""YAML numbers are numbers however they are written."""

from __future__ import annotations

import math

import pytest

from etv_core import yaml_load
from etv_core.errors import ParameterError
from etv_core.yaml_load import load


def test_yaml12_floats_and_yaml11_leftovers():
    doc = load("a: 1e3\nb: 1.0e300\nc: 3\nd: .5\ne: -2E-4\nf: .inf\ng: 1.5\nh: abc\nk: [1e-5, 2]")
    assert doc["a"] == 1000.0 and isinstance(doc["a"], float)
    assert doc["b"] == 1e300 and doc["c"] == 3 and isinstance(doc["c"], int)
    assert doc["d"] == 0.5 and doc["e"] == -2e-4 and math.isinf(doc["f"])
    assert doc["g"] == 1.5 and doc["h"] == "abc" and doc["k"] == [1e-5, 2]
    assert math.isnan(load("x: .nan")["x"]) and load("x: '1e3'")["x"] == "1e3"


def test_load_file_names_the_file_and_the_line_of_a_parse_error(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text("rate: 1e3\n")
    assert yaml_load.load_file(good) == {"rate": 1000.0}
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: 1\nb: [1, 2\n")
    with pytest.raises(ParameterError, match=r"bad\.yaml: invalid YAML at line 3"):
        yaml_load.load_file(bad)
    with pytest.raises(ParameterError, match=r"missing\.yaml: cannot read"):
        yaml_load.load_file(tmp_path / "missing.yaml")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ParameterError, match="not a text file"):
        yaml_load.load_file(binary)


def test_shipped_takes_a_bare_name_from_the_folder_and_a_path_as_given(tmp_path, monkeypatch):
    folder = tmp_path / "shipped"
    folder.mkdir()
    (folder / "paper.yaml").write_text("{}\n")

    def known():
        return ["paper"]

    assert yaml_load.shipped("paper", folder, "scenario", known) == folder / "paper.yaml"
    assert yaml_load.shipped("my.yaml", folder, "scenario", known).name == "my.yaml"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper").mkdir()  # a folder of that name here does not shadow the shipped file
    assert yaml_load.shipped("paper", folder, "scenario", known) == folder / "paper.yaml"
    with pytest.raises(ParameterError, match="unknown scenario 'nope'; known: paper"):
        yaml_load.shipped("nope", folder, "scenario", known)
