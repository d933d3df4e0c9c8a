//! The statistics counters of the grid kernels (`counters.wgsl`): candidate
//! pair tests and contacts projected, as 64-bit lo/hi u32 pairs added with
//! atomics (one per workgroup), read back only by an explicit
//! synchronisation ([`particula_core::Backend::read_stats`]).

use super::Setup;
use crate::buffers::{BufferPlan, Buffers};
use crate::context::{device_error, Context};
use particula_core::BackendError;

/// The counter buffer (group 1, binding 15 of every grid module).
pub(crate) const COUNTERS: &str = "grid.counters";

/// The counter buffer, when the plan has a grid.
pub(crate) fn buffers(setup: &Setup) -> Vec<BufferPlan> {
    match setup.strategy {
        Some(_) => vec![BufferPlan::storage(COUNTERS, 16).grid()],
        None => Vec::new(),
    }
}

/// The counters and their mappable staging copy.
pub(crate) struct Counters {
    pub buffer: wgpu::Buffer,
    pub staging: wgpu::Buffer,
}

impl Counters {
    /// The staging buffer for the planned counters.
    pub fn new(ctx: &Context, buffers: &Buffers) -> Result<Self, BackendError> {
        ctx.scoped("creating the counter readback", || Counters {
            buffer: buffers.get(COUNTERS).clone(),
            staging: ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("grid.counters.read"),
                size: 16,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
        })
    }

    /// Zeroes the counters (at the start of a `step` call).
    pub fn clear(&self, enc: &mut wgpu::CommandEncoder) {
        enc.clear_buffer(&self.buffer, 0, None);
    }

    /// Waits for the device and returns (pair tests, contacts).
    pub fn read(&self, ctx: &Context) -> Result<(u64, u64), BackendError> {
        let bytes = read_buffer(ctx, &self.buffer, 0, &self.staging, 16)?;
        let c: &[u32] = bytemuck::cast_slice(&bytes);
        Ok((
            c[0] as u64 | (c[1] as u64) << 32,
            c[2] as u64 | (c[3] as u64) << 32,
        ))
    }
}

/// Copies `bytes` of `src` from byte `offset` to the mappable `staging`,
/// waits and returns them.
pub(crate) fn read_buffer(
    ctx: &Context,
    src: &wgpu::Buffer,
    offset: u64,
    staging: &wgpu::Buffer,
    bytes: u64,
) -> Result<Vec<u8>, BackendError> {
    ctx.scoped("reading back", || {
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback"),
            });
        enc.copy_buffer_to_buffer(src, offset, staging, 0, bytes);
        ctx.queue.submit([enc.finish()]);
    })?;
    let slice = staging.slice(..bytes);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        // The receiver waits below; a send fails only if it is gone.
        let _ = tx.send(r);
    });
    ctx.wait()?;
    match rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => {
            return Err(device_error(format!(
                "mapping a readback buffer failed: {e}"
            )))
        }
        Err(_) => {
            return Err(device_error(
                "mapping a readback buffer never completed".into(),
            ))
        }
    }
    let out = {
        let view = slice
            .get_mapped_range()
            .map_err(|e| device_error(format!("reading a mapped buffer failed: {e}")))?;
        view.to_vec()
    };
    staging.unmap();
    Ok(out)
}
