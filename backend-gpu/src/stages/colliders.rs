//! Environment colliders (`colliders.wgsl`, docs/MODEL.md §6): each free
//! particle against every collider in scene order, in place; with friction
//! (the `colliders+material` module, docs/MODEL.md §3.2, (E12b)) each
//! correction followed by the collider's friction, with that collider's
//! coefficients (its own material or the scene's).

use super::common::v4;
use super::{Access, InPlace, Setup};
use crate::buffers::{BufferPlan, Buffers};
use crate::context::Context;
use crate::shaders;
use particula_core::{BackendError, Collider, Side};

/// The device layout of a [`Collider`] (`Collider` in colliders.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuCollider {
    a: [f32; 4],
    b: [f32; 4],
    kind: u32,
    side: u32,
    radius: f32,
    pad: u32,
}

impl GpuCollider {
    fn new(c: &Collider<particula_core::glam::Vec3>) -> Self {
        // Kind 0 (a plane), side 0 (inside) and every field not set below
        // zero.
        let mut out: GpuCollider = bytemuck::Zeroable::zeroed();
        let side = |s: &Side| match s {
            Side::Inside => 0,
            Side::Outside => 1,
        };
        match c {
            Collider::Plane { point, normal } => {
                out.a = v4(*point);
                out.b = v4(*normal);
            }
            Collider::Box { min, max, side: sd } => {
                out.kind = 1;
                out.a = v4(*min);
                out.b = v4(*max);
                out.side = side(sd);
            }
            Collider::Sphere {
                center,
                radius,
                side: sd,
            } => {
                out.kind = 2;
                out.a = v4(*center);
                out.radius = *radius;
                out.side = side(sd);
            }
            Collider::Capsule { a, b, radius } => {
                out.kind = 3;
                out.a = v4(*a);
                out.b = v4(*b);
                out.radius = *radius;
            }
        }
        out
    }
}

/// The device layout of one collider's coefficients (`ColliderMaterial`
/// in colliders_material.wgsl): [`particula_core::state::Model`]'s
/// `collider_friction` (μ_s = μ_k = 0 without) and `collider_restitution`,
/// the values the CPU backends use.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuColliderMaterial {
    mu_s: f32,
    mu_k: f32,
    e: f32,
    pad: f32,
}

/// The buffer of the colliders' coefficients.
const MATERIALS: &str = "colliders.material";

/// The collider buffer, and with friction or restitution the colliders'
/// coefficients (none in a plan without: its buffers are the frictionless
/// model's).
pub(crate) fn buffers(setup: &Setup) -> Vec<BufferPlan> {
    let m = &setup.model;
    let data: Vec<GpuCollider> = m.colliders.iter().map(GpuCollider::new).collect();
    let mut out = vec![BufferPlan::storage_init("colliders", &data)];
    if setup.material {
        let mats: Vec<GpuColliderMaterial> = (0..m.colliders.len())
            .map(|k| {
                let f = m
                    .collider_friction
                    .get(k)
                    .copied()
                    .flatten()
                    .unwrap_or_default();
                GpuColliderMaterial {
                    mu_s: f.stat,
                    mu_k: f.kinetic,
                    e: m.collider_restitution[k],
                    pad: 0.0,
                }
            })
            .collect();
        out.push(BufferPlan::storage_init(MATERIALS, &mats));
    }
    out
}

/// Group 1 of the collider kernels: the colliders, and with friction or
/// restitution the material buffers (no previous-iterate copy: colliders
/// work in place) and the colliders' coefficients (binding 7).
pub(crate) fn own<'b>(setup: &Setup, buffers: &'b Buffers) -> Vec<(u32, Access, &'b wgpu::Buffer)> {
    let mut own = vec![(0, Access::Read, buffers.get("colliders"))];
    own.extend(super::material::entries(setup, buffers, false));
    if setup.material {
        own.push((7, Access::Read, buffers.get(MATERIALS)));
    }
    own
}

/// The collider stage: every particle against the collider buffer (the
/// `colliders+material` module when the plan has friction or restitution).
pub(crate) fn stage(
    ctx: &Context,
    buffers: &Buffers,
    setup: &Setup,
) -> Result<InPlace, BackendError> {
    let shader = match setup.material {
        true => &shaders::COLLIDERS_MAT,
        false => &shaders::COLLIDERS,
    };
    let name = ("colliders", "collide");
    InPlace::with_entries(ctx, buffers, shader, name, &own(setup, buffers), setup.n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::layout_check::assert_mirrors;

    #[test]
    fn gpu_collider_mirrors_colliders_wgsl() {
        let src = shaders::COLLIDERS.source();
        assert_mirrors!(
            &src,
            GpuCollider,
            "Collider",
            [a, b, kind, side, radius, pad]
        );
    }

    #[test]
    fn gpu_collider_material_mirrors_colliders_material_wgsl() {
        let src = shaders::COLLIDERS_MAT.source();
        assert_mirrors!(
            &src,
            GpuColliderMaterial,
            "ColliderMaterial",
            [mu_s, mu_k, e, pad]
        );
    }
}
