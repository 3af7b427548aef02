#!/usr/bin/env bash
# Read a mono and a binary capfilm run back with the tools users have:
# ASE and OVITO, installed from PyPI into a virtual environment, then
# scripts/check_clients.py asserts frames, times, positions, radii, box, pbc
# and species against final.csv and the scene. Called by .ci/run; needs
# python3 (with venv) and network access to PyPI. Not part of the README's
# `cargo test --release`, which stays Python-free.
#
#   scripts/check-clients.sh            # venv in $CARGO_TARGET_DIR (or target/)/clients-venv
#   CAPFILM_CLIENTS_VENV=/tmp/v scripts/check-clients.sh
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
venv="${CAPFILM_CLIENTS_VENV:-$target/clients-venv}"
# the versions this was checked with (bug-fix releases allowed)
pkgs=("ase~=3.30.0" "ovito~=3.17.0")

if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv" || {
        echo "error: check-clients.sh: 'python3 -m venv $venv' failed; install python3 with venv (Debian: apt-get install python3-venv)" >&2
        exit 1
    }
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "${pkgs[@]}"

# the binary the integration tests use (after .ci/run's `cargo test --release`
# this is a no-op; `cargo build --release` would link it again against the
# library built without the dev-dependencies' features)
cargo test --release --no-run --quiet
bin="$target/release/capfilm"

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# small runs: 200 particles, frames every 4e-8 s to 2e-7 s (6 frames, every
# second output row), denser than the paper so that particles move and touch
common=(--set particles.count=200 --set particles.coverage=0.2
        --set output.t_end_s=2e-7 --set output.interval_s=2e-8
        --set output.trajectory_interval_s=4e-8)
"$bin" run data/scenes/mono-100nm.toml --out "$work/mono" "${common[@]}" > /dev/null
"$bin" run data/scenes/binary-80-120nm.toml --out "$work/binary-open" "${common[@]}" \
    --set box.boundary=open > /dev/null

"$venv/bin/python" scripts/check_clients.py "$work/mono" "$work/binary-open"
