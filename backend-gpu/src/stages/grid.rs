//! The uniform grid (`grid.wgsl` plus `grid_sorted.wgsl`, or
//! `grid_lists.wgsl` with `grid_linked.wgsl` or `grid_multi.wgsl`;
//! docs/MODEL.md §5) and the
//! contact pass over its candidates ([`super::contacts`]).
//!
//! The three strategies differ only in data: their buffers, the kernels
//! that build the grid once per substep, and those run before every
//! contact pass ([`Strategy`]); binding, compiling and recording are one
//! code path. Cells are hashed exactly as `particula_core::grid`.

use super::contacts::{self, ContactNames, Contacts, COUNTS};
use super::counters::{read_buffer, Counters, COUNTERS};
use super::{group, Access, Cursor, Kernel, Pipelines, Setup};
use crate::buffers::{BufferPlan, Buffers};
use crate::context::Context;
use crate::shaders::{self, ShaderModule};
use particula_core::cells::{Layout, DENSE_CELLS_PER_PARTICLE};
use particula_core::glam::IVec3;
use particula_core::{BackendError, GridStrategy};

/// Buckets per scan block (two per invocation).
pub(crate) const SCAN_BLOCK: u32 = 512;

/// Words of SortedCells' key box after the scan's block sums (lowest and
/// highest cell, keys in use, dense flag; `box_base` in grid_sorted.wgsl).
pub(crate) const BOX_WORDS: u64 = 8;

/// Byte offset of SortedCells' key box in `grid.buckets` for `buckets`
/// buckets: after the counts, the starts and the scan's block sums
/// (`box_base` in grid_sorted.wgsl).
fn box_offset(buckets: u32) -> u64 {
    let t = buckets as u64;
    4 * (2 * t + t.div_ceil(SCAN_BLOCK as u64))
}

/// The most cells a dense SortedCells key box may have for `n` particles:
/// `DENSE_CELLS_PER_PARTICLE`·N + 64, the CPU's criterion
/// (`particula_core::cells::Layout`, docs/MODEL.md §5), saturated at
/// `u32::MAX`.
pub(crate) fn dense_cap(n: usize) -> u32 {
    (DENSE_CELLS_PER_PARTICLE
        .saturating_mul(n as u64)
        .saturating_add(64))
    .min(u32::MAX as u64) as u32
}

/// How many invocations (or workgroups) a grid kernel runs.
#[derive(Clone, Copy, Debug)]
enum Items {
    /// One per bucket of the grid's tables ([`Setup::buckets`]).
    Table,
    /// One per particle (or sorted slot).
    Particles,
    /// One workgroup per scan block.
    ScanBlocks,
    /// One workgroup.
    One,
}

/// A grid kernel: pipeline name, entry point, extent.
struct Step(&'static str, &'static str, Items);

/// What one strategy is made of.
struct Strategy {
    /// The module without and with the averaging counts, frictionless
    /// (`[0]`) and with friction and restitution (`[1]`).
    modules: [[ShaderModule; 2]; 2],
    /// Its own buffers, bound at group 1, bindings 0, 1, ….
    buffers: &'static [&'static str],
    /// Kernels that build the grid once per substep.
    build: &'static [Step],
    /// Kernels run before every contact pass.
    per_pass: &'static [Step],
    contacts: ContactNames,
}

use Items::*;

/// `steps!("linked", [clear: Table, …])`: the kernels of strategy
/// `linked`, each entry point `clear` named `grid.linked.clear`.
macro_rules! steps {
    ($s:literal, [$($entry:ident: $items:ident),* $(,)?]) => {
        &[$(Step(concat!("grid.", $s, ".", stringify!($entry)), stringify!($entry), $items)),*]
    };
}

/// The contact kernels of strategy `$s`: `counts.$s`, `contacts.$s`,
/// `contacts.$s.averaging`, and with friction or restitution
/// `snapshot.$s` and `restitution.contacts.$s`.
macro_rules! contact_names {
    ($s:literal) => {
        ContactNames {
            counts: concat!("counts.", $s),
            contacts: [
                concat!("contacts.", $s),
                concat!("contacts.", $s, ".averaging"),
            ],
            snapshot: concat!("snapshot.", $s),
            restitution: concat!("restitution.contacts.", $s),
        }
    };
}

