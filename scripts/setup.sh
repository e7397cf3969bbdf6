# Sourced by scripts/run.sh and scripts/test.sh: installs what is missing
# (Debian packages only) and configures + builds mvrl into build/ (Release).
# Idempotent and incremental: a second call installs nothing and rebuilds
# only what changed.
set -euo pipefail

MVRL_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
MVRL_BUILD="${MVRL_BUILD:-$MVRL_ROOT/build}"
MVRL_JOBS="${MVRL_JOBS:-$(nproc)}"

MVRL_PACKAGES=(
  cmake g++ make
  libtorch-dev
  libopenblas0-openmp   # without it LibTorch's matrix products are ~30x slower
  libtcmalloc-minimal4  # a faster malloc for the executables (LibTorch's many small tensors)
  libeigen3-dev libbullet-dev libopencv-dev nlohmann-json3-dev catch2
  gnuplot-nox
  libgloo-dev           # c10d's ProcessGroupGloo: data-parallel training (core/distributed.cpp)
  pybind11-dev python3-dev python3-numpy   # the Python module (python/)
  python3-torch         # its PyTorch example and tests (the same LibTorch as libtorch-dev)
)

mvrl_install_packages() {
  local missing=()
  for p in "${MVRL_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    return 0
  fi
  echo "[mvrl] installing: ${missing[*]}"
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -q
  $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
}

mvrl_build() {
  local extra=()
  # Another LibTorch (a CUDA build, say) comes in through CMAKE_PREFIX_PATH.
  if [ -n "${CMAKE_PREFIX_PATH:-}" ]; then extra+=("-DCMAKE_PREFIX_PATH=$CMAKE_PREFIX_PATH"); fi
  if [ ! -f "$MVRL_BUILD/CMakeCache.txt" ]; then
    echo "[mvrl] configuring $MVRL_BUILD (Release)"
    cmake -S "$MVRL_ROOT" -B "$MVRL_BUILD" -DCMAKE_BUILD_TYPE=Release "${extra[@]}"
  fi
  echo "[mvrl] building with $MVRL_JOBS jobs"
  cmake --build "$MVRL_BUILD" -j "$MVRL_JOBS"
}

mvrl_install_packages
mvrl_build
