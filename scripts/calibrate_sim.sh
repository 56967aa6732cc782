#!/usr/bin/env bash
# The whole calibration in the simulator, against its truth, then scans with what it estimated:
#   1. camera intrinsics from views of the AprilGrid in air, the camera out of its housing
#      (calibrate_camera);
#   2. the port's normal and distance from views in water, in-air intrinsics fixed (calibrate_port);
#   3. both laser planes from the L target in water (calibrate_lasers); with a coded rig
#      (SCANNER_RIG=config/sim_rig_coded.yaml) every sheet's plane, from
#      images with all sheets on (less the same pose with them off), decoded against the
#      projector's design (SCANNER_CODED_DESIGN, default config/calibration_sim_truth_coded.yaml:
#      its ids, colours and sheet order), and each colour's hue in those images
#      (coded_decoder.yaml, which the coded scans decode with);
#   4. the rotation axis from the fixture at 36 joint angles (calibrate_axis);
#   5. the merged calibration file, compared with the truth (calibration_merge --compare);
#   6. the seed's way for comparison: an in-water pinhole (with k3) from the in-water views, and the
#      laser planes and axis through it;
#   7. a scan with each (rotate_scan.launch calibration:=...), measured by scan_eval (a coded rig:
#      the white block's short sweep, measured by scan_eval --blocks).
#   scripts/calibrate_sim.sh [OUTPUT_DIR] [--no-scan]
# Assumes a built workspace (scripts/build.sh), or the tools' folder in SCANNER_BIN (the test
# does that); OUTPUT_DIR defaults to output/sim_calibration. SCANNER_RIG picks another rig file
# (its port must be 12 mm thick, as calibrate_port is told). SCANNER_VIEWS_FROM=DIR takes the
# camera's views in air and water, the axis fixture's, and what steps 1, 2, 4 and 6 made of them
# from DIR, an earlier run of a rig with the same camera, port and mount (sim_rig.yaml's for
# sim_rig_coded.yaml): they do not depend on the projector. One of them is rendered again and
# must come out the same, byte for byte.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/workspace.sh"
out=${1:-$repo/output/sim_calibration}
scan=true
[ "${2:-}" = "--no-scan" ] && scan=false
bin="${SCANNER_BIN:-$ws/devel/lib/scanner}"
cfg="$repo/config"
rig="$(realpath "${SCANNER_RIG:-$cfg/sim_rig.yaml}")"  # absolute: the ROS nodes run elsewhere
mkdir -p "$out"
log() { echo "== $*" | tee -a "$out/summary.txt"; }
: >"$out/summary.txt"

