//! The pipeline stages of the GPU backend, one module per stage, each beside
//! the `.wgsl` file it drives (composed by [`crate::shaders`]).
//!
//! A stage owns its compute pipelines and bind groups; the device buffers
//! belong to [`crate::buffers::Buffers`]. A stage is built from
//! `(&Context, &Buffers, &Setup)` into a `Result<_, BackendError>`
//! (`Grid::new`, `Bars::new`; `integrate::stage`, `point::anchors`,
//! `point::guides` and `colliders::stage` build an [`InPlace`], the
//! one-kernel stage that works in place) and recorded by
//! `encode(&self, pass, &mut Cursor)`. This module holds what the stages
//! share: the [`Setup`] derived from the plan, the one bind-group helper
//! ([`group`], [`layout`], [`bind`]), [`Pipelines`] (a shader module and
//! its pipeline layout), [`InPlace`] and the [`Cursor`] that records
//! dispatches and tracks which position buffer is the front one
//! (docs/MODEL.md §4.2: Jacobi passes read one iterate and write the next).

pub(crate) mod bars;
pub(crate) mod colliders;
pub(crate) mod common;
pub(crate) mod contacts;
pub(crate) mod counters;
pub(crate) mod grid;
pub(crate) mod integrate;
pub(crate) mod kinematic;
pub(crate) mod material;
pub(crate) mod point;
pub(crate) mod restitution;

use crate::buffers::Buffers;
use crate::context::Context;
use crate::shaders::ShaderModule;
use particula_core::graph::{colour_bars, Csr};
use particula_core::grid::table_size;
use particula_core::state::{Model, State};
use particula_core::{BackendError, GridStrategy, Order, Plan, Stage, Stages};

/// Invocations per workgroup of the per-item kernels (`WG` in common.wgsl).
pub(crate) const WG: u32 = 64;

/// What every stage reads of the plan, derived once: the f32 model and
/// initial state of the core and the device layout choices.
pub(crate) struct Setup<'a> {
    pub plan: &'a Plan,
    pub model: Model<f32>,
    pub state: State<f32>,
    pub stages: Stages,
    /// Particles.
    pub n: u32,
    /// The grid strategy (`None` without [`Stage::Grid`]).
    pub strategy: Option<GridStrategy>,
    /// Constraint averaging of contacts (docs/MODEL.md §4.3): a counting
    /// pass and a buffer of N counts before every contact pass.
    pub contact_counts: bool,
    /// Buckets of the grid hash table (`particula_core::grid::table_size`).
    pub table: u32,
    /// SortedCells: the most cells of a dense key box
    /// ([`grid::dense_cap`]), 0 when [`crate::GpuOptions::hashed_cells`]
    /// forces the hashed layout; 0 for the other strategies.
    pub dense_cap: u32,
    /// Buckets of the grid's tables: [`Setup::table`], for SortedCells
    /// at least [`grid::dense_cap`] (the keys of a dense box).
    pub buckets: u32,
    /// The device's uniform-buffer offset alignment (at least 16).
    pub align: u64,
    /// Bars by colour (docs/MODEL.md §4.4) with [`Order::Coloured`].
    pub colours: Option<Csr>,
    /// Anchor rows (particle → its anchors), see [`point::sparse_rows`].
    pub anchor_rows: (u32, Vec<u32>),
    /// Guide rows (particle → its guides).
    pub guide_rows: (u32, Vec<u32>),
    /// Friction of contacts (docs/MODEL.md §3.2): `model.friction` is set.
    pub friction: bool,
    /// Restitution (§3.3): the plan has [`Stage::Restitution`].
    pub restitution: bool,
    /// Any of these or a collider with friction: the stages use the
    /// `+material` modules and buffers
    /// ([`material`]).
    pub material: bool,
}

impl<'a> Setup<'a> {
    /// Derives the setup of a resolved plan on a device with `limits`.
    pub fn new(plan: &'a Plan, limits: &wgpu::Limits, hashed_cells: bool) -> Self {
        let model = Model::<f32>::new(plan);
        let state = State::<f32>::new(plan);
        let stages = plan.stages();
        let strategy = stages.has(Stage::Grid).then_some(plan.grid());
        let contact_counts = model.averaging && strategy.is_some() && stages.has(Stage::Contacts);
        let colours = (stages.has(Stage::Bars) && model.order == Order::Coloured)
            .then(|| colour_bars(plan.len(), &model.bar_pairs()));
        let anchor_rows = point::sparse_rows(model.anchors.iter().map(|a| a.particle));
        let guide_rows = point::sparse_rows(model.guides.iter().map(|g| g.particle));
        let friction = model.friction.is_some();
        let collider_friction = !model.collider_friction.is_empty();
        let restitution = stages.has(Stage::Restitution);
        let table = table_size(plan.len()) as u32;
        let sorted = strategy == Some(GridStrategy::SortedCells);
        let dense_cap = grid::dense_cap(plan.len());
        Setup {
            plan,
            n: plan.len() as u32,
            table,
            dense_cap: if sorted && !hashed_cells {
                dense_cap
            } else {
                0
            },
            buckets: if sorted { table.max(dense_cap) } else { table },
            align: limits.min_uniform_buffer_offset_alignment.max(16) as u64,
            model,
            state,
            stages,
            strategy,
            contact_counts,
            colours,
            anchor_rows,
            guide_rows,
            friction,
            restitution,
            material: friction || collider_friction || restitution,
        }
    }
}

