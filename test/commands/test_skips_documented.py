"""Skipped tests say why: pytest lists each with its reason, docs/testing.md says where."""

import os
import re

import pytest

CHECKOUT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
#: Where a test file can skip: a skip mark, a skip call or a module it cannot import.
SKIP = re.compile(r"pytest\.(mark\.skipif|mark\.skip\b|skip\(|importorskip\()")


def _files_that_skip():
    found = []
    for folder, _, files in os.walk(os.path.join(CHECKOUT, "test")):
        for name in sorted(files):
            path = os.path.join(folder, name)
            if name.endswith(".py") and path != os.path.abspath(__file__):
                with open(path, encoding="utf-8") as stream:
                    if SKIP.search(stream.read()):
                        found.append(os.path.relpath(path, CHECKOUT))
    return sorted(found)


def test_pytest_reports_the_reason_of_every_skip(pytestconfig):
    assert "-rs" in pytestconfig.getini("addopts"), "setup.cfg: addopts = -rs"


@pytest.mark.parametrize("path", _files_that_skip())
def test_every_file_that_can_skip_is_in_the_testing_page(path):
    with open(os.path.join(CHECKOUT, "docs", "testing.md"), encoding="utf-8") as stream:
        page = stream.read()
    skipped = page.split("\n## Skipped tests\n", 1)
    assert len(skipped) == 2, "docs/testing.md has no 'Skipped tests' section"
    assert f"`{path}" in skipped[1], f"docs/testing.md, Skipped tests: {path} is not listed"
