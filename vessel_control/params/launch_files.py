"""
A node's values in a launch: ``-p`` rules instead of temporary files.

A dict given to launch_ros as a node's parameters becomes a ``launch_params_*`` file in the
temporary folder that launch_ros never removes (ros2/launch_ros#5), and a namespaced copy
of a parameters file written by a launch outlives a launch that dies of SIGTERM. The
package's launch files therefore give per-node values as ``-p name:=value`` rules (after the
parameters file, so that they win), and a vessel in a namespace the values its sections
give it, so that a launch leaves no file behind whatever stops it.

The launch_ros types are imported by the caller; this module only selects the values
(no ROS).
"""

__all__ = ["any_namespace_values"]

#: Parameters every node declares itself; a launch sets them explicitly.
_BUILTIN = ("use_sim_time", "start_type_description_service")


def any_namespace_values(document, node_name, namespace):
    """
    Return the values a node named ``node_name`` in ``namespace`` takes from a file.

    The package's rule for a vessel in a namespace: the file's sections by bare node name
    reach it there too. In order, later winning: ``/**``, ``/**/<node_name>``,
    ``<node_name>``, ``/<namespace>/<node_name>``.

    Parameters
    ----------
    document : dict
        A loaded parameters file (:func:`vessel_control.params.files.load_parameters_file`).
    node_name, namespace : str
        The node's name and namespace (with or without slashes).

    """
    space = namespace.strip("/")
    full = f"/{space}/{node_name}" if space else f"/{node_name}"
    values = {}
    for key in ("/**", f"/**/{node_name}", node_name, full):
        values.update(document.get(key, {}))
    for builtin in _BUILTIN:
        values.pop(builtin, None)
    return values
