"""The lint of an ament_python package: flake8 with ament's rules and pep257 docstrings.

Run over the package, the tests and setup.py with the ament linters themselves
(``ament_flake8``, ``ament_pep257``), as ``colcon test`` runs them in a ROS workspace;
flake8 takes this package's ``setup.cfg`` section, which is ament's configuration with
the two choices it states. Skipped, saying how to get them, where the linters are not
installed.
"""

import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PATHS = [os.path.join(ROOT, name) for name in ("vessel_control", "test", "setup.py")]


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