/// LinkedCells: `head` per bucket and a `next` per particle, built once per
/// substep by an atomic exchange.
const LINKED: Strategy = Strategy {
    modules: [shaders::GRID_LINKED, shaders::GRID_LINKED_MAT],
    buffers: &["grid.head", "grid.cells"],
    build: steps!("linked", [clear: Table, insert: Particles]),
    per_pass: &[],
    contacts: contact_names!("linked"),
};

/// SortedCells: the cell box and key layout (dense or hashed), a counting
/// sort by key once per substep, positions gathered into sorted order
/// before every contact pass.
const SORTED: Strategy = Strategy {
    modules: [shaders::GRID_SORTED, shaders::GRID_SORTED_MAT],
    buffers: &["grid.buckets", "grid.cells", "grid.slots"],
    build: steps!(
        "sorted",
        [
            clear: Table,
            bounds: Particles,
            box_finish: One,
            count: Particles,
            scan_reduce: ScanBlocks,
            scan_blocks: One,
            scan_apply: ScanBlocks,
            scatter: Particles,
            settle: Particles,
            order: Particles,
        ]
    ),
    per_pass: steps!("sorted", [gather: Particles]),
    contacts: contact_names!("sorted"),
};

/// MultiCell: up to 8 entries per particle, rebuilt from the current
/// positions before every contact pass so that contacts formed during the
/// iterations are found (each particle's box moves with it).
const MULTI: Strategy = Strategy {
    modules: [shaders::GRID_MULTI, shaders::GRID_MULTI_MAT],
    buffers: &["grid.head", "grid.entries", "grid.bounds"],
    build: &[],
    per_pass: steps!("multi", [clear: Table, insert: Particles]),
    contacts: contact_names!("multi"),
};

fn strategy(s: GridStrategy) -> &'static Strategy {
    match s {
        // Auto is resolved before a setup is made (Capabilities::resolve);
        // it would be the GPU's auto strategy, linked cells.
        GridStrategy::LinkedCells | GridStrategy::Auto => &LINKED,
        GridStrategy::SortedCells => &SORTED,
        GridStrategy::MultiCell => &MULTI,
    }
}

/// The grid's buffers (with the counters and contact counts), when the
/// plan has a grid.
pub(crate) fn buffers(setup: &Setup) -> Vec<BufferPlan> {
    let Some(st) = setup.strategy else {
        return Vec::new();
    };
    let (n, t) = (setup.n as u64, setup.buckets as u64);
    let sizes: [u64; 3] = match st {
        GridStrategy::LinkedCells | GridStrategy::Auto => [4 * t, 16 * n, 0],
        GridStrategy::SortedCells => [box_offset(setup.buckets) + 4 * BOX_WORDS, 16 * n, 32 * n],
        GridStrategy::MultiCell => [4 * t, 16 * 8 * n, 32 * n],
    };
    let mut out: Vec<BufferPlan> = strategy(st)
        .buffers
        .iter()
        .zip(sizes)
        .map(|(name, bytes)| BufferPlan::storage(name, bytes).grid())
        .collect();
    out.extend(super::counters::buffers(setup));
    out.extend(contacts::buffers(setup));
    out
}

/// The grid stage of one strategy: its kernels, group 1, the contact
/// kernels and the statistics counters.
pub(crate) struct Grid {
    build: Vec<(Kernel, Items)>,
    per_pass: Vec<(Kernel, Items)>,
    contacts: Contacts,
    bind: wgpu::BindGroup,
    /// The statistics counters (binding 15).
    pub counters: Counters,
    table: u32,
    n: u32,
    /// SortedCells: the buckets buffer and the byte offset of its box words.
    keys: Option<(wgpu::Buffer, u64)>,
}

