//! The particle state on the device (`common.wgsl`): [`Params`], the
//! uniform every kernel reads, and group 0, which binds the parameters, the
//! two position buffers (`x_in`, `x_out`: ping-pong, docs/MODEL.md §4.2),
//! the displacements `disp` (docs/MODEL.md §1–§2) and the per-particle
//! attributes.

use super::{bind, layout, Access, Setup};
use crate::buffers::{BufferPlan, Named, StateGroup};
use particula_core::glam::Vec3;

/// The two position buffers, ping-pong.
pub(crate) const POSITIONS: [&str; 2] = ["positions.0", "positions.1"];
/// The displacement buffer (`disp`).
pub(crate) const DISPLACEMENTS: &str = "displacements";

/// The uniform parameters (`Params` in common.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct Params {
    n: u32,
    mask: u32,
    uniform_attr: u32,
    averaging: u32,
    accel_h2: [f32; 4],
    damping: f32,
    omega: f32,
    cell: f32,
    inv_cell: f32,
    table: u32,
    walk_cap: u32,
    /// The largest separating displacement per contact pass (docs/MODEL.md
    /// §4.5), negative for none: WGSL may assume no infinities.
    max_sep: f32,
    /// SortedCells: the most cells of a dense key box ([`Setup::dense_cap`]).
    dense_cap: u32,
}

/// `v` as a WGSL `vec4<f32>` (w = 0).
pub(crate) fn v4(v: Vec3) -> [f32; 4] {
    [v.x, v.y, v.z, 0.0]
}

/// `v` packed as device vectors.
pub(crate) fn v4s(v: &[Vec3]) -> Vec<[f32; 4]> {
    v.iter().map(|v| v4(*v)).collect()
}

/// The buffers of group 0: parameters, positions (the initial ones in
/// buffer 0), displacements and attributes (one entry when radius and
/// inverse mass are uniform).
pub(crate) fn buffers(setup: &Setup) -> Vec<BufferPlan> {
    let (state, model, n) = (&setup.state, &setup.model, setup.n);
    let uniform_attr = state.radius.is_uniform() && state.inv_mass.is_uniform();
    let attr: Vec<[f32; 2]> = if uniform_attr {
        vec![[state.radius.get(0), state.inv_mass.get(0)]]
    } else {
        (0..setup.plan.len())
            .map(|i| [state.radius.get(i), state.inv_mass.get(i)])
            .collect()
    };
    let walk_cap = match setup.strategy {
        Some(particula_core::GridStrategy::MultiCell) => n.saturating_mul(8),
        _ => n,
    };
    let cell = model.cell.unwrap_or(1.0);
    let params = Params {
        n,
        mask: setup.table - 1,
        uniform_attr: uniform_attr as u32,
        averaging: model.averaging as u32,
        accel_h2: v4(model.accel_h2),
        damping: model.damping,
        omega: model.omega,
        cell,
        inv_cell: 1.0 / cell,
        table: setup.buckets,
        walk_cap,
        max_sep: if model.max_separation.is_finite() {
            model.max_separation
        } else {
            -1.0
        },
        dense_cap: setup.dense_cap,
    };
    let n64 = n as u64;
    vec![
        BufferPlan::uniform("params", &[params]),
        BufferPlan::storage_init(POSITIONS[0], &v4s(&state.x)),
        BufferPlan::storage(POSITIONS[1], 16 * n64),
        BufferPlan::storage_init(DISPLACEMENTS, &v4s(&state.disp)),
        BufferPlan::storage_init("attributes", &attr),
    ]
}

/// Group 0 (common.wgsl): the parameters, positions in and out, the
/// displacements and the attributes.
pub(crate) const STATE_ENTRIES: [(u32, Access); 5] = [
    (0, Access::Uniform),
    (1, Access::Read),
    (2, Access::ReadWrite),
    (3, Access::ReadWrite),
    (4, Access::Read),
];

/// Group 0 (common.wgsl) over the state buffers of `buffers`: the
/// `bind_state` that [`Buffers::new`](crate::buffers::Buffers::new) is given.
pub(crate) fn bind_state(device: &wgpu::Device, buffers: &Named) -> StateGroup {
    let layout = layout(device, "state", &STATE_ENTRIES);
    let x = POSITIONS.map(|p| buffers.get(p));
    let groups = [0usize, 1].map(|k| {
        bind(
            device,
            "state",
            &layout,
            &[
                (0, buffers.get("params").as_entire_binding()),
                (1, x[k].as_entire_binding()),
                (2, x[1 - k].as_entire_binding()),
                (3, buffers.get(DISPLACEMENTS).as_entire_binding()),
                (4, buffers.get("attributes").as_entire_binding()),
            ],
        )
    });
    StateGroup { layout, groups }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::layout_check::assert_mirrors;

    #[test]
    fn params_mirrors_common_wgsl() {
        let src = crate::shaders::INTEGRATE.source();
        assert_mirrors!(
            &src,
            Params,
            "Params",
            [
                n,
                mask,
                uniform_attr,
                averaging,
                accel_h2,
                damping,
                omega,
                cell,
                inv_cell,
                table,
                walk_cap,
                max_sep,
                dense_cap
            ]
        );
    }
}
