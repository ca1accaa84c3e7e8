//! Reading GPU buffers back (every read-back of the renderer, the display
//! stage and the bake goes through here).

use crate::GpuError;

/// Maps `buf` (MAP_READ, its copy already submitted), waits for it and
/// returns its bytes; the buffer is unmapped again. A fault the device
/// recorded meanwhile (`Gpu::check`: its loss, an error nobody captured) is
/// the error, whether or not the mapping itself failed: the bytes would be
/// suspect.
pub(crate) fn read_buffer(gpu: &crate::Gpu, buf: &wgpu::Buffer) -> Result<Vec<u8>, GpuError> {
    let out = map_and_read(&gpu.device, buf);
    gpu.check()?;
    out
}

fn map_and_read(device: &wgpu::Device, buf: &wgpu::Buffer) -> Result<Vec<u8>, GpuError> {
    let (tx, rx) = std::sync::mpsc::channel();
    buf.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::Wait(e.to_string()))?;
    rx.recv().map_err(|e| GpuError::Readback(format!("readback lost: {e}")))?.map_err(|e| GpuError::Readback(format!("readback failed: {e}")))?;
    let bytes = buf.slice(..).get_mapped_range().map_err(|e| GpuError::Readback(format!("readback map failed: {e:?}")))?.to_vec();
    buf.unmap();
    Ok(bytes)
}
