// Batched curve evaluation by de Casteljau's algorithm (shared/de_casteljau.wgsl):
// one invocation per (curve, parameter) of a ragged chunk.

@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_de_casteljau(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let workgroup = linear_workgroup(workgroup_id);
    let point = workgroup * WORKGROUP_SIZE + lane;
    if (point >= chunk.point_count) {
        return;
    }
    let s = locate_sample(workgroup, point);
    write_jet(s, project_jet(s.rational, de_casteljau_jet(s)));
}
