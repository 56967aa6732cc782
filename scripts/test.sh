#!/usr/bin/env bash
# Builds the scanner package and runs every test: gtest for the core and the simulator, rostest
# for the nodes, and the launch-file checks. Exits non-zero when a test fails or none ran.
#   sudo scripts/test.sh            (installs what is missing first; quick when all is there)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/workspace.sh"

bash "$repo/scripts/install_deps.sh"
bash "$repo/scripts/python_deps.sh"
build_start=$(date +%s)
"$repo/scripts/build.sh" --tests "$ws"
echo "test.sh: the build took $(( $(date +%s) - build_start )) s"

cd "$ws"
# shellcheck disable=SC1091
set +u; source devel/setup.bash; set -u
rm -rf build/test_results
tests_start=$(date +%s)
# Tests run one at a time: two cores, and the rostests each render full frames.
catkin_make -DPYTHON_EXECUTABLE=/usr/bin/python3 run_tests -j1 >"$ws/run_tests.log" 2>&1 || true
grep -E "^\[ +(RUN|OK|FAILED|PASSED) +\]|FAILURE|Error" "$ws/run_tests.log" | tail -n 200 || true

/usr/bin/python3 "$repo/scripts/slowest_tests.py" build/test_results 10 || true
echo "test.sh: the tests took $(( $(date +%s) - tests_start )) s"
summary=$(catkin_test_results build/test_results --all 2>&1 | tail -n 1 || true)
echo "$summary"
catkin_test_results build/test_results >/dev/null 2>&1 && ok=1 || ok=0
tests=$(echo "$summary" | sed -n 's/^Summary: \([0-9]*\) tests.*/\1/p')
errors=$(echo "$summary" | sed -n 's/.* \([0-9]*\) errors.*/\1/p')
failures=$(echo "$summary" | sed -n 's/.* \([0-9]*\) failures.*/\1/p')
skipped=$(echo "$summary" | sed -n 's/.* \([0-9]*\) skipped.*/\1/p')
tests=${tests:-0}; errors=${errors:-0}; failures=${failures:-0}; skipped=${skipped:-0}
failed=$((errors + failures))
echo "$((tests - failed - skipped)) passed, $failed failed, $skipped skipped"
if [ "$tests" -eq 0 ]; then
  echo "test.sh: no test ran; see $ws/run_tests.log" >&2
  exit 1
fi
if [ "$ok" -ne 1 ] || [ "$failed" -ne 0 ]; then
  catkin_test_results build/test_results --verbose 2>&1 | grep -vE '^\s*$' | tail -n 80 >&2 || true
  echo "test.sh: tests failed; the full log is $ws/run_tests.log" >&2
  exit 1
fi
