# Sourced by the scripts: where the catkin workspace lives. It is kept outside the repository,
# because the workspace links back to the repository and roslaunch would follow that loop.
# Override with SCANNER_WS.
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
ws=${SCANNER_WS:-${XDG_CACHE_HOME:-$HOME/.cache}/scanner/ws-$(printf '%s' "$repo" | md5sum | cut -c1-8)}
export PATH=/usr/bin:$PATH  # Debian's python3 has the ROS modules; a pyenv one does not
