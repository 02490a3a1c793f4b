#!/usr/bin/env python3
"""After `ctest --output-junit FILE`: check that the core suites ran, not only passed.

A suite whose every case skipped (no ../shared beside the project) still passes in ctest;
this check requires each doctest suite named below to be present, to have run, and to have
passed at least one test case, and prints how many cases doctest skipped (the data tests).
Usage: check_suites.py JUNIT.xml [SUITE ...]   exit 1 when a core suite is missing or idle.
"""
import re
import sys
import xml.etree.ElementTree as ET

CORE = ["framework", "solvers", "plugins", "report", "apps", "plugin_curvature_energies",
        "plugin_curvature_fit", "plugin_fairness", "plugin_minimal", "plugin_planar",
        "plugin_shape_operator"]
SUMMARY = re.compile(r"test cases:\s*(\d+)\s*\|\s*(\d+) passed\s*\|\s*(\d+) failed\s*\|\s*(\d+) skipped")


def main(argv):
    if len(argv) < 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    core = argv[2:] or CORE
    cases = {tc.get("name"): tc for tc in ET.parse(argv[1]).getroot().iter("testcase")}
    problems, skipped_total = [], 0
    for name in core:
        tc = cases.get(name)
        if tc is None:
            problems.append(f"{name}: not in the ctest run")
            continue
        if tc.get("status") != "run" or tc.find("failure") is not None or tc.find("skipped") is not None:
            problems.append(f"{name}: status {tc.get('status')}, not passed")
            continue
        out = "".join(e.text or "" for e in tc.iter("system-out"))
        m = SUMMARY.search(out)
        if not m:
            problems.append(f"{name}: no doctest summary in its output")
            continue
        total, passed, failed, skipped = map(int, m.groups())
        skipped_total += skipped
        if passed == 0:
            problems.append(f"{name}: 0 of {total} test cases ran ({skipped} skipped)")
    others = sorted(set(cases) - set(core))
    print(f"ci: {len(core) - len(problems)} of {len(core)} core suites ran; doctest skipped "
          f"{skipped_total} test cases (those need ../shared/data); other suites: "
          + ", ".join(f"{n} {cases[n].get('status')}" for n in others))
    for p in problems:
        print(f"ci: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
