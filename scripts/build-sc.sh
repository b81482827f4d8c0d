#!/usr/bin/env bash
# Build the release `sc` binary: ${CARGO_TARGET_DIR:-target}/release/sc.
#
#   bash scripts/build-sc.sh            # static where it can be, else dynamic
#   SC_LINK=dynamic bash scripts/build-sc.sh   # plain `cargo build --release -p sc-cli`
#   SC_LINK=static  bash scripts/build-sc.sh   # static, or fail
#
# On Linux with glibc the binary is linked statically: `cargo rustc` passes
# `-C target-feature=+crt-static` to the final link only, so every library crate is compiled
# exactly as `cargo build --release` compiles it (a RUSTFLAGS setting would also reach the
# proc-macro crates, which cannot be static). A static binary skips the dynamic loader (three
# shared libraries mapped, relocated and bound at start), which on a 2-core VM is about 1 ms of
# the 6-9 ms that a whole `sc identify` process takes (BENCHMARKS.md, "Session 19"). Its
# answers are the same bits as the dynamic build's: scripts/test-all.sh builds it this way and
# compares the two with scripts/compare-sc-builds.py. Elsewhere (macOS, musl, no libc.a), or
# when the static link fails, the build falls back to `cargo build --release -p sc-cli`.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
SC=${CARGO_TARGET_DIR:-target}/release/sc
link=${SC_LINK:-auto}
case $link in auto | static | dynamic) ;; *)
    echo "SC_LINK must be auto, static or dynamic (got '$link')" >&2
    exit 2 ;;
esac

glibc_linux() {
    # Captured first: under pipefail, `ldd --version | head` can fail by SIGPIPE.
    local version
    [ "$(uname -s)" = Linux ] && command -v ldd >/dev/null 2>&1 || return 1
    version=$(ldd --version 2>&1 || true)
    grep -qiE 'glibc|gnu libc' <<<"${version%%$'\n'*}"
}

# The linker writes the binary through the page cache in small pieces; a copy written in one
# pass is cached in large folios, and each process then maps the binary's code with fewer page
# faults: on the 2-core VM of BENCHMARKS.md (Linux 7.3, ext4) `sc identify` started 0.9 ms
# sooner from a copy than from the linker's file. `cargo install` copies too. So the build
# ends by replacing the file with a copy of itself (temp file, then rename).
settle() {
    cp "$SC" "$SC.copy.$$" && mv -f "$SC.copy.$$" "$SC"
}

if [ "$link" != dynamic ] && glibc_linux; then
    if cargo rustc --release -p sc-cli --bin sc -- -C target-feature=+crt-static \
        && "$SC" --version >/dev/null; then
        settle
        echo "$SC: statically linked (glibc)"
        exit 0
    fi
    if [ "$link" = static ]; then
        echo "the static link of sc failed (see above)" >&2
        exit 1
    fi
    echo "the static link of sc failed; building a dynamically linked sc instead" >&2
elif [ "$link" = static ]; then
    echo "SC_LINK=static needs Linux with glibc" >&2
    exit 1
fi
cargo build --release -p sc-cli
settle
echo "$SC: dynamically linked"
