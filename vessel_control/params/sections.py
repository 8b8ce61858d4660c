"""
Which sections of a parameters file apply to a node, by the rules of rcl (no rclpy).

A section's key names nodes by their fully qualified name: a key without a leading slash
gets one (``plant_simulator`` is ``/plant_simulator``, only outside any namespace),
``*`` stands for one name segment and ``**`` for any number of them, none included
(``/**`` is every node, ``/**/plant_simulator`` a plant simulator in any namespace,
``/*/plant_simulator`` one in a namespace of one segment). A node given a parameters file
none of whose sections applies to it would run on its defaults without a word, so
:func:`section_problem` says so, naming the file's sections and the fix.
"""

import difflib
import re

__all__ = ["applying_sections", "params_files_in_args", "section_applies", "section_keys",
           "section_problem"]


def _pattern(key):
    """Return the regular expression of a section key, as rcl matches it."""
    name = key if key.startswith("/") else "/" + key
    parts = []
    for segment in name.strip("/").split("/"):
        if segment == "**":
            parts.append(r"(/[^/]+)*")
        elif segment == "*":
            parts.append(r"/[^/]+")
        else:
            parts.append("/" + re.escape(segment).replace(r"\*", "[^/]*"))
    return re.compile("".join(parts))


def section_keys(document):
    """
    Return the node keys of a parameters file's YAML document, as rcl reads them.

    A key holding ``ros__parameters`` is a section; a key holding other keys is a
    namespace (``/ns: {plant_simulator: {ros__parameters: ...}}`` is ``/ns/plant_simulator``).
    """
    keys = []

    def walk(prefix, mapping):
        for key, body in mapping.items():
            name = f"{prefix.rstrip('/')}/{key}" if prefix else str(key)
            if isinstance(body, dict) and "ros__parameters" in body:
                keys.append(name)
            elif isinstance(body, dict):
                walk(name, body)

    if isinstance(document, dict):
        walk("", document)
    return keys


def section_applies(key, node_name):
    """
    Return whether the section ``key`` of a parameters file applies to a node.

    Parameters
    ----------
    key : str
        The section's key as written: ``/**``, ``plant_simulator``, ``/ns/plant_simulator``,
        ``/**/plant_simulator``, ``/*/plant_simulator``.
    node_name : str
        The node's fully qualified name (``/ns/plant_simulator``), remappings applied.

    """
    return _pattern(str(key)).fullmatch(node_name) is not None


def applying_sections(keys, node_name):
    """Return the keys among ``keys`` that apply to the node ``node_name`` (fully qualified)."""
    return [key for key in keys if section_applies(key, node_name)]


def _hints(keys, node_name, default_name):
    """Say which section was probably meant for the node, and why it does not apply."""
    base = node_name.rstrip("/").split("/")[-1]
    hints = []
    for key in keys:
        last = str(key).rstrip("/").split("/")[-1]
        if last == base:
            hints.append(f"{key} names a node of that name in another namespace (write "
                         f"/**/{base} for any namespace)")
        elif default_name and last == default_name:
            hints.append(f"{key} is for a node named {default_name}, and this one was "
                         f"renamed {base}")
    if not hints:
        lasts = {str(key).rstrip("/").split("/")[-1]: key for key in keys}
        close = difflib.get_close_matches(base, list(lasts), n=1, cutoff=0.75)
        if close:
            hints.append(f"is {lasts[close[0]]} a misspelling of {base}?")
    return hints


def section_problem(path, keys, node_name, default_name=None):
    """
    Say why the parameters file ``path`` gives the node nothing, or return None if it does.

    Parameters
    ----------
    path : str
        The file, as the node was given it (for the message).
    keys : sequence of str
        The file's section keys, as written.
    node_name : str
        The node's fully qualified name (``/test_controller``).
    default_name : str, optional
        The node's name before any remapping (``adaptive_controller``), for the hint.

    Returns
    -------
    str or None
        ``--params-file <path> has no section for <node> (sections: ...); name the node
        in the file or use /**``, or None when a section applies.

    """
    keys = [str(key) for key in keys]
    if applying_sections(keys, node_name):
        return None
    listed = ", ".join(keys) if keys else "none"
    hints = "".join(f"; {hint}" for hint in _hints(keys, node_name, default_name))
    return (f"--params-file {path} has no section for {node_name} (sections: {listed})"
            f"{hints}; name the node in the file or use /**")


def params_files_in_args(args):
    """
    Return the files given with ``--params-file`` among the ROS arguments of ``args``.

    ROS arguments are those after ``--ros-args``, up to a ``--`` (or the end); a
    ``--params-file`` elsewhere belongs to the program, not to ROS.
    """
    files = []
    in_ros = False
    items = list(args or ())
    for index, item in enumerate(items):
        if item == "--ros-args":
            in_ros = True
        elif item == "--":
            in_ros = False
        elif in_ros and item == "--params-file" and index + 1 < len(items):
            files.append(items[index + 1])
    return files
