#!/usr/bin/env python3
"""Counts the tests that really ran, from ctest's JUnit file, and checks the count
against what the doctest binary itself lists, so that a run that executed nothing
(or lost a chunk of the suite) cannot pass.

Usage: count_tests.py JUNIT.xml DOCTEST_BINARY [LABEL]
Prints the plain closing line 'LABEL: N passed, N failed, N skipped'.
"""
import re
import subprocess
import sys
import xml.etree.ElementTree as ET


def main():
    junit, doctest_binary = sys.argv[1], sys.argv[2]
    label = sys.argv[3] if len(sys.argv) > 3 else "tests"
    cases = ET.parse(junit).getroot().iter("testcase")
    passed = failed = skipped = 0
    for case in cases:
        status = case.get("status", "run")
        if case.find("failure") is not None or case.find("error") is not None or status == "fail":
            failed += 1
        elif case.find("skipped") is not None or status in ("notrun", "disabled"):
            skipped += 1
        else:
            passed += 1
    # The doctest binary's own count of its test cases, independent of ctest's
    # discovery: every one of them must have run, plus the non-doctest tests.
    listing = subprocess.run([doctest_binary, "--count"], capture_output=True, text=True, check=True).stdout
    m = re.search(r"unskipped test cases passing the current filters:\s*(\d+)", listing)
    if not m:
        sys.exit(f"count_tests: cannot read the test count of {doctest_binary}:\n{listing}")
    doctest_cases = int(m.group(1))
    print(f"{label}: {passed} passed, {failed} failed, {skipped} skipped")
    if passed + failed == 0:
        sys.exit(f"count_tests: no test ran ({junit})")
    if passed + failed + skipped < doctest_cases:
        sys.exit(f"count_tests: {passed + failed + skipped} tests in {junit}, but {doctest_binary} "
                 f"alone has {doctest_cases}: part of the suite did not run")
    if failed or skipped:
        sys.exit(f"count_tests: {failed} failed, {skipped} skipped")


if __name__ == "__main__":
    main()