/// The grid stage's group 1 for `setup` (binding, access, buffer name):
/// the strategy's buffers, the contact counts under averaging, the
/// material buffers of a plan with friction or restitution, the counters.
/// [`Grid::new`] binds it; the device-limit check counts it
/// ([`storage_per_stage`]).
pub(crate) fn entry_names(setup: &Setup) -> Vec<(u32, Access, &'static str)> {
    let st = strategy(setup.strategy.expect("a grid stage needs a strategy"));
    let mut own: Vec<(u32, Access, &'static str)> = st
        .buffers
        .iter()
        .enumerate()
        .map(|(b, &name)| (b as u32, Access::ReadWrite, name))
        .collect();
    if setup.contact_counts {
        own.push((3, Access::ReadWrite, COUNTS));
    }
    own.extend(super::material::entry_names(setup, true));
    own.push((15, Access::ReadWrite, COUNTERS));
    own
}

/// Storage buffers the largest pipeline layout of `setup` binds in the
/// compute stage: the state's group 0 plus the grid's group 1 (the widest
/// group 1 of any stage), or group 0 alone without a grid — what a
/// device's `max_storage_buffers_per_shader_stage` must allow.
pub(crate) fn storage_per_stage(setup: &Setup) -> u32 {
    let storage =
        |e: &[(u32, Access)]| e.iter().filter(|(_, a)| *a != Access::Uniform).count() as u32;
    let grid: Vec<(u32, Access)> = match setup.strategy {
        Some(_) => entry_names(setup)
            .into_iter()
            .map(|(b, a, _)| (b, a))
            .collect(),
        None => Vec::new(),
    };
    storage(&super::common::STATE_ENTRIES) + storage(&grid)
}

impl Grid {
    /// Binds the grid buffers and compiles the strategy's module.
    pub fn new(ctx: &Context, buffers: &Buffers, setup: &Setup) -> Result<Self, BackendError> {
        let st = strategy(setup.strategy.expect("a grid stage needs a strategy"));
        let counters = Counters::new(ctx, buffers)?;
        ctx.scoped("creating the grid pipelines", || {
            let device = &ctx.device;
            let own: Vec<(u32, Access, &wgpu::Buffer)> = entry_names(setup)
                .into_iter()
                .map(|(b, a, name)| (b, a, buffers.get(name)))
                .collect();
            let (l, bind) = group(device, "grid", &own);
            let module = &st.modules[setup.material as usize][setup.contact_counts as usize];
            let p = Pipelines::new(device, module, &buffers.state.layout, Some(&l));
            let kernels = |steps: &[Step]| -> Vec<(Kernel, Items)> {
                steps
                    .iter()
                    .map(|Step(name, entry, items)| (p.kernel(name, entry), *items))
                    .collect()
            };
            Grid {
                build: kernels(st.build),
                per_pass: kernels(st.per_pass),
                contacts: Contacts::new(&p, &st.contacts, setup),
                bind,
                counters,
                table: setup.buckets,
                n: setup.n,
                keys: (setup.strategy == Some(GridStrategy::SortedCells)).then(|| {
                    (
                        buffers.get("grid.buckets").clone(),
                        box_offset(setup.buckets),
                    )
                }),
            }
        })
    }

    fn run(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        cursor: &Cursor<'_>,
        steps: &[(Kernel, Items)],
    ) {
        let bg = Some(&self.bind);
        for (k, items) in steps {
            match items {
                Table => cursor.read(pass, k, bg, self.table),
                Particles => cursor.read(pass, k, bg, self.n),
                ScanBlocks => cursor.read_groups(pass, k, bg, self.table.div_ceil(SCAN_BLOCK)),
                One => cursor.read_groups(pass, k, bg, 1),
            }
        }
    }

    /// Records the grid build of one substep (from the front positions).
    pub fn encode(&self, pass: &mut wgpu::ComputePass<'_>, cursor: &mut Cursor<'_>) {
        self.run(pass, cursor, &self.build);
    }

    /// Records one contact pass: the per-pass kernels, then the contacts.
    pub fn encode_contacts(&self, pass: &mut wgpu::ComputePass<'_>, cursor: &mut Cursor<'_>) {
        self.run(pass, cursor, &self.per_pass);
        self.contacts.encode(pass, cursor, &self.bind);
    }

    /// Records the walk of the restitution of contacts (docs/MODEL.md §3.3)
    /// with the predicted positions in front: the per-pass kernels (so the
    /// walk sees the prediction), then the contacts' restitution kernels.
    pub fn encode_restitution(&self, pass: &mut wgpu::ComputePass<'_>, cursor: &mut Cursor<'_>) {
        self.run(pass, cursor, &self.per_pass);
        self.contacts.encode_restitution(pass, cursor, &self.bind);
    }

    /// SortedCells: the key layout of the last grid build, read back from
    /// the box words (`box_finish` in grid_sorted.wgsl; waits for the
    /// device); `None` for the other strategies.
    pub fn read_layout(&self, ctx: &Context) -> Result<Option<Layout>, BackendError> {
        let Some((buffer, offset)) = &self.keys else {
            return Ok(None);
        };
        let bytes = 4 * BOX_WORDS;
        let staging = ctx.scoped("creating the layout readback", || {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("grid.layout.read"),
                size: bytes,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        })?;
        let data = read_buffer(ctx, buffer, *offset, &staging, bytes)?;
        let w: &[u32] = bytemuck::cast_slice(&data);
        // The corners are biased (i32::MIN stored as 0, `biased`).
        let corner = |k: usize| {
            IVec3::new(
                (w[k] ^ 0x8000_0000) as i32,
                (w[k + 1] ^ 0x8000_0000) as i32,
                (w[k + 2] ^ 0x8000_0000) as i32,
            )
        };
        Ok(Some(if w[7] != 0 {
            let origin = corner(0);
            Layout::Dense {
                origin,
                dims: corner(3) - origin + IVec3::ONE,
            }
        } else {
            Layout::Hashed {
                mask: w[6].wrapping_sub(1),
            }
        }))
    }

    /// Pipeline names: build, per-pass, contacts, counting pass.
    pub fn names(&self, out: &mut Vec<&'static str>) {
        out.extend(self.build.iter().chain(&self.per_pass).map(|(k, _)| k.name));
        self.contacts.names(out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::buffers::check_limits;
    use crate::GpuOptions;
    use particula_core::{scenes, Material, Order};

    /// The granular box with SortedCells under Jacobi, averaging and the
    /// material chosen.
    fn plan(averaging: bool, material: Material) -> particula_core::Plan {
        let mut s = scenes::granular_box(200, GridStrategy::SortedCells);
        s.solver.order = Order::Jacobi;
        s.solver.averaging = averaging;
        s.material = material;
        s.validate().expect("standard scene")
    }

    #[test]
    fn the_storage_need_counts_every_storage_binding_of_the_widest_layout() {
        let l = wgpu::Limits::default();
        let rubber = Material {
            restitution: 0.5,
            ..Material::default().with_friction(0.3)
        };
        // Group 0 binds 4 storage buffers (x in, x out, d, attributes);
        // the SortedCells group 1 its 3, the counts under averaging, the
        // material's disp.prev and predicted (bindings 5 and 6), the
        // counters: 8, 9 and 11, counted by hand from grid_sorted.wgsl,
        // contacts.wgsl and material.wgsl.
        for (averaging, material, want) in [
            (false, Material::default(), 8),
            (true, Material::default(), 9),
            (true, rubber, 11),
        ] {
            let p = plan(averaging, material);
            let setup = Setup::new(&p, &l, false);
            assert_eq!(
                storage_per_stage(&setup),
                want,
                "averaging {averaging}, {material:?}"
            );
        }
        // A device allowing 10 is refused before anything is allocated,
        // naming the need and the limit.
        let p = plan(true, rubber);
        let setup = Setup::new(&p, &l, false);
        let ten = wgpu::Limits {
            max_storage_buffers_per_shader_stage: 10,
            ..wgpu::Limits::default()
        };
        let e = check_limits(
            &[],
            &ten,
            &GpuOptions::default(),
            p.len(),
            storage_per_stage(&setup),
        )
        .expect_err("11 storage buffers on a device allowing 10");
        let text = e.to_string();
        assert!(
            text.contains("storage buffers per shader stage")
                && text.contains("11")
                && text.contains("10"),
            "{text}"
        );
    }
}
