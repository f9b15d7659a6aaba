# Sourced by scripts/test and scripts/demo: make .venv match pyproject.toml, then activate it.
# Idempotent: the venv is rebuilt only when missing, broken, or older than pyproject.toml.
set -euo pipefail
repo_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$repo_root/.venv"
stamp="$venv/.pliobot-installed"
python_bin="${PLIOBOT_PYTHON:-python3.11}"
command -v "$python_bin" >/dev/null 2>&1 || python_bin=python3

want="$(cat "$repo_root/pyproject.toml" | sha256sum | cut -d' ' -f1)"
have="$(cat "$stamp" 2>/dev/null || true)"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import sys' 2>/dev/null; then
  echo "[bootstrap] creating $venv with $("$python_bin" --version)"
  rm -rf "$venv"
  "$python_bin" -m venv "$venv"
  have=""
fi
if [ "$want" != "$have" ]; then
  echo "[bootstrap] installing the project and its test, cluster, design and learn extras into .venv"
  t0=$(date +%s)
  "$venv/bin/python" -m pip install --quiet --upgrade pip
  "$venv/bin/python" -m pip install --quiet -e "$repo_root[test,cluster,design,learn]"
  echo "$want" > "$stamp"
  echo "[bootstrap] done in $(( $(date +%s) - t0 )) s"
fi
# tf2_msgs/msg/TFMessage has no wheel: build it from the wheels' own rosidl generators (about
# 3 s, gcc and g++), so the state publisher can put /tf on the domain (docs/state-publisher.md).
# Checked every time: pip does not manage it, so a reinstalled venv needs it again.
# Without a compiler everything else still works: `pliobot-run --tf` then refuses in one line.
if ! "$venv/bin/python" "$repo_root/scripts/build_tf2_msgs.py" --check >/dev/null 2>&1; then
  echo "[bootstrap] building tf2_msgs/msg/TFMessage into .venv"
  "$venv/bin/python" "$repo_root/scripts/build_tf2_msgs.py" \
    || echo "[bootstrap] warning: tf2_msgs not built (needs gcc and g++); --tf is unavailable"
fi
# shellcheck disable=SC1091
source "$venv/bin/activate"
# Every run gets its own DDS domain and stays on this host (docs/design.md section 2).
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  export ROS_DOMAIN_ID=$(( ($$ % 100) + 1 ))
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export PYTHONHASHSEED=0
# numba's on-disk cache (cache=True) is checked against each kernel's own file only: a kernel whose
# callee in another file changed would run stale code. One cache folder per state of every file
# that holds a kernel keeps each compiled kernel consistent with the sources (docs/decisions.md#numba-cache).
kernel_sources="$(cd "$repo_root" && grep -rl --include='*.py' -e '@njit' pliobot_sim pliobot_control pliobot_msgs_py | sort)"
kernel_hash="$(cd "$repo_root" && cat $kernel_sources | sha256sum | cut -c1-16)"
export NUMBA_CACHE_DIR="$repo_root/.numba-cache/$kernel_hash"
if [ -d "$repo_root/.numba-cache" ]; then
  find "$repo_root/.numba-cache" -mindepth 1 -maxdepth 1 -type d ! -name "$kernel_hash" -exec rm -rf {} +
fi
export MPLBACKEND=Agg
