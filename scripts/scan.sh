#!/usr/bin/env bash
# The main job: a simulated 360-degree scan to a cloud file. Installs what is missing, builds, and
# runs roslaunch scanner rotate_scan.launch (simulator, default scene, its true calibration, one
# revolution), which writes OUTPUT_DIR/scan.ply and scan.pcd, and the frames that made them in
# scan.frames.csv; then measures the cloud against the surfaces its camera saw (scan_eval) into
# OUTPUT_DIR/scan_eval.txt.
#   sudo scripts/scan.sh [OUTPUT_DIR] [rotate_scan.launch args, e.g. speed_deg_s:=10 scene:=FILE]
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
scene="$(rospack find scanner)/config/scenes/tank_clear.yaml"
sim=true
for a in "$@"; do
  case "$a" in
    scene:=*) scene=${a#scene:=} ;;
    sim:=*) sim=${a#sim:=} ;;
  esac
done
rm -f "$out/scan.ply" "$out/scan.pcd" "$out/scan.frames.csv"
start=$(date +%s)
roslaunch scanner rotate_scan.launch output:="$out/scan.ply" "$@"
[ -f "$out/scan.ply" ] || { echo "scan.sh: no cloud was written to $out/scan.ply" >&2; exit 1; }
if [ "$sim" = true ]; then
  rosrun scanner scan_eval --cloud "$out/scan.ply" --scene "$scene" | tee "$out/scan_eval.txt"
fi
echo "scan.sh: cloud in $out/scan.ply and $out/scan.pcd ($(( $(date +%s) - start )) s)"
