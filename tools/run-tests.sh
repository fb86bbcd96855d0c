#!/usr/bin/env bash
# Runs the whole test suite (after tools/setup.sh has built it). Tests that read
# ../shared/data skip with a message where it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
ctest --test-dir build --output-on-failure -j "$(nproc)" "$@"
