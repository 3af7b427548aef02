#!/usr/bin/env bash
# Install LAMMPS (the PyPI wheel lammps==2025.7.22.4.0) into a virtual
# environment for the side-by-side benchmark (`capfilm study performance
# --lammps`) and the force check (scripts/lammps/check_forces.py).
#
# The wheel links against an MPICH-ABI `libmpi.so.12`; Debian ships it as
# `libmpich12` (libmpich.so.12). It is linked under the name libmpi.so.12
# into $LAMMPS_HOME/lib, which `env.sh` puts on LD_LIBRARY_PATH.
#
# Idempotent: a second run checks and returns. Prints the paths to use.
# Usage: scripts/lammps/install.sh            (LAMMPS_HOME defaults to ~/.cache/capfilm-lammps)
#        source "$LAMMPS_HOME/env.sh"         (then `python -c 'import lammps'` works)
set -euo pipefail
LAMMPS_VERSION="2025.7.22.4.0"
LAMMPS_HOME="${LAMMPS_HOME:-${HOME:-/root}/.cache/capfilm-lammps}"
VENV="$LAMMPS_HOME/venv"
LIBDIR="$LAMMPS_HOME/lib"
mkdir -p "$LAMMPS_HOME" "$LIBDIR"

find_libmpich() {
    # Debian: /usr/lib/<triplet>/libmpich.so.12
    ldconfig -p 2>/dev/null | awk '/libmpich\.so\.12 / && !found {print $NF; found = 1}'
}

lib="$(find_libmpich || true)"
if [ -z "$lib" ] || ! command -v mpiexec >/dev/null; then
    # libmpich12: the MPICH-ABI libmpi.so.12 the wheel links; mpich: mpiexec (2 ranks)
    echo "install.sh: libmpich.so.12 or mpiexec not found; installing Debian's libmpich12 and mpich" >&2
    if [ "$(id -u)" -ne 0 ]; then
        echo "install.sh: need root for apt-get install libmpich12" >&2
        exit 1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq libmpich12 mpich >/dev/null
    lib="$(find_libmpich || true)"
    if [ -z "$lib" ]; then
        echo "install.sh: libmpich12 installed but libmpich.so.12 not in ldconfig" >&2
        exit 1
    fi
fi
ln -sf "$lib" "$LIBDIR/libmpi.so.12"

if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
if ! "$VENV/bin/python" -m pip show lammps 2>/dev/null | grep -q "^Version: $LAMMPS_VERSION\$"; then
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check "lammps==$LAMMPS_VERSION"
fi

# the wheel's real executable (venv/bin/lmp is a Python wrapper)
LMP="$("$VENV/bin/python" -c 'import lammps, os; print(os.path.join(os.path.dirname(lammps.__file__), "lmp"))')"
cat > "$LAMMPS_HOME/env.sh" <<ENV
# source this file: puts the LAMMPS venv and libmpi.so.12 on the paths
export LAMMPS_HOME="$LAMMPS_HOME"
export PATH="$VENV/bin:\$PATH"
export LD_LIBRARY_PATH="$LIBDIR\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
export CAPFILM_LMP="$LMP"
ENV

# smoke test: the executable starts and reports its version; mpiexec for 2 ranks
# (awk reads all of lmp's output: an early exit would end lmp with SIGPIPE,
# which pipefail turns into the script's failure)
LD_LIBRARY_PATH="$LIBDIR${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" "$LMP" -h \
    | awk '/Massively Parallel Simulator/ && !found {sub(/.*Simulator - /, ""); print "install.sh: LAMMPS " $0 " OK"; found = 1}'
command -v mpiexec >/dev/null || echo "install.sh: no mpiexec (Debian's mpich): the 2-rank LAMMPS runs will be skipped" >&2
echo "install.sh: source $LAMMPS_HOME/env.sh"
