"""YAML numbers are numbers however they are written."""

from __future__ import annotations

import math

from etv_core.yaml_load import load


def test_yaml12_floats_and_yaml11_leftovers():
    doc = load("a: 1e3\nb: 1.0e300\nc: 3\nd: .5\ne: -2E-4\nf: .inf\ng: 1.5\nh: abc\nk: [1e-5, 2]")
    assert doc["a"] == 1000.0 and isinstance(doc["a"], float)
    assert doc["b"] == 1e300 and doc["c"] == 3 and isinstance(doc["c"], int)
    assert doc["d"] == 0.5 and doc["e"] == -2e-4 and math.isinf(doc["f"])
    assert doc["g"] == 1.5 and doc["h"] == "abc" and doc["k"] == [1e-5, 2]
    assert math.isnan(load("x: .nan")["x"]) and load("x: '1e3'")["x"] == "1e3"