/// How a shader sees a bound buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Access {
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>`.
    Read,
    /// `var<storage, read_write>`.
    ReadWrite,
}

/// The bind-group layout of `entries` (binding, access), compute only.
pub(crate) fn layout(
    device: &wgpu::Device,
    label: &str,
    entries: &[(u32, Access)],
) -> wgpu::BindGroupLayout {
    let entries: Vec<_> = entries
        .iter()
        .map(|&(binding, access)| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: match access {
                    Access::Uniform => wgpu::BufferBindingType::Uniform,
                    Access::Read => wgpu::BufferBindingType::Storage { read_only: true },
                    Access::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect();
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &entries,
    })
}

/// A bind group of `layout` binding `entries` (binding, resource).
pub(crate) fn bind(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    entries: &[(u32, wgpu::BindingResource<'_>)],
) -> wgpu::BindGroup {
    let entries: Vec<_> = entries
        .iter()
        .map(|(binding, resource)| wgpu::BindGroupEntry {
            binding: *binding,
            resource: resource.clone(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A layout and its one bind group from one list of (binding, access,
/// buffer): the usual group 1 of a stage.
pub(crate) fn group(
    device: &wgpu::Device,
    label: &str,
    entries: &[(u32, Access, &wgpu::Buffer)],
) -> (wgpu::BindGroupLayout, wgpu::BindGroup) {
    let access: Vec<_> = entries.iter().map(|&(b, a, _)| (b, a)).collect();
    let l = layout(device, label, &access);
    let resources: Vec<_> = entries
        .iter()
        .map(|&(b, _, buf)| (b, buf.as_entire_binding()))
        .collect();
    let g = bind(device, label, &l, &resources);
    (l, g)
}

/// One compute pipeline and its name (reported by
/// [`crate::GpuBackend::pipelines`]).
pub(crate) struct Kernel {
    pub name: &'static str,
    pub pipeline: wgpu::ComputePipeline,
}

/// A compiled shader module with its pipeline layout (group 0: the state;
/// group 1: the stage's own layout, if any), making one [`Kernel`] per
/// entry point.
pub(crate) struct Pipelines<'a> {
    device: &'a wgpu::Device,
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
}

impl<'a> Pipelines<'a> {
    /// Compiles `shader` (composed by [`ShaderModule::source`]).
    pub fn new(
        device: &'a wgpu::Device,
        shader: &ShaderModule,
        state: &wgpu::BindGroupLayout,
        own: Option<&wgpu::BindGroupLayout>,
    ) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(shader.name),
            source: wgpu::ShaderSource::Wgsl(shader.source().into()),
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(shader.name),
            bind_group_layouts: &[Some(state), own],
            immediate_size: 0,
        });
        Pipelines {
            device,
            module,
            layout,
        }
    }

    /// The pipeline of entry point `entry`, reported as `name`.
    pub fn kernel(&self, name: &'static str, entry: &'static str) -> Kernel {
        let pipeline = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(name),
                layout: Some(&self.layout),
                module: &self.module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            });
        Kernel { name, pipeline }
    }
}

/// A stage of one kernel that works in place on the front positions over
/// a fixed number of items (integration, anchors, guides, colliders): its
/// pipeline, its group 1 (if any) and its extent.
pub(crate) struct InPlace {
    kernel: Kernel,
    bind: Option<wgpu::BindGroup>,
    items: u32,
}

impl InPlace {
    /// Compiles entry point `entry` of `shader` as pipeline `name`, with a
    /// group 1 binding the buffers `own` (binding, buffer name) read-only
    /// (no group 1 when empty), run over `items`.
    pub fn new(
        ctx: &Context,
        buffers: &Buffers,
        shader: &ShaderModule,
        (name, entry): (&'static str, &'static str),
        own: &[(u32, &str)],
        items: u32,
    ) -> Result<Self, BackendError> {
        let own: Vec<_> = own
            .iter()
            .map(|&(b, buf)| (b, Access::Read, buffers.get(buf)))
            .collect();
        Self::with_entries(ctx, buffers, shader, (name, entry), &own, items)
    }

    /// [`Self::new`] with group 1 given as (binding, access, buffer).
    pub fn with_entries(
        ctx: &Context,
        buffers: &Buffers,
        shader: &ShaderModule,
        (name, entry): (&'static str, &'static str),
        own: &[(u32, Access, &wgpu::Buffer)],
        items: u32,
    ) -> Result<Self, BackendError> {
        ctx.scoped(&format!("creating the {name} pipeline"), || {
            let device = &ctx.device;
            let own = (!own.is_empty()).then(|| group(device, name, own));
            let layout = own.as_ref().map(|(l, _)| l);
            let p = Pipelines::new(device, shader, &buffers.state.layout, layout);
            InPlace {
                kernel: p.kernel(name, entry),
                bind: own.map(|(_, g)| g),
                items,
            }
        })
    }

    /// Records one pass over its items.
    pub fn encode(&self, pass: &mut wgpu::ComputePass<'_>, cursor: &mut Cursor<'_>) {
        cursor.in_place(pass, &self.kernel, self.bind.as_ref(), self.items);
    }

    /// Its pipeline name.
    pub fn names(&self, out: &mut Vec<&'static str>) {
        out.push(self.kernel.name);
    }
}

/// Records dispatches into a compute pass and tracks the front position
/// buffer: `state[k]` binds `x_in` = positions k and `x_out` = positions
/// 1 − k (common.wgsl).
pub(crate) struct Cursor<'a> {
    /// The two state bind groups ([`crate::buffers::StateGroup::groups`]).
    pub state: &'a [wgpu::BindGroup; 2],
    /// The device's `max_compute_workgroups_per_dimension`.
    pub max_groups: u32,
    /// Index of the position buffer holding the current positions.
    pub front: usize,
}

impl Cursor<'_> {
    /// `groups` workgroups of `k` with state group `g0` (2-D when beyond
    /// the per-dimension limit; `linear_index` in common.wgsl).
    fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        k: &Kernel,
        g0: usize,
        g1: Option<&wgpu::BindGroup>,
        groups: u32,
    ) {
        if groups == 0 {
            return;
        }
        let gx = groups.min(self.max_groups.max(1));
        let gy = groups.div_ceil(gx);
        pass.set_pipeline(&k.pipeline);
        pass.set_bind_group(0, &self.state[g0], &[]);
        if let Some(g1) = g1 {
            pass.set_bind_group(1, g1, &[]);
        }
        pass.dispatch_workgroups(gx, gy, 1);
    }

    /// A kernel over `items` that reads the front positions as `x_in` (and,
    /// for gathers, writes the back buffer as `x_out`; then [`Self::swap`]).
    pub fn read(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        k: &Kernel,
        g1: Option<&wgpu::BindGroup>,
        items: u32,
    ) {
        self.dispatch(pass, k, self.front, g1, items.div_ceil(WG));
    }

    /// [`Self::read`] with the workgroup count given (the scan kernels).
    pub fn read_groups(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        k: &Kernel,
        g1: Option<&wgpu::BindGroup>,
        groups: u32,
    ) {
        self.dispatch(pass, k, self.front, g1, groups);
    }

    /// A kernel over `items` that works in place on the front positions
    /// (bound as `x_out`).
    pub fn in_place(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        k: &Kernel,
        g1: Option<&wgpu::BindGroup>,
        items: u32,
    ) {
        self.dispatch(pass, k, 1 - self.front, g1, items.div_ceil(WG));
    }

    /// After a gather: the buffer just written becomes the front.
    pub fn swap(&mut self) {
        self.front = 1 - self.front;
    }
}

#[cfg(test)]
pub(crate) mod layout_check {
    //! Compares a `#[repr(C)]` struct with its WGSL mirror by naga
    //! reflection of the composed module.

    /// `(size, [(member, offset)])` of struct `name` in `source`, as naga
    /// lays it out (WGSL's host-shareable layout rules).
    pub fn wgsl_layout(source: &str, name: &str) -> (u32, Vec<(String, u32)>) {
        let module = naga::front::wgsl::parse_str(source)
            .unwrap_or_else(|e| panic!("does not parse: {}", e.emit_to_string(source)));
        let ty = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no struct `{name}` in the WGSL"))
            .1;
        match &ty.inner {
            naga::TypeInner::Struct { members, span } => (
                *span,
                members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                    .collect(),
            ),
            other => panic!("`{name}` is not a struct: {other:?}"),
        }
    }

    /// Panics unless the WGSL struct `name` has exactly the size and the
    /// member names and offsets given (the Rust side's `size_of` and
    /// `offset_of!`, in declaration order).
    pub fn check_mirror(source: &str, name: &str, size: usize, members: &[(&str, usize)]) {
        let (span, wgsl) = wgsl_layout(source, name);
        let rust: Vec<(String, u32)> = members
            .iter()
            .map(|&(m, o)| (m.to_string(), o as u32))
            .collect();
        assert_eq!(span as usize, size, "`{name}`: WGSL size vs Rust size_of");
        assert_eq!(wgsl, rust, "`{name}`: WGSL members vs Rust offset_of!");
    }

    /// `assert_mirrors!(source, Type, "WgslName", [field, …])`: the Rust
    /// struct's fields, by name, with their `offset_of!`.
    macro_rules! assert_mirrors {
        ($src:expr, $ty:ty, $name:literal, [$($f:ident),* $(,)?]) => {
            $crate::stages::layout_check::check_mirror(
                $src,
                $name,
                std::mem::size_of::<$ty>(),
                &[$((stringify!($f), std::mem::offset_of!($ty, $f))),*],
            )
        };
    }
    pub(crate) use assert_mirrors;
}
