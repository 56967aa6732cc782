#!/usr/bin/env bash
# The main job: a simulated 360-degree scan. Installs what is missing, builds, and runs the
# simulator for one revolution of the joint, writing every frame and its ground truth.
#   sudo scripts/scan.sh [OUTPUT_DIR] [roslaunch args, e.g. speed_deg_s:=30 scene:=FILE]
# OUTPUT_DIR defaults to output/sim_scan in the repository.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/workspace.sh"
out=${1:-$repo/output/sim_scan}
[ $# -gt 0 ] && shift

bash "$repo/scripts/install_deps.sh"
mkdir -p "$ws"
"$repo/scripts/build.sh" "$ws" >"$ws/scan_build.log" 2>&1 || {
  tail -n 40 "$ws/scan_build.log" >&2
  echo "scan.sh: the build failed; the full log is $ws/scan_build.log" >&2
  exit 1
}
set +u
# shellcheck disable=SC1091
source "$ws/devel/setup.bash"
set -u
mkdir -p "$out"
start=$(date +%s)
roslaunch scanner sim.launch exit_when_done:=true speed_deg_s:=20 \
  truth_dir:="$out" frames_dir:="$out/frames" "$@"
frames=$(($(wc -l <"$out/frames.csv") - 1))
echo "scan.sh: $frames frames in $out/frames, ground truth in $out/frames.csv and" \
     "$out/calibration.yaml ($(( $(date +%s) - start )) s)"
