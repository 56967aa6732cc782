#!/usr/bin/env python3
"""The slowest tests of a run, from its result files (scripts/test.sh prints them at the end).

    slowest_tests.py RESULTS_DIR [N]

Two lists: the N slowest test cases (gtest's and rostest's own, with their suites' fixtures
counted in the first case that ran them), and the N slowest result files, each a test binary or
a rostest as run_tests ran it, launch and master included. A rostest's file (rostest-*.xml)
holds the whole launch; its gtest cases are in the matching rosunit-*.xml.
"""
import os
import sys
import xml.etree.ElementTree as ET


def seconds(element):
    try:
        return float(element.get("time", "0"))
    except ValueError:
        return 0.0


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    root_dir = sys.argv[1]
    count = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    cases, files = [], []
    for folder, _, names in os.walk(root_dir):
        for name in sorted(names):
            if not name.endswith(".xml"):
                continue
            path = os.path.join(folder, name)
            try:
                root = ET.parse(path).getroot()
            except ET.ParseError:
                continue  # a run cut short; catkin_test_results reports it
            if not name.startswith("rosunit-"):  # a rostest's cases, inside its rostest- file
                files.append((seconds(root), name))
            if name.startswith("rostest-"):
                continue  # its cases are the rosunit file's, timed there
            for case in root.iter("testcase"):
                label = case.get("classname", "") + "." + case.get("name", "")
                cases.append((seconds(case), label, name))
    if not files:
        print("slowest_tests: no result files in " + root_dir)
        return
    print("The %d slowest test cases (seconds):" % min(count, len(cases)))
    for t, label, name in sorted(cases, reverse=True)[:count]:
        print("  %8.1f  %s  (%s)" % (t, label, name))
    print("The %d slowest result files (seconds; a rostest's with its launch): total %.0f s"
          % (min(count, len(files)),
             sum(t for t, _ in files)))
    for t, name in sorted(files, reverse=True)[:count]:
        print("  %8.1f  %s" % (t, name))


if __name__ == "__main__":
    main()
