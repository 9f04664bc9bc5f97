"""The shipped Foxglove and PlotJuggler layouts name only contract topics."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from importlib.resources import files

from etv_core import contract

LAYOUTS = files("etv_bringup") / "layouts"
FOXGLOVE = json.loads((LAYOUTS / "etv_foxglove.json").read_text(encoding="utf-8"))
PLOTJUGGLER = ET.fromstring((LAYOUTS / "etv_plotjuggler.xml").read_bytes())
SHOWN = {  # what the layouts are for (issue 14)
    contract.REFERENCE,
    contract.ANGLE,
    contract.ESTIMATE_ANGLE,
    contract.VOLTAGE,
    contract.TRUTH_VELOCITY,
    contract.ESTIMATE_VELOCITY,
    contract.TRUTH_CURRENT,
}


def _panels(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _panels(node["first"]) + _panels(node["second"])


def _script_topics(source: str) -> tuple[list[str], str]:
    inputs = re.search(r"export const inputs = \[([^\]]*)\]", source).group(1)
    output = re.search(r'export const output = "([^"]+)"', source).group(1)
    return re.findall(r'"([^"]+)"', inputs), output


def test_foxglove_layout_names_contract_topics_only():
    config = FOXGLOVE["configById"]
    assert sorted(_panels(FOXGLOVE["layout"])) == sorted(config)  # every panel placed once
    derived = {}
    for node in FOXGLOVE["userNodes"].values():
        inputs, output = _script_topics(node["sourceCode"])
        assert set(inputs) <= set(contract.DATA_TOPICS), inputs
        assert output.startswith("/studio_script/")
        derived[output] = inputs
    plotted = set()
    for panel, cfg in config.items():
        if panel.startswith("Plot!"):
            for path in cfg["paths"]:
                if re.fullmatch(r"-?\d+(\.\d+)?", path["value"]):
                    continue  # a reference line (the supply limits)
                topic, _, field = path["value"].partition(".")
                assert field == "data", path["value"]  # std_msgs/Float64
                assert topic in contract.DATA_TOPICS or topic in derived, topic
                plotted.update(derived.get(topic, [topic]))
        else:
            assert cfg["topicToRender"] == contract.DIAGNOSTICS
    assert SHOWN <= plotted


def test_plotjuggler_layout_names_contract_topics_only():
    snippets = {s.get("name"): s for s in PLOTJUGGLER.iter("snippet")}

    def series(name: str) -> str:
        assert name.endswith("/data"), name  # std_msgs/Float64 -> <topic>/data
        topic = name.removesuffix("/data")
        assert topic in contract.DATA_TOPICS, topic
        return topic

    plotted = set()
    for snippet in snippets.values():
        sources = [snippet.findtext("linked_source")]
        sources += [v.text for v in snippet.find("additional_sources")]
        plotted.update(series(s) for s in sources)
    for curve in PLOTJUGGLER.iter("curve"):
        name = curve.get("name")
        if name not in snippets:
            plotted.add(series(name))
    selected = PLOTJUGGLER.find(".//plugin[@ID='ROS2 Topic Subscriber']/selected_topics")
    assert set(selected.get("value").split(";")) == set(contract.TOPIC_TYPES)
    assert SHOWN <= plotted
