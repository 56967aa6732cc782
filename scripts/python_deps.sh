#!/usr/bin/env bash
# The PyPI packages some tests read files with (laspy: an independent LAS reader, and numpy), in a
# venv of their own, so that neither Debian's python3 (ROS's) nor any other is changed. Run as the
# user who runs the tests; idempotent, and quick when the venv has them.
#   SCANNER_PYVENV overrides where it lives (default ~/.cache/scanner/pyvenv).
set -euo pipefail
venv=${SCANNER_PYVENV:-${XDG_CACHE_HOME:-$HOME/.cache}/scanner/pyvenv}
if "$venv/bin/python3" -c "import laspy, numpy" >/dev/null 2>&1; then
  echo "python_deps: laspy and numpy present in $venv"
  exit 0
fi
echo "python_deps: making $venv with laspy and numpy from PyPI"
/usr/bin/python3 -m venv "$venv"
"$venv/bin/python3" -m pip install -q --disable-pip-version-check "laspy>=2.4,<3" "numpy>=1.24,<3"
"$venv/bin/python3" -c "import laspy; print('python_deps: laspy', laspy.__version__)"
