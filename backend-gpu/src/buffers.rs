//! The device buffers of a plan, kept apart from the kernels that use them:
//! every stage lists what it needs as [`BufferPlan`]s (sizes and initial
//! contents packed from the plan), [`check_limits`] compares them with the
//! device's limits before anything is allocated, and [`Buffers::new`]
//! creates them all, by name, with the state's group 0 ([`StateGroup`],
//! bound by the function the caller passes: `stages::common::bind_state`,
//! so this module imports no stage). No model math here: what the
//! packed data means (docs/MODEL.md §1 state, §3–§6 constraints) is
//! documented by the stage module that packs it.

use crate::context::{Context, NAME};
use crate::{BufferInfo, GpuOptions};
use particula_core::BackendError;
use std::collections::HashMap;
use wgpu::util::DeviceExt;

/// How a buffer is bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum BufferKind {
    /// A uniform buffer.
    Uniform,
    /// A storage buffer (also a copy source and destination).
    Storage,
}

/// A buffer to create.
pub(crate) struct BufferPlan {
    pub name: &'static str,
    pub bytes: u64,
    pub kind: BufferKind,
    /// Counted in `StepStats::grid_bytes`.
    pub grid: bool,
    pub data: Option<Vec<u8>>,
}

impl BufferPlan {
    fn new(name: &'static str, bytes: u64, kind: BufferKind, data: Option<Vec<u8>>) -> Self {
        // wgpu refuses zero-sized bindings: at least one element.
        BufferPlan {
            name,
            bytes: bytes.max(16),
            kind,
            grid: false,
            data,
        }
    }

    /// An uninitialised storage buffer of `bytes`.
    pub fn storage(name: &'static str, bytes: u64) -> Self {
        Self::new(name, bytes, BufferKind::Storage, None)
    }

    /// A storage buffer holding `data`.
    pub fn storage_init<T: bytemuck::Pod>(name: &'static str, data: &[T]) -> Self {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        Self::new(
            name,
            bytes.len() as u64,
            BufferKind::Storage,
            Some(bytes.to_vec()),
        )
    }

    /// A uniform buffer holding `data`.
    pub fn uniform<T: bytemuck::Pod>(name: &'static str, data: &[T]) -> Self {
        Self::uniform_bytes(name, bytemuck::cast_slice(data).to_vec())
    }

    /// A uniform buffer holding `bytes`.
    pub fn uniform_bytes(name: &'static str, bytes: Vec<u8>) -> Self {
        Self::new(name, bytes.len() as u64, BufferKind::Uniform, Some(bytes))
    }

    /// Marks the buffer as part of the grid.
    pub fn grid(mut self) -> Self {
        self.grid = true;
        self
    }
}

fn limit_error(what: String, needed: u64, limit: u64) -> BackendError {
    BackendError::Limit {
        backend: NAME,
        what,
        needed,
        limit,
    }
}

/// [`BackendError::Limit`] unless every planned buffer fits the device (and
/// [`GpuOptions::max_buffer_bytes`]) and the device has the bindings and
/// workgroup sizes the kernels use.
pub(crate) fn check_limits(
    plans: &[BufferPlan],
    limits: &wgpu::Limits,
    options: &GpuOptions,
    particles: usize,
    storage_per_stage: u32,
) -> Result<(), BackendError> {
    let storage_max = limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size);
    let uniform_max = limits
        .max_uniform_buffer_binding_size
        .min(limits.max_buffer_size);
    for p in plans {
        let (limit, what) = match p.kind {
            BufferKind::Storage => (storage_max, "storage buffer"),
            BufferKind::Uniform => (uniform_max, "uniform buffer"),
        };
        let limit = options.max_buffer_bytes.map_or(limit, |m| m.min(limit));
        if p.bytes > limit {
            return Err(limit_error(
                format!("{what} `{}` for {particles} particles", p.name),
                p.bytes,
                limit,
            ));
        }
    }
    let needs = [
        (
            "storage buffers per shader stage",
            storage_per_stage as u64,
            limits.max_storage_buffers_per_shader_stage as u64,
        ),
        (
            "compute invocations per workgroup",
            SCAN_WG as u64,
            limits.max_compute_invocations_per_workgroup as u64,
        ),
        (
            "compute workgroup size x",
            SCAN_WG as u64,
            limits.max_compute_workgroup_size_x as u64,
        ),
        (
            "compute workgroup storage bytes",
            4 * SCAN_WG as u64,
            limits.max_compute_workgroup_storage_size as u64,
        ),
        ("bind groups", 2, limits.max_bind_groups as u64),
    ];
    for (what, needed, limit) in needs {
        if needed > limit {
            return Err(limit_error(what.to_string(), needed, limit));
        }
    }
    Ok(())
}

