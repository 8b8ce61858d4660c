"""The ready-made views (views/): RViz's config and Foxglove's layout name what is published."""

import json
import os
import re

import yaml

from vessel_control.messages.read import internal_field_names, INTERNAL_NAMES
from vessel_control.nodes.vessel_markers import ERROR_NAMES

VIEWS = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__)))), "views")


def _panels(tree):
    """Every panel id of a Foxglove layout's mosaic tree."""
    if isinstance(tree, str):
        return [tree]
    return _panels(tree["first"]) + _panels(tree["second"])


def test_rviz_shows_the_markers_and_the_reference_in_the_odometry_frame():
    with open(os.path.join(VIEWS, "vessel.rviz"), encoding="utf-8") as stream:
        config = yaml.safe_load(stream)["Visualization Manager"]
    assert config["Global Options"]["Fixed Frame"] == "odom"
    topics = {display["Class"]: display.get("Topic", {}).get("Value")
              for display in config["Displays"]}
    assert topics["rviz_default_plugins/MarkerArray"] == "/markers"
    assert topics["rviz_default_plugins/Path"] == "/reference/path"


def test_the_foxglove_layout_plots_the_published_errors_band_command_and_k_hat():
    with open(os.path.join(VIEWS, "foxglove_layout.json"), encoding="utf-8") as stream:
        layout = json.load(stream)
    panels = layout["configById"]
    assert sorted(_panels(layout["layout"])) == sorted(panels)
    assert panels["3D!vessel"]["topics"]["/markers"]["visible"]
    assert panels["DiagnosticSummary!diagnostics"]["topicToRender"] == "/diagnostics"
    paths = {path["label"]: path["value"] for key, panel in panels.items()
             if key.startswith("Plot!") for path in panel["paths"]}
    errors = r"/vessel_markers/errors\.position\[(\d)\]"
    for label, name in (("e_x", "e_x"), ("e_y", "e_y"), ("e_psi", "e_psi"),
                        ("+band", "band_upper"), ("-band", "band_lower")):
        assert ERROR_NAMES[int(re.fullmatch(errors, paths[label]).group(1))] == name
    fields = internal_field_names(INTERNAL_NAMES)
    internals = r"/adaptive_controller/internals\.position\[(\d+)\]"
    for label, name in (("K_x", "k_hat.0"), ("K_y", "k_hat.1"), ("K_psi", "k_hat.2")):
        assert fields[int(re.fullmatch(internals, paths[label]).group(1))] == name
    assert paths["X"] == "/cmd_wrench.wrench.force.x"
    assert paths["N"] == "/cmd_wrench.wrench.torque.z"
