// Statistics counters (64-bit as lo/hi u32 pairs; no float atomics):
// [0..2) candidate pair tests, [2..4) contacts projected.
@group(1) @binding(15) var<storage, read_write> counters: array<atomic<u32>, 4>;

fn add64(k: u32, v: u32) {
    if (v == 0u) {
        return;
    }
    let old = atomicAdd(&counters[k], v);
    if (old + v < old) {
        atomicAdd(&counters[k + 1u], 1u);
    }
}

fn flush_counts() {
    add64(0u, acc_tests);
    add64(2u, acc_contacts);
}
