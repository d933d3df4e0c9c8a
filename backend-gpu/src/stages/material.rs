//! Friction and restitution (`material.wgsl`, `grid_material.wgsl`,
//! `colliders_material.wgsl`, `restitution.wgsl`; docs/MODEL.md §3.2–§3.3):
//! the material uniform and the displacement copies a plan with friction or
//! restitution adds (the restitution stage itself is
//! [`super::restitution`]). A plan with neither builds none of this: its modules compose `grid_plain.wgsl` and `colliders_plain.wgsl`
//! and its pipelines and buffers are those of the frictionless model.

use super::{Access, Setup};
use crate::buffers::{BufferPlan, Buffers};

/// The material uniform (group 1, binding 4).
pub(crate) const MATERIAL: &str = "material";
/// The displacements of the previous iterate (binding 5), with a grid.
pub(crate) const DISP_PREV: &str = "disp.prev";
/// The predicted displacements (binding 6), with restitution.
pub(crate) const PREDICTED: &str = "restitution.predicted";

/// The device layout of the material (`Material` in material.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuMaterial {
    mu_s: f32,
    mu_k: f32,
    e: f32,
    threshold: f32,
}

impl GpuMaterial {
    /// The plan's coefficients at f32, rounded as the CPU backends round
    /// them: μ_s and μ_k by `Friction::of` (0 without friction), e and the
    /// threshold 2·|g|·h² as `core::restitution::Restitution::new`.
    fn new(setup: &Setup) -> Self {
        let s = setup.plan.scene();
        let h = setup.plan.h();
        let f = setup.model.friction.unwrap_or_default();
        GpuMaterial {
            mu_s: f.stat,
            mu_k: f.kinetic,
            e: s.material.restitution as f32,
            threshold: (2.0 * s.forces.gravity.length() * h * h) as f32,
        }
    }
}

/// The buffers of friction and restitution: the material uniform, the
/// copy of the previous iterate's displacements (with a grid) and the
/// predicted displacements (with restitution); none for a plan with
/// neither.
pub(crate) fn buffers(setup: &Setup) -> Vec<BufferPlan> {
    if !setup.material {
        return Vec::new();
    }
    let n16 = 16 * setup.n as u64;
    let mut out = vec![BufferPlan::uniform(MATERIAL, &[GpuMaterial::new(setup)])];
    if setup.strategy.is_some() {
        out.push(BufferPlan::storage(DISP_PREV, n16));
    }
    if setup.restitution {
        out.push(BufferPlan::storage(PREDICTED, n16));
    }
    out
}

/// The group-1 entries of the material buffers that `setup` has (binding,
/// access, buffer name), for the grid and collider stages.
pub(crate) fn entry_names(setup: &Setup, with_prev: bool) -> Vec<(u32, Access, &'static str)> {
    let mut out = Vec::new();
    if setup.material {
        out.push((4, Access::Uniform, MATERIAL));
        if with_prev {
            out.push((5, Access::ReadWrite, DISP_PREV));
        }
        if setup.restitution {
            out.push((6, Access::ReadWrite, PREDICTED));
        } else if with_prev {
            // Every grid walk reaches the restitution hook, so binding 6 is
            // statically used by all the grid kernels; without restitution
            // that hook never runs, and `disp.prev` stands in (no buffer
            // allocated for nothing).
            out.push((6, Access::ReadWrite, DISP_PREV));
        }
    }
    out
}

/// [`entry_names`] with the buffers of `buffers`.
pub(crate) fn entries<'b>(
    setup: &Setup,
    buffers: &'b Buffers,
    with_prev: bool,
) -> Vec<(u32, Access, &'b wgpu::Buffer)> {
    entry_names(setup, with_prev)
        .into_iter()
        .map(|(b, a, name)| (b, a, buffers.get(name)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaders;
    use crate::stages::layout_check::assert_mirrors;

    #[test]
    fn gpu_material_mirrors_material_wgsl() {
        let src = shaders::RESTITUTION.source();
        assert_mirrors!(&src, GpuMaterial, "Material", [mu_s, mu_k, e, threshold]);
    }
}
