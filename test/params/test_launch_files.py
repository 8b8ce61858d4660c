"""The values a launch gives a vessel's node in a namespace (no files written)."""

from vessel_control.params.launch_files import any_namespace_values

DOCUMENT = {
    "/**": {"rate_hz": 100.0, "use_sim_time": True},
    "/**/plant_simulator": {"integrator": "rk4", "substeps": 10},
    "plant_simulator": {"substeps": 20, "frame_id": "odom"},
    "/vessel1/plant_simulator": {"frame_id": "vessel1/odom"},
    "/vessel2/plant_simulator": {"frame_id": "vessel2/odom"},
    "adaptive_controller": {"gains.k_p": 10.0},
}


def test_later_sections_win_and_builtins_are_left_to_the_launch():
    assert any_namespace_values(DOCUMENT, "plant_simulator", "/vessel1") == {
        "rate_hz": 100.0, "integrator": "rk4", "substeps": 20, "frame_id": "vessel1/odom"}


def test_another_namespace_and_another_node_take_only_their_own():
    assert any_namespace_values(DOCUMENT, "plant_simulator", "vessel2/")["frame_id"] == \
        "vessel2/odom"
    assert any_namespace_values(DOCUMENT, "adaptive_controller", "vessel1") == {
        "rate_hz": 100.0, "gains.k_p": 10.0}


def test_no_namespace_reads_the_bare_and_rooted_names():
    document = {"plant_simulator": {"substeps": 20}, "/plant_simulator": {"substeps": 30}}
    assert any_namespace_values(document, "plant_simulator", "") == {"substeps": 30}
