// cover_scan: one workgroup per setup of the chunk (chunk_setups) turns its row of bucket counts into
// offsets (exclusive prefix sums over the LOOKUP_PIXELS buckets) and writes the row's
// total at its end, so that bucket p holds [row[p], row[p + 1]). Each invocation sums a
// contiguous run of buckets; the runs' sums are scanned in workgroup memory.

@group(0) @binding(0) var<storage, read_write> buckets: array<u32>;
@group(0) @binding(1) var<uniform> cover: CoverParams;
@group(0) @binding(2) var<storage, read> chunk_setups: array<u32>;

const RUN: u32 = LOOKUP_PIXELS / WORKGROUP_SIZE;

var<workgroup> run_sums: array<u32, WORKGROUP_SIZE>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let row = (chunk_setups[wid.x] - cover.first_setup) * BUCKET_ROW;
    let first = row + lid * RUN;
    var sum = 0u;
    for (var k = 0u; k < RUN; k = k + 1u) {
        sum = sum + buckets[first + k];
    }
    run_sums[lid] = sum;
    workgroupBarrier();
    // Inclusive Hillis–Steele scan of the run sums.
    for (var stride = 1u; stride < WORKGROUP_SIZE; stride = stride * 2u) {
        var value = run_sums[lid];
        if (lid >= stride) {
            value = value + run_sums[lid - stride];
        }
        workgroupBarrier();
        run_sums[lid] = value;
        workgroupBarrier();
    }
    var offset = run_sums[lid] - sum;
    for (var k = 0u; k < RUN; k = k + 1u) {
        let count = buckets[first + k];
        buckets[first + k] = offset;
        offset = offset + count;
    }
    if (lid == WORKGROUP_SIZE - 1u) {
        buckets[row + LOOKUP_PIXELS] = offset;
    }
}