render() { "$bin/render_calibration_views" --rig "$rig" "$@" >>"$out/render.log" 2>&1; }
from="${SCANNER_VIEWS_FROM:-}"
# The camera's and the fixture's views (steps 1, 2, 4, 6): rendered, or an earlier run's.
camera_views() {
  render --target "$cfg/targets/sim_aprilgrid.yaml" --mode camera --medium air --no-port --views 20 \
    --seed 1 --output "$out/air"
  render --target "$cfg/targets/sim_aprilgrid.yaml" --mode camera --medium water --views 20 \
    --seed 2 --output "$out/water"
  render --target "$cfg/targets/sim_fixture.yaml" --mode axis --views 36 --seed 4 \
    --output "$out/axis"
}
if [ -n "$from" ]; then
  log "the camera's and the fixture's views and calibrations from $from"
  # This rig must render them the same: the first in-water view, again.
  render --target "$cfg/targets/sim_aprilgrid.yaml" --mode camera --medium water --views 1 \
    --seed 2 --output "$out/check_views"
  if ! cmp -s "$out/check_views/view_000.png" "$from/water/view_000.png"; then
    echo "calibrate_sim.sh: $rig renders the camera's views unlike the rig of $from (another" \
         "camera, port or mount); run without SCANNER_VIEWS_FROM" >&2
    exit 1
  fi
  rm -rf "$out/check_views"
  for d in air water axis; do
    mkdir -p "$out/$d"
    cp "$from/$d"/*.png "$out/$d/"
  done
  cp "$from/axis/encoder.csv" "$out/axis/"
else
  log "rendering the calibration images (12-bit, with noise)"
  camera_views
fi
# Colour, as the rig's camera is: the green laser stands out from the grey print.
render --target "$cfg/targets/sim_l_target.yaml" --mode lasers --views 6 --seed 3 --encoding bgr \
  --output "$out/lasers"
truth="$out/lasers/truth_calibration.yaml"  # in water
coded=false  # the rig's projector, as its truth says
grep -q '^projector: coded' "$truth" && coded=true

step() { local name=$1; shift; "$@" >"$out/$name.txt" 2>&1 || { cat "$out/$name.txt"; exit 1; }; tail -n 12 "$out/$name.txt" | tee -a "$out/summary.txt"; }
# A step that only the camera's and the fixture's views feed: with SCANNER_VIEWS_FROM, its
# output and report are the earlier run's.
views_step() {
  local name=$1 output=$2; shift 2
  if [ -n "$from" ]; then
    cp "$from/$output" "$out/$output"
    cp "$from/$name.txt" "$out/$name.txt"
    echo "($name: as in $from)" | tee -a "$out/summary.txt"
  else
    step "$name" "$@"
  fi
}
log "refractive: camera in air"
views_step camera_air camera_air.yaml \
  "$bin/calibrate_camera" --target "$cfg/targets/sim_aprilgrid.yaml" \
  --images "$out/air/view_*.png" --output "$out/camera_air.yaml" --compare-opencv
log "refractive: port from in-water views"
views_step port port.yaml \
  "$bin/calibrate_port" --target "$cfg/targets/sim_aprilgrid.yaml" \
  --camera "$out/camera_air.yaml" --images "$out/water/view_*.png" --thickness-mm 12 \
  --output "$out/port.yaml"
log "refractive: laser planes"
# The laser images: one per laser (cross-line), or every sheet in one (coded).
laser_images=(--color green --laser "0:$out/lasers/pose_*_laser_0.png"
              --laser "1:$out/lasers/pose_*_laser_1.png")
if [ "$coded" = true ]; then
  laser_images=(--coded "${SCANNER_CODED_DESIGN:-$cfg/calibration_sim_truth_coded.yaml}"
                --coded-config "$cfg/coded_decoder_sim.yaml" --images "$out/lasers/pose_*_all_lasers.png"
                --lasers-off "$out/lasers/pose_*_lasers_off.png" --hues-out "$out/coded_decoder.yaml")
fi
step lasers "$bin/calibrate_lasers" --target "$cfg/targets/sim_l_target.yaml" \
  --camera "$out/camera_air.yaml" --port "$out/port.yaml" "${laser_images[@]}" \
  --output "$out/lasers.yaml"
log "refractive: rotation axis"
views_step axis axis.yaml \
  "$bin/calibrate_axis" --target "$cfg/targets/sim_fixture.yaml" \
  --camera "$out/camera_air.yaml" --port "$out/port.yaml" --images "$out/axis/angle_*.png" \
  --encoder "$out/axis/encoder.csv" --fixture-in-base --output "$out/axis.yaml"
log "refractive: merged, against the truth"
step merge "$bin/calibration_merge" "$out/camera_air.yaml" "$out/port.yaml" "$out/lasers.yaml" \
  "$out/axis.yaml" --output "$out/calibration_refractive.yaml" --compare "$truth"

log "pinhole (the seed's way): camera in water with k3"
views_step camera_water camera_water_pinhole.yaml \
  "$bin/calibrate_camera" --target "$cfg/targets/sim_aprilgrid.yaml" \
  --images "$out/water/view_*.png" --radial 3 --output "$out/camera_water_pinhole.yaml"
step lasers_pinhole "$bin/calibrate_lasers" --target "$cfg/targets/sim_l_target.yaml" \
  --camera "$out/camera_water_pinhole.yaml" "${laser_images[@]}" \
  --output "$out/lasers_pinhole.yaml"
views_step axis_pinhole axis_pinhole.yaml \
  "$bin/calibrate_axis" --target "$cfg/targets/sim_fixture.yaml" \
  --camera "$out/camera_water_pinhole.yaml" --images "$out/axis/angle_*.png" \
  --encoder "$out/axis/encoder.csv" --fixture-in-base --output "$out/axis_pinhole.yaml"
printf 'port: ~\n' >"$out/no_port.yaml"
step merge_pinhole "$bin/calibration_merge" "$out/camera_water_pinhole.yaml" "$out/no_port.yaml" \
  "$out/lasers_pinhole.yaml" "$out/axis_pinhole.yaml" --output "$out/calibration_pinhole.yaml"

if [ "$scan" = true ]; then
  set +u
  # shellcheck disable=SC1091
  source "$ws/devel/setup.bash"
  set -u
  for kind in refractive pinhole; do
    outlier_mm=10
    [ "$kind" = pinhole ] && outlier_mm=150  # the pinhole's errors reach tens of mm at 3.5 m
    log "scan with the $kind calibration"
    if [ "$coded" = true ]; then
      # The simulator renders a coded frame in about 6 s: the white block's short sweep.
      roslaunch scanner rotate_scan.launch projector:=coded rig:="$rig" \
        calibration:="$out/calibration_$kind.yaml" coded_config:="$out/coded_decoder.yaml" \
        scene:="$cfg/scenes/coded_white_block.yaml" \
        revolutions:=0.03 speed_deg_s:=2.5 frame_rate_hz:=5 output:="$out/scan_$kind.ply" \
        >"$out/scan_$kind.log" 2>&1
      "$bin/scan_eval" --cloud "$out/scan_$kind.ply" --scene "$cfg/scenes/coded_white_block.yaml" \
        --outlier-mm "$outlier_mm" --blocks white_board | tee "$out/scan_eval_$kind.txt" |
        tee -a "$out/summary.txt"
      continue
    fi
    roslaunch scanner rotate_scan.launch rig:="$rig" calibration:="$out/calibration_$kind.yaml" \
      output:="$out/scan_$kind.ply" >"$out/scan_$kind.log" 2>&1
    "$bin/scan_eval" --cloud "$out/scan_$kind.ply" --scene "$cfg/scenes/tank_clear.yaml" \
      --outlier-mm "$outlier_mm" | tee "$out/scan_eval_$kind.txt" | tee -a "$out/summary.txt"
  done
fi
log "done: $out/summary.txt"
