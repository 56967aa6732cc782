#!/usr/bin/env bash
# Builds the scanner package in a catkin workspace (default: see scripts/workspace.sh).
#   scripts/build.sh [--tests] [WORKSPACE]
# Uses Debian's ROS and /usr/bin/python3 (a pyenv python3 on PATH lacks the ROS modules).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/workspace.sh"
targets=()
if [ "${1:-}" = "--tests" ]; then targets=(tests); shift; fi
ws=${1:-$ws}
mkdir -p "$ws/src"
[ -e "$ws/src/scanner" ] || ln -s "$repo" "$ws/src/scanner"
cd "$ws"
# Through ccache when there is one: paths below the workspaces' folder are hashed relative to it,
# so that a build in a fresh workspace (a clean clone, as CI makes) reuses what another compiled.
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$(dirname "$ws")}
  launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
catkin_make -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_BUILD_TYPE=Release \
  -DCATKIN_ENABLE_TESTING=ON "${launcher[@]}" -j"${SCANNER_JOBS:-2}" "${targets[@]}" all
