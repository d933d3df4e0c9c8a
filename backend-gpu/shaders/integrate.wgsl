// Stage 1 (seed eq. 7, displacement form): d = δ·d + a·h²; x += d, in place
// on the current positions (bound as `xb`); pinned particles are skipped.

@compute @workgroup_size(64)
fn integrate(@builtin(workgroup_id) wid: vec3<u32>,
             @builtin(num_workgroups) nwg: vec3<u32>,
             @builtin(local_invocation_index) lid: u32) {
    let i = linear_index(wid, nwg, lid);
    if (i >= P.n) {
        return;
    }
    if (attr_of(i).y > 0.0) {
        let d = dd[i].xyz * P.damping + P.accel_h2.xyz;
        dd[i] = vec4<f32>(d, 0.0);
        xb[i] = vec4<f32>(xb[i].xyz + d, 0.0);
    }
}