/// Invocations per workgroup of the grid's scan kernels (`SCAN_WG` in
/// `stages/grid_sorted.wgsl`), a requirement [`check_limits`] checks.
pub(crate) const SCAN_WG: u32 = 256;

/// Group 0 (`stages/common.wgsl`): its layout and the two bind groups,
/// `groups[k]` reading positions k as `x_in` and writing positions 1 − k as
/// `x_out`.
pub(crate) struct StateGroup {
    pub layout: wgpu::BindGroupLayout,
    pub groups: [wgpu::BindGroup; 2],
}

/// Device buffers by name.
pub(crate) struct Named(HashMap<&'static str, wgpu::Buffer>);

impl Named {
    /// The buffer `name` (one the stages planned).
    pub fn get(&self, name: &str) -> &wgpu::Buffer {
        self.0
            .get(name)
            .unwrap_or_else(|| panic!("buffer `{name}` was not planned"))
    }
}

/// Every device buffer of a plan, by name, and the state's group 0.
pub(crate) struct Buffers {
    named: Named,
    infos: Vec<BufferInfo>,
    /// Group 0 over the state buffers.
    pub state: StateGroup,
}

impl Buffers {
    /// Creates the planned buffers (checked by [`check_limits`] first)
    /// inside error scopes, and group 0 over them with `bind_state`
    /// (`stages::common::bind_state`).
    pub fn new(
        ctx: &Context,
        plans: Vec<BufferPlan>,
        bind_state: fn(&wgpu::Device, &Named) -> StateGroup,
    ) -> Result<Self, BackendError> {
        let device = &ctx.device;
        ctx.scoped("creating buffers", || {
            let mut by_name = HashMap::new();
            let mut infos = Vec::new();
            for p in plans {
                let usage = match p.kind {
                    BufferKind::Uniform => {
                        wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST
                    }
                    BufferKind::Storage => {
                        wgpu::BufferUsages::STORAGE
                            | wgpu::BufferUsages::COPY_SRC
                            | wgpu::BufferUsages::COPY_DST
                    }
                };
                let buffer = match p.data {
                    Some(mut data) => {
                        data.resize(p.bytes as usize, 0);
                        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: Some(p.name),
                            contents: &data,
                            usage,
                        })
                    }
                    None => device.create_buffer(&wgpu::BufferDescriptor {
                        label: Some(p.name),
                        size: p.bytes,
                        usage,
                        mapped_at_creation: false,
                    }),
                };
                infos.push(BufferInfo {
                    name: p.name,
                    bytes: p.bytes,
                    grid: p.grid,
                });
                by_name.insert(p.name, buffer);
            }
            let named = Named(by_name);
            let state = bind_state(device, &named);
            Buffers {
                named,
                infos,
                state,
            }
        })
    }

    /// The buffer `name` (one the stages planned).
    pub fn get(&self, name: &str) -> &wgpu::Buffer {
        self.named.get(name)
    }

    /// The created buffers, in plan order.
    pub fn infos(&self) -> &[BufferInfo] {
        &self.infos
    }

    /// Bytes of the grid's buffers.
    pub fn grid_bytes(&self) -> u64 {
        self.infos.iter().filter(|b| b.grid).map(|b| b.bytes).sum()
    }

    /// Bytes of every other buffer (state, constraints, parameters,
    /// counters): with [`Buffers::grid_bytes`] all the device memory held.
    pub fn state_bytes(&self) -> u64 {
        self.infos.iter().filter(|b| !b.grid).map(|b| b.bytes).sum()
    }
}
