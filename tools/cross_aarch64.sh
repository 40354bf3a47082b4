#!/bin/sh
# Cross-builds `pamd` for a 64-bit Arm Linux robot computer (Raspberry Pi 5 and the like):
#
#     tools/cross_aarch64.sh [--release] [cargo build options...]
#
# The binary lands in target/aarch64-unknown-linux-gnu/{debug,release}/pamd; copy it to the
# robot, or run it here under qemu-aarch64 (runtime/tests/aarch64_parity.rs does).
# Needs, on Debian: `dpkg --add-architecture arm64 && apt-get update && apt-get install
# gcc-aarch64-linux-gnu libc6-dev-arm64-cross libasound2-dev:arm64` (qemu-user to run it
# here), and `rustup target add aarch64-unknown-linux-gnu`. On the Pi itself plain
# `cargo build --release -p pamd --bin pamd` does the same.
set -eu
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER="${CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER:-aarch64-linux-gnu-gcc}"
# cpal's ALSA bindings find the Arm libasound through pkg-config.
export PKG_CONFIG_ALLOW_CROSS=1
export PKG_CONFIG_LIBDIR_aarch64_unknown_linux_gnu=/usr/lib/aarch64-linux-gnu/pkgconfig
export PKG_CONFIG_SYSROOT_DIR_aarch64_unknown_linux_gnu=/
cd "$(dirname "$0")/.."
exec cargo build --target aarch64-unknown-linux-gnu -p pamd --bin pamd "$@"
