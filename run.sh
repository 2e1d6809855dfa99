#!/usr/bin/env bash
# run.sh - on a fresh Debian machine: install what is missing, create .venv,
# install the project, generate and build the C, and run the main job.
#   bash run.sh               everything, then the main job
#   bash run.sh --setup-only  everything but the main job (used by .ci/run)
set -euo pipefail
cd "$(dirname "$0")"

# 1. Debian packages (only the missing ones; apt-get needs root or sudo).
pkgs=(coinor-libipopt-dev cmake pkg-config gcc make valgrind binutils cppcheck python3-venv
      gcc-arm-none-eabi libnewlib-arm-none-eabi)  # the last two: the Cortex-M4F cross-build (.ci/cross)
missing=()
for p in "${pkgs[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
# python3-venv is only needed when the interpreter cannot make a venv by itself.
if python3 -c "import venv, ensurepip" >/dev/null 2>&1; then
  missing=("${missing[@]/python3-venv}")
fi
missing=(${missing[@]+"${missing[@]}"})
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  echo "run.sh: installing Debian packages: ${missing[*]}"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# 2. The virtual environment and the project (pinned in pyproject.toml).
#    pip's download cache stays in the project's ignored .cache/, not in $HOME.
export PIP_CACHE_DIR="$PWD/.cache/pip"
echo "run.sh: the Python environment .venv/ and the project's pinned packages (about 2 min the first time) ..."
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test]' 2>&1 | grep -v '^WARNING: Location' || true
.venv/bin/python -c "import pcs, casadi, cffi, CoolProp" || { echo "run.sh: install failed" >&2; exit 1; }

# 3. Generate c_generated/ (deterministic: a no-op on a clean checkout) and build it.
echo "run.sh: generating c_generated/ (CasADi) and building it with CMake (about 1 min the first time) ..."
.venv/bin/pcs codegen
.venv/bin/pcs build

[ "${1:-}" = "--setup-only" ] && exit 0

# 4. The main job: hardware-in-the-loop validation on the physics plant over SC03
#    (benchmark, pcs-const, pcs-speed as the paper; pcs-warm, pcs-warm-speed beyond
#    it: the warm-coil incentive kappa_T_W_K; sqp backend), paper Sec. IV-B, with the
#    headline yardstick: E_all at the benchmark's comfort (SET over the last 300 s).
echo "run.sh: the main job: HIL on SC03, six controllers, energy at equal SET ..."
.venv/bin/pcs simulate --cycle sc03 --controllers benchmark,pcs-const,pcs-speed,pcs-warm,pcs-warm-speed,pcs-eco \
  --equal-comfort set --out out/simulate-sc03
echo "run.sh: report in out/simulate-sc03/ (report.md, summary.json, settings.toml, timeseries.csv, fig8-fig12 PNGs)"
