#!/usr/bin/env bash
# The test command of the project: every Rust test (unit, integration, doctests), then the
# Python package built from source and installed into .venv as a user would, then its doctests
# (the Examples of every docstring) and its tests.
#
#   bash scripts/test-all.sh
#
# Needs only a Rust toolchain (cargo), python3 (>= 3.9) with venv or virtualenv, and access to
# crates.io and PyPI. Environment:
#   PYTHON   the interpreter for the venv (default: python3)
#   VENV     the venv directory (default: .venv in the repository root; reused if it works)
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
PYTHON=${PYTHON:-python3}
VENV=${VENV:-$ROOT/.venv}
START=$SECONDS

section() {
    printf '\n==> %s  [%ds]\n' "$*" "$((SECONDS - START))"
}

# ---------------------------------------------------------------------------------------------
section "Rust: cargo test --workspace"
cargo --version
cargo test --workspace

# The `sc` binary, for the test that compares the CLI with the wheel (tests/python/test_cli.py).
section "Rust: cargo build -p sc-cli (the sc binary for the CLI/wheel comparison)"
cargo build -p sc-cli --bin sc

# ---------------------------------------------------------------------------------------------
section "Python: virtual environment $VENV"
venv_works() {
    [ -x "$VENV/bin/python" ] && "$VENV/bin/python" -c 'import sys; assert sys.version_info >= (3, 9)' \
        && "$VENV/bin/python" -m pip --version >/dev/null 2>&1
}
if venv_works; then
    echo "reusing $VENV"
else
    rm -rf "$VENV"
    if ! "$PYTHON" -m venv "$VENV"; then
        # Debian's python3 without python3-venv has no ensurepip: use virtualenv instead.
        echo "python3 -m venv failed; trying virtualenv" >&2
        rm -rf "$VENV"
        "$PYTHON" -m virtualenv --version >/dev/null 2>&1 \
            || "$PYTHON" -m pip install -q virtualenv \
            || "$PYTHON" -m pip install -q --user virtualenv
        "$PYTHON" -m virtualenv -q "$VENV"
    fi
fi
PY=$VENV/bin/python
"$PY" --version

section "Python: pip install --upgrade pip maturin pytest numpy mypy matplotlib pandas dask[distributed]"
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1
# mypy: tests/python/test_package.py checks the .pyi stubs against the module with stubtest.
"$PY" -m pip install -q --upgrade pip maturin pytest numpy mypy matplotlib pandas "dask[distributed]"
"$PY" -m pip --version

# `pip install .` is what users do: pip runs maturin (pyproject.toml) in an isolated build
# environment, builds the release wheel in target/ and installs it (replacing an older one).
section "Python: pip install . (build the slidercrank wheel with maturin)"
"$PY" -m pip install "$ROOT"
"$PY" -c 'import slidercrank, sys; print("slidercrank", slidercrank.__version__, "from", slidercrank.__file__)'

# ---------------------------------------------------------------------------------------------
# Every Examples section of the installed package's docstrings (what help() shows) runs as a
# doctest; a failing example fails the run.
section "Python: doctests of the installed package (pytest --doctest-modules --pyargs slidercrank)"
"$PY" -m pytest -q -p no:cacheprovider --doctest-modules --pyargs slidercrank

section "Python: pytest tests/python"
# Run from the repository root against the installed package (python/ is not on sys.path).
# pytest's summary stays the last line of the output.
"$PY" -m pytest -q tests/python
