"""The benchmarks' ROS domains: claimed, so that two benchmarks run at once never share one."""

import os
import subprocess
import sys

from benchmarks.faults import FAULT_DOMAINS
from benchmarks.processes import BENCH_DOMAINS, claim_bench_domain
from vessel_control.runner.domains import DOMAIN_POOL


def test_two_claims_held_at_once_get_two_domains_and_a_release_frees_one():
    first, second = claim_bench_domain(), claim_bench_domain()
    path = first.path
    try:
        assert first.domain != second.domain
        assert {first.domain, second.domain} <= set(BENCH_DOMAINS)
        assert os.path.exists(path)
    finally:
        first.release()
        second.release()
    assert first.path is None and not os.path.exists(path)


def test_another_process_does_not_get_a_domain_held_here():
    held = claim_bench_domain()
    try:
        code = ("from benchmarks.processes import claim_bench_domain; "
                "c = claim_bench_domain(); print(c.domain); c.release()")
        other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               check=True, cwd=os.path.dirname(os.path.dirname(
                                   os.path.dirname(os.path.abspath(__file__)))))
        assert int(other.stdout) != held.domain
    finally:
        held.release()


def test_the_benchmarks_pools_are_clear_of_the_tests_and_of_each_other():
    pools = [set(BENCH_DOMAINS), set(FAULT_DOMAINS), set(DOMAIN_POOL)]
    assert not (pools[0] & pools[1]) and not (pools[0] & pools[2]) and not (pools[1] & pools[2])
