#!/usr/bin/env bash
# CI for the Python package: builds it from source with pip (maturin as the PEP 517 backend,
# cargo underneath) into a virtual environment and runs its pytest suite.
#
#   bash python/ci.sh [VENV_DIR]      # default VENV_DIR: target/python/venv
#
# Needs a Rust toolchain and Python >= 3.9 with pip and venv, nothing else: pip fetches maturin
# (build dependency), numpy, pytest, matplotlib and mypy from PyPI. The cargo build goes to target/python/cargo, so
# a second run only relinks. The Rust workspace never builds this crate (the root Cargo.toml
# excludes python/), so `cargo test --workspace` needs no Python.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
venv=${1:-$root/target/python/venv}
python=${PYTHON:-python3}
export CARGO_TARGET_DIR=$root/target/python/cargo
export CARGO_TERM_COLOR=never
export PIP_DISABLE_PIP_VERSION_CHECK=1

step() {
    echo "==> $*"
    local start=$SECONDS
    "$@"
    echo "<== $(( SECONDS - start )) s: $*"
}

# The bindings are formatted and linted like the workspace.
step cargo fmt --manifest-path python/Cargo.toml -- --check
step cargo clippy --manifest-path python/Cargo.toml --all-targets -- -D warnings
if [[ ! -x $venv/bin/python ]]; then
    step "$python" -m venv "$venv"
fi
"$venv/bin/python" --version
# Builds the abi3 wheel and installs it with pytest and mypy. pip always rebuilds and reinstalls a
# local directory, so no --force-reinstall. The wheel is built in Cargo.toml's `ci` profile: the
# code a user's `pip install ./python` builds, at opt-level 1 instead of 3: the cold build, the
# longest step of this script, takes about a quarter less (295 s against 400 s on two cores),
# and the test suite runs in seconds either way.
step "$venv/bin/python" -m pip install --quiet "./python[test,typing]" \
    --config-settings=build-args="--profile ci"
# Run from the repository root: inside python/, `python -m pytest` would import the source
# package (without its compiled module) instead of the installed one.
step "$venv/bin/python" -m pytest python/tests -q
# The .pyi stubs against the compiled module: names, signatures, defaults (run outside the
# source tree for the same reason).
(cd "$venv" && step bin/python -m mypy.stubtest pmcts)
