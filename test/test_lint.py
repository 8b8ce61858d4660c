"""
The lint of an ament_python package: flake8 with ament's rules and pep257 docstrings.

Run over the package, the tests and setup.py with the ament linters themselves
(``ament_flake8``, ``ament_pep257``), as ``colcon test`` runs them in a ROS workspace;
flake8 takes this package's ``setup.cfg`` section, which is ament's configuration with
the two choices it states. Skipped, saying how to get them, where the linters are not
installed.

Also the public interface of every module under ``vessel_control/``: its ``__all__``
names what exists, and every public function and class the module defines.
"""

import importlib
import importlib.util
import inspect
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PATHS = [os.path.join(ROOT, name)
         for name in ("vessel_control", "benchmarks", "test", "launch", "setup.py")]


def _package_modules():
    """Return the dotted names of every module under ``vessel_control/``, sorted."""
    names = []
    for folder, _, files in os.walk(os.path.join(ROOT, "vessel_control")):
        parts = os.path.relpath(folder, ROOT).split(os.sep)
        for file in files:
            if file.endswith(".py"):
                stem = file[:-len(".py")]
                names.append(".".join(parts if stem == "__init__" else [*parts, stem]))
    return sorted(names)


def _is_ros_module(name):
    """Return whether ``name`` is rclpy or a package of a ROS install (messages, rosidl)."""
    top = name.split(".")[0]
    return top == "rclpy" or top.startswith("rosidl") or top.endswith(("_msgs", "_interfaces"))


@pytest.mark.linter
def test_flake8():
    main = pytest.importorskip(
        "ament_flake8.main", reason="needs ament_flake8: pip install -c "
        "requirements/constraints.txt '.[lint]' (or a ROS 2 Jazzy install)").main_with_errors
    rc, errors = main(argv=["--config", os.path.join(ROOT, "setup.cfg"), *PATHS])
    assert rc == 0, f"{len(errors)} flake8 error(s):\n" + "\n".join(map(str, errors[:50]))


@pytest.mark.linter
def test_pep257():
    main = pytest.importorskip(
        "ament_pep257.main", reason="needs ament_pep257: pip install -c "
        "requirements/constraints.txt '.[lint]' (or a ROS 2 Jazzy install)").main
    assert main(argv=PATHS) == 0, "pep257 errors: see the captured output"


@pytest.mark.parametrize("name", _package_modules())
def test_module_declares_its_public_names(name):
    """The module's ``__all__`` exists, names only what exists, and lists what it defines."""
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if importlib.util.find_spec("rclpy") is None and _is_ros_module(exc.name or ""):
            pytest.skip(f"{name} needs rclpy, which is not installed ({exc})")
        raise
    assert hasattr(module, "__all__"), f"{name} has no __all__"
    exported = list(module.__all__)
    assert len(set(exported)) == len(exported), f"{name}.__all__ repeats a name: {exported}"
    missing = [item for item in exported if not hasattr(module, item)]
    assert not missing, f"{name}.__all__ names what the module does not have: {missing}"
    defined = sorted(
        item for item, value in vars(module).items()
        if not item.startswith("_") and (inspect.isfunction(value) or inspect.isclass(value))
        and value.__module__ == name)
    unlisted = [item for item in defined if item not in exported]
    assert not unlisted, f"{name} defines public names that __all__ leaves out: {unlisted}"
