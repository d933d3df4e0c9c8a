#!/usr/bin/env bash
# The GPU check and benchmark, for a machine with a real GPU: builds in
# release, runs the particula-gpu tests with a GPU required (a missing
# adapter fails them instead of skipping), then prints the benchmark table
# of examples/gpu_bench.rs (granular box at 10^5, 10^6, 10^7 particles,
# every strategy, k = 1, 2, 4). The granular box is a compact pile (its
# cell box has far fewer than 4·N + 64 cells), so its SortedCells rows run
# the dense cell-key layout (9 contiguous row ranges per particle, chosen
# on the device; the `layout` column says `dense`); the tests include
# sparse scenes for the hashed one. The SortedCells rows are then rerun
# with hashed keys forced (PARTICULA_BENCH_LAYOUT=hashed): the dense
# layout's gain on this device, side by side.
#
#   backend-gpu/bench-on-gpu.sh            # from anywhere in the repository
#   PARTICULA_BENCH_N=10000 PARTICULA_BENCH_WARM=20 PARTICULA_BENCH_STEPS=10 \
#       backend-gpu/bench-on-gpu.sh        # a quick run (e.g. on lavapipe)
#
# wgpu picks the adapter; WGPU_BACKEND=vulkan|gl|metal|dx12 and
# WGPU_ADAPTER_NAME choose one. The adapter is printed in every row.
set -euo pipefail
cd "$(dirname "$0")/.."

# lavapipe and some drivers warn (or fail) without a private runtime dir.
if [ -z "${XDG_RUNTIME_DIR:-}" ]; then
    XDG_RUNTIME_DIR="$(mktemp -d)"
    chmod 700 "$XDG_RUNTIME_DIR"
    export XDG_RUNTIME_DIR
fi

echo "== build (release)"
cargo build --release -p particula-gpu --tests --examples

echo "== tests (PARTICULA_REQUIRE_GPU=1)"
tests_rc=0
PARTICULA_REQUIRE_GPU=1 cargo test --release -p particula-gpu || tests_rc=$?

echo "== benchmark"
cargo run --release -p particula-gpu --example gpu_bench

echo "== benchmark, SortedCells with hashed cell keys forced (compare with its dense rows above)"
PARTICULA_BENCH_STRATEGY=Sorted PARTICULA_BENCH_LAYOUT=hashed \
    cargo run --release -p particula-gpu --example gpu_bench

if [ "$tests_rc" -ne 0 ]; then
    echo "== the GPU tests FAILED (exit $tests_rc): see above; the table is not a validated run"
    exit "$tests_rc"
fi
echo "== the GPU tests passed"
