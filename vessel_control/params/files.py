"""
Parameters files: reading them as ROS does, and finding the package's own.

No rclpy: a ROS 2 parameters YAML file is read with PyYAML and flattened to the dotted
names the nodes declare, so the offline tools read the same files as ``--params-file``.
"""

import os
import sys

from vessel_control.core.errors import ParameterError

__all__ = ["config_search_path", "load_parameters_file", "node_parameters", "package_root",
           "read_yaml_file", "resolve_config"]


def _flatten(mapping, prefix=""):
    out = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def _yaml_problem(exc):
    """Say where a YAML error is and what it is, on one line, with the fix."""
    mark = getattr(exc, "problem_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return (f"not valid YAML{f' at {where}' if where else ''}: {problem}; fix the file's "
            f"syntax (keys end with ':', nesting by spaces, no tabs)")


def _loader():
    """Return a safe YAML loader that reads any tag as the plain value under it, as rcl does."""
    import yaml

    class Loader(yaml.SafeLoader):
        """SafeLoader that ignores tags (launch_ros writes ``!!python/tuple`` lists)."""

    def plain(loader, suffix, node):
        if isinstance(node, yaml.MappingNode):
            return loader.construct_mapping(node)
        if isinstance(node, yaml.SequenceNode):
            return loader.construct_sequence(node)
        return loader.construct_scalar(node)

    Loader.add_multi_constructor("", plain)
    return Loader


def read_yaml_file(path):
    """
    Return the YAML document of ``path``, tags read as the plain values under them.

    Raises
    ------
    FileNotFoundError, OSError
        If the file cannot be read.
    ParameterError
        If it is not YAML: ``<path>: not valid YAML at line L, column C: ...; fix ...``.

    """
    import yaml

    with open(path, encoding="utf-8") as stream:
        try:
            return yaml.load(stream, Loader=_loader())  # noqa: S506 - a safe loader
        except yaml.YAMLError as exc:
            raise ParameterError(f"{path}: {_yaml_problem(exc)}") from None


def load_parameters_file(path):
    """
    Read a ROS 2 parameters YAML file: ``{node key: {dotted name: value}}``.

    Node keys are as written (``/**``, ``plant_simulator``, ``/ns/plant_simulator``);
    nested mappings below ``ros__parameters`` flatten to dotted names, as ROS does.

    Raises
    ------
    FileNotFoundError
        If there is no such file.
    ParameterError
        If the file is not YAML (naming the line and column) or not a mapping of node
        keys to ``ros__parameters`` mappings.

    """
    document = read_yaml_file(path)
    if not isinstance(document, dict):
        raise ParameterError(f"{path}: a parameters file must be a mapping of node names, "
                             f"each holding a 'ros__parameters' mapping")
    out = {}
    for node, body in document.items():
        if not isinstance(body, dict) or set(body) != {"ros__parameters"} or not isinstance(
                body["ros__parameters"], dict):
            raise ParameterError(
                f"{path}: entry {node!r} must hold exactly one 'ros__parameters' mapping")
        out[str(node)] = _flatten(body["ros__parameters"])
    return out


def node_parameters(document, node_name, namespace="/"):
    """
    Return the values a node named ``node_name`` gets from a loaded parameters file.

    ``/**`` applies first, then ``node_name`` and ``/namespace/node_name``; parameters that
    rclpy declares itself (``use_sim_time``, ...) are left out.
    """
    full = "/" + "/".join(part for part in (namespace.strip("/"), node_name) if part)
    values = {}
    for key in ("/**", node_name, full):
        values.update(document.get(key, {}))
    for builtin in ("use_sim_time", "start_type_description_service"):
        values.pop(builtin, None)
    return values


def package_root():
    """Return the directory that holds the package's source checkout (setup.py, config/)."""
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def config_search_path():
    """Directories searched for the package's own ``config`` files, in order."""
    dirs = [os.path.join(package_root(), "config")]
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(os.path.join(get_package_share_directory("vessel_control"), "config"))
    except Exception:  # noqa: BLE001 - no ament index, or the package is not in it
        pass
    dirs.append(os.path.join(sys.prefix, "share", "vessel_control", "config"))
    return dirs


def resolve_config(path, subfolder=""):
    """
    Find a configuration file: ``path`` as given, else in the package's config dirs.

    ``config/ellipse.yaml``, ``ellipse.yaml`` and ``ellipse`` all name the packaged
    ``ellipse.yaml``, whether from a source checkout, a pip install or a colcon install;
    with ``subfolder`` (``"sweeps"``) the packaged files are looked for in that folder of
    the config dirs.

    Raises
    ------
    FileNotFoundError
        Listing the places searched.

    """
    if os.path.isfile(path):
        return os.path.abspath(path)
    name = os.path.basename(path)
    names = [name] if name.endswith((".yaml", ".yml")) else [name + ".yaml", name]
    searched = [os.path.abspath(path)]
    for directory in config_search_path():
        for candidate in names:
            full = os.path.join(directory, subfolder, candidate)
            searched.append(full)
            if os.path.isfile(full):
                return full
    raise FileNotFoundError(f"no configuration file {path!r}; looked in: {', '.join(searched)}")
