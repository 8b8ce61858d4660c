"""
Domain ids claimed with lock files: one claimant each, a dead one's file taken over.

Each test claims from a pool of its own in a folder of its own, so that the suite's own
claims (the same mechanism) are not touched.
"""

import os
import subprocess
import sys

import pytest

from vessel_control.runner.domains import claim_domain, try_claim


def test_a_domain_is_held_until_released(tmp_path):
    claim = claim_domain(pool=range(200, 203), lock_dir=str(tmp_path))
    assert claim.domain in (200, 201, 202)
    lock = tmp_path / f"vessel_control-domain-{claim.domain}"
    assert lock.read_text(encoding="ascii") == str(os.getpid())
    assert try_claim(claim.domain, str(tmp_path)) is None           # held: by this process
    claim.release()
    assert not lock.exists()
    claim.release()                                                 # twice is harmless


def test_claims_never_share_a_domain_and_a_full_pool_says_so(tmp_path):
    first = claim_domain(pool=range(200, 202), lock_dir=str(tmp_path))
    second = claim_domain(pool=range(200, 202), lock_dir=str(tmp_path))
    assert {first.domain, second.domain} == {200, 201}
    with pytest.raises(RuntimeError, match=r"every ROS domain id 200\.\.201 is held"):
        claim_domain(pool=range(200, 202), lock_dir=str(tmp_path))
    with first, second:
        pass
    assert list(tmp_path.iterdir()) == []


def test_a_claim_of_a_process_that_is_gone_is_taken_over(tmp_path):
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    lock = tmp_path / "vessel_control-domain-200"
    lock.write_text(gone.stdout.strip(), encoding="ascii")
    assert try_claim(200, str(tmp_path)) == str(lock)
    assert lock.read_text(encoding="ascii") == str(os.getpid())


def test_a_claim_of_a_live_process_is_left_alone(tmp_path):
    lock = tmp_path / "vessel_control-domain-200"
    lock.write_text(str(os.getppid()), encoding="ascii")
    assert try_claim(200, str(tmp_path)) is None
    assert lock.read_text(encoding="ascii") == str(os.getppid())
