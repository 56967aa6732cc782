#!/usr/bin/env bash
# The soak (not part of CI): the nodelet pipeline of launch/bench_pipeline.launch at 41 frames/s
# for half an hour, a line a minute (frames through the accumulator, that minute's latency
# percentiles, the manager's resident memory). The accumulator's 2 mm voxels keep the replayed
# revolutions' points from piling up, so its memory must stay flat. At the end it checks that no
# frame was lost and that the resident memory grew by under 5 % after the first minute, and
# exits 1 when either fails.
#   scripts/soak.sh [DURATION_S] [LOG] [REPORT_S]    (defaults: 1800, output/soak.log, 60)
# ("the first minute" is then the first REPORT_S.)
# Assumes a built workspace (scripts/build.sh).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/workspace.sh"
duration=${1:-1800}
log=${2:-$repo/output/soak.log}
every=${3:-60}
mkdir -p "$(dirname "$log")"
set +u
# shellcheck disable=SC1091
source "$ws/devel/setup.bash"
set -u
roslaunch scanner bench_pipeline.launch duration_s:="$duration" voxel_m:=0.002 \
  report_every_s:="$every" 2>&1 | tee "$log"
# The first minute's resident memory against the last line's, and the frames lost on the way.
awk '
  /^soak: / { for (i = 1; i <= NF; ++i) if ($i == "resident") mb = $(i + 1);
              if (first == "") first = mb; last = mb; ++lines }
  /lost on the way:/ { lost = $NF }
  END {
    if (lines < 2 || lost == "") { print "soak.sh: the run ended early; see the log"; exit 1 }
    growth = 100 * (last - first) / first
    printf "soak.sh: %d reports; resident memory %.1f MB after the first, %.1f MB at the last " \
           "(%+.1f %%, at most 5 %%); frames lost on the way: %d (none allowed)\n",
           lines, first, last, growth, lost
    exit (growth < 5 && lost == 0) ? 0 : 1
  }' "$log"
