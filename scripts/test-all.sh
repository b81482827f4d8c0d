#!/usr/bin/env bash
# The test command of the project: every Rust test (unit, integration, doctests), then the
# Python package built from source and installed into .venv as a user would, then its doctests
# (the Examples of every docstring) and its tests.
#
#   bash scripts/test-all.sh
#
# Needs only a Rust toolchain (cargo), python3 (>= 3.9) with venv or virtualenv, and access to
# crates.io and PyPI; for the browser test of the HTML report (tests/python/test_html.py) also
# Chromium, which is installed with apt-get when missing and running as root (without it that
# test is skipped, loudly). Environment:
#   PYTHON   the interpreter for the venv (default: python3)
#   VENV     the venv directory (default: .venv in the repository root; reused if it works)
#   SC_HTML_ARTEFACTS  where the browser test saves its screenshots (default:
#            target/html-artefacts)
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
# One copy of every crate in the build, dev-dependencies included (docs/DESIGN.md#dependencies).
# Cargo.lock holds two pins that keep it so: flate2 1.1.5 (later ones take miniz_oxide 0.9
# beside png's 0.8) and half 2.4.1 (later ones take zerocopy-derive, so syn 2 beside syn 3).
section "Rust: cargo tree -d (no duplicate crates)"
if ! dups=$(cargo tree -d --workspace --locked); then
    echo "cargo tree failed (see above)" >&2
    exit 1
fi
if [ -n "$dups" ]; then
    printf '%s\n' "$dups"
    echo "cargo tree -d lists a crate twice (see docs/DESIGN.md#dependencies)" >&2
    exit 1
fi
echo "no crate appears twice"

# ---------------------------------------------------------------------------------------------
section "Rust: cargo test --workspace"
cargo --version
cargo test --workspace

# The `sc` binary, for the tests that compare the CLI with the wheel (tests/python/test_cli.py)
# and render its HTML reports (test_html.py). The test profile (optimised, see Cargo.toml) is
# the one `cargo test` just built it with: nothing is compiled again, and the diagnoses run fast.
section "Rust: cargo build -p sc-cli --profile test (the sc binary for the Python tests)"
cargo build -p sc-cli --bin sc --profile test
# Disk, for a run that dies of a full disk (the linker then fails with SIGBUS).
du -sh target 2>/dev/null | sed 's/^/disk used by /' || true
df -h . | sed 's/^/disk: /' || true

# ---------------------------------------------------------------------------------------------
section "Browser: Chromium for tests/python/test_html.py"
find_chromium() {
    for c in chromium chromium-browser google-chrome; do
        if command -v "$c" >/dev/null 2>&1; then command -v "$c"; return 0; fi
    done
    return 1
}
if ! find_chromium >/dev/null && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "no chromium: installing Debian's chromium package with apt-get"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq </dev/null || true
    apt-get install -y -qq chromium </dev/null || echo "apt-get install chromium failed" >&2
fi
if CHROMIUM=$(find_chromium); then
    export SC_CHROMIUM=$CHROMIUM
    "$CHROMIUM" --version 2>/dev/null || true
else
    printf '%s\n' \
        "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" \
        "!! NO CHROMIUM, AND IT CANNOT BE INSTALLED HERE (needs root and apt-get):      !!" \
        "!! the browser tests of the HTML report (tests/python/test_html.py) will SKIP. !!" \
        "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
fi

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

section "Python: pip install --upgrade pip maturin pytest numpy mypy matplotlib pandas dask[distributed] websocket-client"
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1
# mypy: tests/python/test_package.py checks the .pyi stubs against the module with stubtest.
# websocket-client: tests/python/test_html.py drives Chromium over the DevTools protocol.
"$PY" -m pip install -q --upgrade pip maturin pytest numpy mypy matplotlib pandas "dask[distributed]" \
    websocket-client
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
