//! The restitution stage (`restitution.wgsl`, and the restitution kernels
//! of the grid's and the colliders' `+material` modules; docs/MODEL.md
//! §3.3), run once per substep after the relaxation, only in a plan with
//! e > 0. Its buffers and bindings are [`super::material`]'s.

use super::material::PREDICTED;
use super::{colliders, Access, Cursor, InPlace, Kernel, Pipelines, Setup};
use crate::buffers::Buffers;
use crate::context::Context;
use crate::shaders;
use particula_core::{BackendError, Stage};

/// The restitution stage (docs/MODEL.md §3.3): `save` (p ← d after
/// integration), and after the relaxation, with a grid, `predict` (the
/// predicted positions into the back buffer), the grid's restitution walk
/// ([`super::grid::Grid::encode_restitution`]) and back; then the
/// colliders' restitution in place.
pub(crate) struct Restitution {
    save: Kernel,
    predict: Kernel,
    bind: wgpu::BindGroup,
    colliders: Option<InPlace>,
    /// Whether contacts bounce (the scene's e > 0; the stage may be there
    /// for a collider's own material only).
    contacts: bool,
    n: u32,
}

impl Restitution {
    /// Builds the stage of a plan with [`Stage::Restitution`].
    pub fn new(ctx: &Context, buffers: &Buffers, setup: &Setup) -> Result<Self, BackendError> {
        let colliders = setup
            .stages
            .has(Stage::Colliders)
            .then(|| {
                let own = colliders::own(setup, buffers);
                let name = ("restitution.colliders", "restitution");
                let shader = &shaders::COLLIDERS_MAT;
                InPlace::with_entries(ctx, buffers, shader, name, &own, setup.n)
            })
            .transpose()?;
        ctx.scoped("creating the restitution pipelines", || {
            let device = &ctx.device;
            let own = [(6, Access::ReadWrite, buffers.get(PREDICTED))];
            let (l, bind) = super::group(device, "restitution", &own);
            let p = Pipelines::new(
                device,
                &shaders::RESTITUTION,
                &buffers.state.layout,
                Some(&l),
            );
            Restitution {
                save: p.kernel("restitution.save", "save"),
                predict: p.kernel("restitution.predict", "predict"),
                bind,
                colliders,
                contacts: setup.plan.scene().material.has_restitution(),
                n: setup.n,
            }
        })
    }

    /// Records the save of the predicted displacements (after integration).
    pub fn encode_save(&self, pass: &mut wgpu::ComputePass<'_>, cursor: &mut Cursor<'_>) {
        cursor.in_place(pass, &self.save, Some(&self.bind), self.n);
    }

    /// Records the stage (after the substep's iterations): contacts through
    /// `grid` when the plan has one, then colliders.
    pub fn encode(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        cursor: &mut Cursor<'_>,
        grid: Option<&super::grid::Grid>,
    ) {
        if let Some(g) = grid.filter(|_| self.contacts) {
            cursor.read(pass, &self.predict, Some(&self.bind), self.n);
            cursor.swap();
            g.encode_restitution(pass, cursor);
            cursor.swap();
        }
        if let Some(c) = &self.colliders {
            c.encode(pass, cursor);
        }
    }

    /// Pipeline names: save, predict, then the colliders' restitution.
    pub fn names(&self, out: &mut Vec<&'static str>) {
        out.push(self.save.name);
        out.push(self.predict.name);
        if let Some(c) = &self.colliders {
            c.names(out);
        }
    }
}
